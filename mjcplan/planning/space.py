"""The object-pose space the planner searches (OMPL's state space: it owns the metric and interpolation,
the planner only asks it).

Poses are ``[x, y, z, qw, qx, qy, qz]`` (docs/design.md §2). Motion is measured on the object, never at its
frame's origin, which a scene's author places freely (docs/design.md §7). The space holds two kinds of
object-frame points: ``centre``, the object's centre of mass, where the search measures, and ``points``
(:func:`object_points`: the convex hull's vertices and the grasp's TCP), where what is checked and
executed is measured. The hull's vertices bound every point of the object: a bound that holds at them holds
on the whole object. The space gives:

- the metric ``|Δc| + rotation_weight · angle``, ``c`` the centre (:meth:`PoseSpace.distance`,
  :meth:`PoseSpace.path_length`), with ``rotation_weight`` in m/rad; :func:`rotation_weight` sets it from
  the object's size: half its largest reach from the centre of mass, so a turn weighs as the travel of the
  object's material;
- steering: one step from ``a`` towards ``b``, the centre moving at most ``max_translation_step`` and the
  object turning at most ``max_rotation_step``, along the screw motion (``steering="screw"``, the default:
  two poses resting on the same edge stay on it) or along a straight line of the frame's origin and a
  slerp (``"linear"``, the paper-fit planner's: the one choice that depends on the frame, its step still
  the centre's); the goal tolerance (:meth:`PoseSpace.near`) is the centre's too;
- edges: the poses between two nodes, checked one by one, always along the screw motion (whatever the
  steering), so many that no point travels more than ``edge_translation_resolution`` between consecutive
  ones (each point moves along a helix at a constant speed: :func:`~mjcplan.poses.screw_travel`) and the
  turn is at most ``edge_rotation_resolution``: a corner far from the centre moves no more between two
  checks than one near it, and the hand (the TCP) no more than the base can follow (docs/design.md §8). An
  object pivoting on an edge moves on a screw, so a pivot checked along its edge stays on its support.

Without ``centre`` and ``points`` (a bare ``PoseSpace()``, toy problems with no object) both are the frame's
origin; :func:`mjcplan.plan` always gives the object's (:func:`on_object`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mjcplan.errors import ParameterError, short
from mjcplan.poses import (
    interpolate,
    largest_displacement,
    largest_displacements,
    quat_angles,
    rotation_angle,
    screw_interpolate,
    screw_path,
    screw_travel,
)
from mjcplan.scene import Scene

STEERING = ("screw", "linear")
MAX_EDGE_STEPS = 100000  # an edge is never cut finer than this, whatever its helix
MAX_HULL_POINTS = 64  # above this many hull vertices, the 8 corners of the oriented bounding box stand in
ORIGIN = np.zeros((1, 3))


def rotation_weight(scene: Scene) -> float:
    """Metric weight (m/rad) of the origin-only metric and OMPL's SE(3) space: half the object's largest
    CoM-to-surface distance."""
    return 0.5 * float(np.max(np.linalg.norm(scene.object.mesh.vertices - scene.object.com, axis=1)))


def object_points(scene: Scene, tcp: np.ndarray | None = None) -> np.ndarray:
    """The object-frame points (k, 3) motion is measured at: the vertices of the object's convex hull (the
    8 corners of its oriented bounding box, which contains it, when the hull has more than
    :data:`MAX_HULL_POINTS`), and ``tcp`` (3,), the grasp's TCP in the object frame, when given. Both are the
    same material wherever the object frame is."""
    mesh = scene.object.mesh
    hull = np.asarray(mesh.convex_hull.vertices, dtype=float)
    if len(hull) > MAX_HULL_POINTS:
        hull = np.asarray(mesh.bounding_box_oriented.vertices, dtype=float)
    return hull if tcp is None else np.vstack([hull, np.asarray(tcp, dtype=float)[:3]])


def check_points(points, name: str = "points") -> tuple | None:
    """``points`` as a tuple of (x, y, z) tuples (hashable, for a frozen settings record), or None; else a
    one-line :class:`~mjcplan.errors.ParameterError`. For ``name="centre"``, one point: a tuple (x, y, z)."""
    if points is None:
        return None
    try:
        array = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        array = None
    if array is None or array.ndim != 2 or array.shape[1] != 3 or len(array) == 0 or not np.all(np.isfinite(array)):
        what = "one object-frame point, 3 finite numbers (m)" if name == "centre" else "object-frame points, k rows of 3 finite numbers (m)"
        raise ParameterError(f"RRTSettings.{name} must be {what}, or None; got {short(points)}")
    rows = tuple(map(tuple, array.tolist()))
    return rows[0] if name == "centre" else rows


@dataclass(frozen=True)
class PoseSpace:
    """The metric, steering and edge interpolation of object poses; see the module docstring."""

    rotation_weight: float = 0.3  # m per rad, only without points
    max_translation_step: float = 0.03  # m, of any point
    max_rotation_step: float = np.radians(6.0)  # rad
    edge_translation_resolution: float = 0.009  # m, of any point
    edge_rotation_resolution: float = np.radians(1.8)  # rad
    steering: str = "screw"
    points: np.ndarray | None = field(default=None, compare=False)  # (k, 3) object frame; None: the origin
    centre: np.ndarray | None = field(default=None, compare=False)  # (3,) object frame; None: the origin

    def __post_init__(self):
        if self.points is not None:
            object.__setattr__(self, "points", np.asarray(self.points, dtype=float).reshape(-1, 3))
        if self.centre is not None:
            object.__setattr__(self, "centre", np.asarray(self.centre, dtype=float).reshape(1, 3))

    @classmethod
    def from_settings(cls, settings) -> "PoseSpace":
        """The space an :class:`~mjcplan.planning.rrt.RRTSettings` describes."""
        return cls(settings.rotation_weight, settings.max_translation_step, settings.max_rotation_step,
                   settings.edge_translation_resolution, settings.edge_rotation_resolution, settings.steer,
                   settings.points, settings.centre)

    @property
    def measured_points(self) -> np.ndarray:
        """The points edges are measured at (the origin without ``points``)."""
        return ORIGIN if self.points is None else self.points

    @property
    def measured_centre(self) -> np.ndarray:
        """The point (1, 3) the metric, the steps and the goal tolerance are measured at (the origin without ``centre``)."""
        return ORIGIN if self.centre is None else self.centre

    def distance(self, poses: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """Metric from each row of ``poses`` (n, 7) to ``pose``."""
        translation = largest_displacements(self.measured_centre, poses, pose)
        return translation + self.rotation_weight * quat_angles(poses[:, 3:7], pose[3:7])

    def path_length(self, waypoints) -> float:
        """Sum of the metric over consecutive poses, m."""
        return float(sum(self.distance(np.asarray(b, dtype=float)[None], np.asarray(a, dtype=float))[0]
                         for a, b in zip(waypoints[:-1], waypoints[1:])))

    def displacement(self, a: np.ndarray, b: np.ndarray) -> float:
        """How far the centre moves from ``a`` to ``b``, m."""
        return largest_displacement(self.measured_centre, a, b)

    def near(self, a: np.ndarray, b: np.ndarray, translation: float, rotation: float) -> bool:
        """Whether the centre is within ``translation`` (m) of where it is at ``b`` and the turn is under
        ``rotation`` (rad): the RRT's goal tolerance."""
        return self.displacement(a, b) < translation and rotation_angle(a, b) < rotation

    def steer(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """One step from ``a`` towards ``b`` (``b`` itself when it is within a step)."""
        step = self.max_translation_step
        angle = rotation_angle(a, b)
        # Along the screw each point's travel is the fraction of its whole travel; along the line, start
        # from the straight-line displacement and shorten below.
        reach = screw_travel(self.measured_centre, a, b) if self.steering == "screw" else self.displacement(a, b)
        fraction = min(1.0, step / max(reach, 1e-12), self.max_rotation_step / max(angle, 1e-12))
        if fraction >= 1.0:
            return b.copy()
        if self.steering == "screw":
            return screw_interpolate(a, b, fraction)
        # The straight line of the frame's origin and a slerp: the centre may move farther than the fraction
        # of its whole displacement; shorten until it moves at most a step.
        for _ in range(20):
            pose = interpolate(a, b, fraction)
            moved = self.displacement(a, pose)
            if moved <= step * (1 + 1e-9):
                return pose
            fraction *= 0.999 * step / moved
        return pose

    def edge_poses(self, a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
        """Poses strictly after ``a`` up to and including ``b`` along the screw motion, no point travelling
        more than the edge translation resolution (along its helix, so also in a straight line) and the
        turn at most the rotation resolution between consecutive ones."""
        travel = screw_travel(self.measured_points, a, b)
        steps = max(1, int(np.ceil(travel / self.edge_translation_resolution)),
                    int(np.ceil(rotation_angle(a, b) / self.edge_rotation_resolution)))
        poses = screw_path(a, b, np.arange(0, min(steps, MAX_EDGE_STEPS) + 1) / min(steps, MAX_EDGE_STEPS))
        poses[0], poses[-1] = a, b
        return list(poses[1:])


def on_object(settings, scene: Scene, tcp: np.ndarray):
    """``settings`` (an :class:`~mjcplan.planning.rrt.RRTSettings`) measured on the object: with
    :func:`object_points` of ``scene`` and the grasp's ``tcp`` (object frame) unless it has points of its own."""
    import dataclasses

    return dataclasses.replace(settings, points=object_points(scene, tcp) if settings.points is None else settings.points,
                               centre=scene.object.com if settings.centre is None else settings.centre)
