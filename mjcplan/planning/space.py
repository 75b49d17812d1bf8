"""The object-pose space the planner searches (OMPL's state space: it owns the metric and interpolation,
the planner only asks it).

Poses are ``[x, y, z, qw, qx, qy, qz]`` (docs/design.md §2). Motion is measured on the object, never at its
frame's origin, which a scene's author places freely (docs/design.md §7): the space holds object-frame
points, ``centre`` for the metric, the steps and the goal tolerance, ``points`` for the edges;
:func:`on_object` sets both to the object's centre of mass, what :func:`mjcplan.plan` measures at
(:func:`object_points`, the convex hull's vertices and the TCP, bound the whole object and the hand, for
who asks for them). The space gives:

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
  steering), so many that no point moves more than ``edge_translation_resolution`` between consecutive
  ones and the turn is at most ``edge_rotation_resolution``. An object pivoting on an edge moves on a
  screw, so a pivot checked along its edge stays on its support.

Without ``centre`` and ``points`` (a bare ``PoseSpace()``, toy problems with no object) both are the frame's
origin.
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
    quat_matrices,
    rotation_angle,
    screw_interpolate,
    screw_path,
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
        fraction = min(1.0, step / max(self.displacement(a, b), 1e-12), self.max_rotation_step / max(angle, 1e-12))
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
        """Poses strictly after ``a`` up to and including ``b`` along the screw motion, no point moving more
        than the edge translation resolution and the turn at most the rotation resolution between
        consecutive ones (a point off the screw's axis moves on a helix, longer than the chord: the count is
        raised until the spacing holds)."""
        points, res_t = self.measured_points, self.edge_translation_resolution
        steps = max(1, int(np.ceil(largest_displacement(points, a, b) / res_t)),
                    int(np.ceil(rotation_angle(a, b) / self.edge_rotation_resolution)))
        while True:
            poses = screw_path(a, b, np.arange(0, steps + 1) / steps)
            poses[0], poses[-1] = a, b
            spacing = max_spacing(points, poses)
            if spacing <= res_t or steps > MAX_EDGE_STEPS:
                return list(poses[1:])
            steps = int(np.ceil(steps * spacing / res_t * 1.01))


def max_spacing(points: np.ndarray, poses: np.ndarray) -> float:
    """The largest displacement of any of ``points`` (object frame) between consecutive ``poses``, m."""
    world = np.einsum("nij,kj->nki", quat_matrices(poses[:, 3:7]), points) + poses[:, None, :3]
    return float(np.sqrt(np.einsum("nki,nki->nk", np.diff(world, axis=0), np.diff(world, axis=0))).max())


def on_object(settings, scene: Scene):
    """``settings`` (an :class:`~mjcplan.planning.rrt.RRTSettings`) measured on the object: its ``points`` and
    ``centre``, unless it has its own, the object's centre of mass (docs/design.md §7)."""
    import dataclasses

    com = scene.object.com
    return dataclasses.replace(settings, points=com[None] if settings.points is None else settings.points,
                               centre=com if settings.centre is None else settings.centre)
