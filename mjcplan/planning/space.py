"""The object-pose space the planner searches (OMPL's state space: it owns the metric and interpolation,
the planner only asks it).

Poses are ``[x, y, z, qw, qx, qy, qz]`` (docs/design.md §2). The space gives:

- the metric ``|Δp| + rotation_weight · angle`` (:meth:`PoseSpace.distance`, :meth:`PoseSpace.path_length`),
  with ``rotation_weight`` in m/rad; :func:`rotation_weight` sets it from the object's size: half its
  largest reach from the centre of mass, so a turn weighs as the travel of the object's material;
- steering: one step from ``a`` towards ``b``, at most ``max_translation_step`` and ``max_rotation_step``,
  along the screw motion (``steering="screw"``, the default: two poses resting on the same edge stay on
  it) or along a straight line and a slerp (``"linear"``, the paper-fit planner's);
- edges: the poses between two nodes, checked one by one, always along the screw motion (whatever the
  steering) at most the edge resolutions apart. An object pivoting on an edge moves on a screw, so a pivot
  checked along its edge stays on its support.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjcplan.poses import interpolate, quat_angles, rotation_angle, screw_interpolate, screw_path
from mjcplan.scene import Scene

STEERING = ("screw", "linear")
MAX_EDGE_STEPS = 100000  # an edge is never cut finer than this, whatever its helix


def rotation_weight(scene: Scene) -> float:
    """Metric weight (m/rad): half the object's largest CoM-to-surface distance."""
    return 0.5 * float(np.max(np.linalg.norm(scene.object.mesh.vertices - scene.object.com, axis=1)))


@dataclass(frozen=True)
class PoseSpace:
    """The metric, steering and edge interpolation of object poses; see the module docstring."""

    rotation_weight: float = 0.3  # m per rad
    max_translation_step: float = 0.03  # m
    max_rotation_step: float = np.radians(6.0)  # rad
    edge_translation_resolution: float = 0.009  # m
    edge_rotation_resolution: float = np.radians(1.8)  # rad
    steering: str = "screw"

    @classmethod
    def from_settings(cls, settings) -> "PoseSpace":
        """The space an :class:`~mjcplan.planning.rrt.RRTSettings` describes."""
        return cls(settings.rotation_weight, settings.max_translation_step, settings.max_rotation_step,
                   settings.edge_translation_resolution, settings.edge_rotation_resolution, settings.steer)

    def distance(self, poses: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """Metric from each row of ``poses`` (n, 7) to ``pose``."""
        translation = np.linalg.norm(poses[:, :3] - pose[:3], axis=1)
        return translation + self.rotation_weight * quat_angles(poses[:, 3:7], pose[3:7])

    def path_length(self, waypoints) -> float:
        """Sum of the metric over consecutive poses, m."""
        return float(sum(np.linalg.norm(b[:3] - a[:3]) + self.rotation_weight * rotation_angle(a, b)
                         for a, b in zip(waypoints[:-1], waypoints[1:])))

    def steer(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """One step from ``a`` towards ``b`` (``b`` itself when it is within a step)."""
        translation = np.linalg.norm(b[:3] - a[:3])
        angle = rotation_angle(a, b)
        fraction = min(1.0, self.max_translation_step / max(translation, 1e-12), self.max_rotation_step / max(angle, 1e-12))
        if fraction >= 1.0:
            return b.copy()
        if self.steering == "screw":
            return screw_interpolate(a, b, fraction)
        return interpolate(a, b, fraction)

    def edge_poses(self, a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
        """Poses strictly after ``a`` up to and including ``b`` along the screw motion, consecutive ones at
        most the edge resolutions apart (the origin moves on a helix, longer than the chord: the count is
        raised until the spacing holds)."""
        res_t, res_r = self.edge_translation_resolution, self.edge_rotation_resolution
        steps = max(1, int(np.ceil(np.linalg.norm(b[:3] - a[:3]) / res_t)), int(np.ceil(rotation_angle(a, b) / res_r)))
        while True:
            poses = screw_path(a, b, np.arange(0, steps + 1) / steps)
            poses[0], poses[-1] = a, b
            spacing = np.linalg.norm(np.diff(poses[:, :3], axis=0), axis=1).max()
            if spacing <= res_t or steps > MAX_EDGE_STEPS:
                return list(poses[1:])
            steps = int(np.ceil(steps * spacing / res_t * 1.01))
