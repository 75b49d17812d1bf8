"""Object poses: 7-vectors ``[x, y, z, qw, qx, qy, qz]`` in the world frame (MuJoCo's order).

All rotation algebra goes through library code: :class:`scipy.spatial.transform.Rotation`, and for the
two functions the planner calls hundreds of thousands of times (:func:`rotation_angle`,
:func:`interpolate`) MuJoCo's C quaternion routines (``mju_subQuat``, ``mju_quatIntegrate``), which are
about 30 times faster than building scipy rotations. This module converts between MuJoCo's scalar-first
quaternions and scipy's scalar-last ones, and validates user input.
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from .errors import PoseError

UNIT_QUAT_TOLERANCE = 1e-6


def as_pose(pose, name: str = "pose") -> np.ndarray:
    """Return ``pose`` as a float (7,) array, or raise :class:`PoseError` saying what is wrong."""
    try:
        arr = np.asarray(pose, dtype=float)
    except (TypeError, ValueError):  # "abc", a dict, [0, 0, "z", ...]: not numbers at all
        raise PoseError(f"{name} must be 7 numbers [x, y, z, qw, qx, qy, qz], got {type(pose).__name__} {str(pose)[:60]}") from None
    if arr.shape != (7,):
        raise PoseError(f"{name} must be 7 numbers [x, y, z, qw, qx, qy, qz], got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise PoseError(f"{name} contains NaN or infinity: {arr.tolist()}")
    norm = np.linalg.norm(arr[3:])
    if abs(norm - 1.0) > UNIT_QUAT_TOLERANCE:
        raise PoseError(
            f"{name} quaternion has norm {norm:.6g}, not 1: normalise [qw, qx, qy, qz] before passing it"
        )
    return arr


def rotation(pose: np.ndarray) -> Rotation:
    """The rotation part of a pose."""
    qw, qx, qy, qz = pose[3:7]
    return Rotation.from_quat([qx, qy, qz, qw])


def make_pose(position, rot: Rotation) -> np.ndarray:
    """Pose from a position and a scipy rotation (quaternion sign fixed to qw >= 0)."""
    qx, qy, qz, qw = rot.as_quat()
    quat = np.array([qw, qx, qy, qz])
    if quat[0] < 0:
        quat = -quat
    return np.concatenate([np.asarray(position, dtype=float), quat])


def transform_points(pose: np.ndarray, points_local: np.ndarray) -> np.ndarray:
    """Map points given in the pose's frame to the world frame."""
    return rotation(pose).apply(points_local) + pose[:3]


def compose(pose_a: np.ndarray, pose_b: np.ndarray) -> np.ndarray:
    """``a ∘ b``: pose ``b`` (expressed in frame ``a``) in the world frame."""
    rot_a = rotation(pose_a)
    return make_pose(rot_a.apply(pose_b[:3]) + pose_a[:3], rot_a * rotation(pose_b))


def inverse(pose: np.ndarray) -> np.ndarray:
    """The inverse transform of a pose."""
    rot_inv = rotation(pose).inv()
    return make_pose(-rot_inv.apply(pose[:3]), rot_inv)


def rotation_angle(pose_a: np.ndarray, pose_b: np.ndarray) -> float:
    """Angle (rad) of the relative rotation between two poses (shortest arc)."""
    relative = np.empty(3)
    mujoco.mju_subQuat(relative, np.ascontiguousarray(pose_b[3:7], dtype=float), np.ascontiguousarray(pose_a[3:7], dtype=float))
    return float(np.linalg.norm(relative))


def interpolate(pose_a: np.ndarray, pose_b: np.ndarray, fraction: float) -> np.ndarray:
    """Straight line in position, shortest-arc slerp in rotation; ``fraction`` in [0, 1]."""
    relative = np.empty(3)  # q_b = q_a * exp(relative), in q_a's frame
    quat_a = np.ascontiguousarray(pose_a[3:7], dtype=float)
    mujoco.mju_subQuat(relative, np.ascontiguousarray(pose_b[3:7], dtype=float), quat_a)
    quat = quat_a.copy()
    mujoco.mju_quatIntegrate(quat, relative, float(fraction))
    if quat[0] < 0:
        quat = -quat
    return np.concatenate([pose_a[:3] + fraction * (pose_b[:3] - pose_a[:3]), quat])


def screw_interpolate(pose_a: np.ndarray, pose_b: np.ndarray, fraction: float, long_way: bool = False) -> np.ndarray:
    """Interpolate along the screw motion (Chasles) that takes ``pose_a`` to ``pose_b``: a rotation about a
    fixed line plus a slide along it. An object pivoting on an edge moves exactly like this, so the edge
    stays put at every fraction (a straight line plus slerp about the object's origin would lift it).

    ``long_way`` turns the other way round the same axis (angle θ - 2π instead of θ): for a half turn the
    two are equally short and only the scene can tell which one is meant.
    """
    rel = rotation(pose_b) * rotation(pose_a).inv()  # world-frame rotation from a to b
    rotvec = rel.as_rotvec()
    angle = float(np.linalg.norm(rotvec))
    translation = pose_b[:3] - rel.apply(pose_a[:3])  # x_b = rel(x_a) + translation for every point
    if angle < 1e-9:
        return make_pose(pose_a[:3] + fraction * (pose_b[:3] - pose_a[:3]), rotation(pose_a))
    axis = rotvec / angle
    slide = float(axis @ translation)
    # A point c on the screw axis: (I - R) c = translation - slide * axis (least squares: I - R is singular along the axis).
    matrix = np.eye(3) - rel.as_matrix()
    centre = np.linalg.lstsq(matrix, translation - slide * axis, rcond=None)[0]
    turn = (angle - 2.0 * np.pi if long_way else angle) * fraction
    step = Rotation.from_rotvec(axis * turn)
    position = step.apply(pose_a[:3] - centre) + centre + fraction * slide * axis
    return make_pose(position, step * rotation(pose_a))


def screw_path(pose_a: np.ndarray, pose_b: np.ndarray, fractions: np.ndarray, long_way: bool = False) -> np.ndarray:
    """:func:`screw_interpolate` at many fractions at once: (len(fractions), 7). One batch of rotations
    instead of one scipy call per pose (the RRT's edges need hundreds of thousands)."""
    fractions = np.asarray(fractions, dtype=float)
    rot_a = rotation(pose_a)
    rel = rotation(pose_b) * rot_a.inv()
    rotvec = rel.as_rotvec()
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-9:
        positions = pose_a[:3] + fractions[:, None] * (pose_b[:3] - pose_a[:3])
        quats = np.tile(pose_a[3:7], (len(fractions), 1))
        return np.hstack([positions, quats])
    translation = pose_b[:3] - rel.apply(pose_a[:3])
    axis = rotvec / angle
    slide = float(axis @ translation)
    centre = np.linalg.lstsq(np.eye(3) - rel.as_matrix(), translation - slide * axis, rcond=None)[0]
    turns = (angle - 2.0 * np.pi if long_way else angle) * fractions
    steps = Rotation.from_rotvec(axis[None, :] * turns[:, None])
    positions = steps.apply(pose_a[:3] - centre) + centre + fractions[:, None] * slide * axis
    xyzw = (steps * rot_a).as_quat()
    quats = np.column_stack([xyzw[:, 3], xyzw[:, :3]])
    quats[quats[:, 0] < 0] *= -1.0
    return np.hstack([positions, quats])
