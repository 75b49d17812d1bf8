"""When is the object at its goal? A scene's goal tolerance and symmetry (docs/design.md §2), and the errors
a verdict compares with them.

A scene may state, as ``<custom><numeric>`` entries of its own file (all optional):

    <numeric name="goal_position_tolerance" data="0.02"/>    m, how far the centre of mass may end from the goal's
    <numeric name="goal_rotation_tolerance" data="0.0873"/>  rad, how far the object may end turned from the goal
    <numeric name="goal_symmetry_axis" data="1 0 0"/>        a direction in the object frame: any turn about the
                                                              axis along it through the centre of mass is the goal

Without them the replay's tolerances hold: 2 cm and 5 deg. The position error is measured at the centre of
mass (where the object's frame sits is the scene writer's choice, so nothing may depend on it), and with a
symmetry axis the rotation error is the angle between that axis at the object and at the goal: the least
rotation angle over every turn about the axis (a rotation turns every direction by at most its angle, and the
swing that takes one axis onto the other achieves it). The axis is a direction, so it does not depend on where
the frame's origin is either. Bad values are a one-line :class:`~mjcplan.errors.SceneError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mjcplan.errors import SceneError
from mjcplan.poses import rotation_angle

DEFAULT_POSITION_TOLERANCE = 0.02  # m
DEFAULT_ROTATION_TOLERANCE = math.radians(5.0)  # rad
POSITION_NUMERIC = "goal_position_tolerance"
ROTATION_NUMERIC = "goal_rotation_tolerance"
AXIS_NUMERIC = "goal_symmetry_axis"
GOAL_NUMERICS = (POSITION_NUMERIC, ROTATION_NUMERIC, AXIS_NUMERIC)
MAX_POSITION_TOLERANCE = 1.0  # m: beyond this the goal says nothing about where the object goes


@dataclass(frozen=True)
class GoalTolerance:
    """How near the goal the object must end: ``position`` (m, at the centre of mass), ``rotation`` (rad),
    ``symmetry_axis`` (a unit direction in the object frame, or None: the full rotation counts)."""

    position: float = DEFAULT_POSITION_TOLERANCE
    rotation: float = DEFAULT_ROTATION_TOLERANCE
    symmetry_axis: tuple | None = None

    def errors(self, pose: np.ndarray, goal: np.ndarray, com: np.ndarray) -> tuple[float, float]:
        """(m, rad): the centre of mass ``com`` (object frame) at ``pose`` from where it is at ``goal``, and the
        rotation from the goal's, less any turn about the symmetry axis."""
        rot, rot_goal = _matrix(pose[3:]), _matrix(goal[3:])
        com = np.asarray(com, dtype=float)
        offset = (pose[:3] + rot @ com) - (goal[:3] + rot_goal @ com)
        if self.symmetry_axis is None:
            return float(np.linalg.norm(offset)), float(rotation_angle(pose, goal))
        axis = np.array(self.symmetry_axis)
        cosine = float((rot @ axis) @ (rot_goal @ axis))
        return float(np.linalg.norm(offset)), float(math.acos(min(1.0, max(-1.0, cosine))))

    def within(self, position_error: float, rotation_error: float) -> bool:
        return bool(position_error <= self.position and rotation_error <= self.rotation)

    def describe(self) -> str:
        """"2.0 cm / 5.0 deg" (", any turn about (1, 0, 0)" with a symmetry axis)."""
        text = f"{self.position * 100:.1f} cm / {math.degrees(self.rotation):.1f} deg"
        if self.symmetry_axis is not None:
            text += ", any turn about (" + ", ".join(f"{v:.3g}" for v in self.symmetry_axis) + ")"
        return text


def _matrix(quat: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def _numeric(model: mujoco.MjModel, name: str) -> np.ndarray | None:
    nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if nid < 0:
        return None
    adr, size = int(model.numeric_adr[nid]), int(model.numeric_size[nid])
    return np.array(model.numeric_data[adr : adr + size], dtype=float)


def _single(values: np.ndarray, name: str, path, unit: str) -> float:
    if values.size != 1 or not np.isfinite(values[0]) or not values[0] > 0:
        shown = " ".join(f"{v:g}" for v in values) or "nothing"
        raise SceneError(f"{path}: <numeric name='{name}'> must be one positive number ({unit}), got {shown}")
    return float(values[0])


def read_goal_tolerance(model: mujoco.MjModel, path) -> GoalTolerance:
    """The scene's goal tolerance from its ``<custom><numeric>`` entries (the module docstring)."""
    for nid in range(model.nnumeric):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_NUMERIC, nid) or ""
        if name.startswith("goal_") and name not in GOAL_NUMERICS:
            raise SceneError(f"{path}: unknown <numeric name='{name}'>: a goal's entries are {', '.join(GOAL_NUMERICS)}")
    position, rotation, axis = (_numeric(model, name) for name in GOAL_NUMERICS)
    tolerance = GoalTolerance()
    if position is not None:
        value = _single(position, POSITION_NUMERIC, path, "m")
        if value > MAX_POSITION_TOLERANCE:
            raise SceneError(f"{path}: <numeric name='{POSITION_NUMERIC}'> is {value:g} m, more than "
                             f"{MAX_POSITION_TOLERANCE:g} m: it is in metres (2 cm is 0.02)")
        tolerance = GoalTolerance(value, tolerance.rotation)
    if rotation is not None:
        value = _single(rotation, ROTATION_NUMERIC, path, "rad")
        if value > math.pi:
            raise SceneError(f"{path}: <numeric name='{ROTATION_NUMERIC}'> is {value:g}, more than pi: it is in "
                             f"radians (5 deg is {math.radians(5):.4f})")
        tolerance = GoalTolerance(tolerance.position, value)
    if axis is not None:
        norm = float(np.linalg.norm(axis)) if axis.size == 3 and np.all(np.isfinite(axis)) else 0.0
        if not norm > 1e-9:
            shown = " ".join(f"{v:g}" for v in axis) or "nothing"
            raise SceneError(f"{path}: <numeric name='{AXIS_NUMERIC}'> must be 3 numbers, a nonzero direction in the "
                             f"object frame, got {shown}")
        tolerance = GoalTolerance(tolerance.position, tolerance.rotation, tuple(float(v) for v in axis / norm))
    return tolerance
