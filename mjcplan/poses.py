"""Object poses: 7-vectors ``[x, y, z, qw, qx, qy, qz]`` in the world frame (MuJoCo's order).

The algebra is mink's Lie groups (:class:`mink.SE3`, :class:`mink.SO3`, parameters ``[qw, qx, qy, qz,
x, y, z]``); :func:`to_se3` / :func:`from_se3` convert, and every pose this module returns has
``qw >= 0`` (``q`` and ``-q`` are the same rotation). With ``T_a``, ``T_b`` the poses as transforms:

- ``compose(a, b) = T_a T_b``, ``inverse(a) = T_a^{-1}``;
- ``rotation_angle(a, b) = ‖log(R_a^{-1} R_b)‖`` in [0, π], the shortest arc (:func:`rotation_log`: an
  exact half turn is the one place mink's ``SO3.log`` gets wrong, it returns 0 there);
- ``interpolate(a, b, s)``: ``p_a + s (p_b - p_a)`` and ``R_a exp(s log(R_a^{-1} R_b))`` (slerp);
- ``screw_interpolate(a, b, s) = T_a exp(s ξ)`` with the twist ``ξ = [v, ω] = log(T_a^{-1} T_b)``
  (:func:`screw_twist`): the screw motion (Chasles) from a to b, a turn about one fixed line with a slide
  along it. It is mink's ``SE3.interpolate`` (but for the half turn). An object pivoting on an edge moves exactly like this, so the
  edge stays put at every fraction (a straight line plus slerp about the object's origin would lift it).
  ``long_way`` turns the other way round the same line: ``ω' = ω (θ - 2π)/θ`` with ``θ = ‖ω‖`` and
  ``v' = J_l(ω')^{-1} t`` (``J_l`` SO(3)'s left Jacobian, ``t`` the relative translation), so that
  ``exp(ξ') = exp(ξ)``; for a half turn the two senses are equally short and only the scene can tell.
  (mink's ``SE3.exp`` keeps about 11 digits for turns of 1e-5..1e-3 rad, where its ``1 - cos θ`` cancels;
  :func:`screw_path` does not have that loss.)

Two functions have a vectorised numpy path, because the RRT calls them per edge and per nearest-node
query (medians on 2 loaded cores: 50 screw poses in one call 450 µs, against 50 × 85 µs through
``SE3.exp``, which is the faster for one pose, 85 against 280 µs; the angles from 2000 tree nodes 27 µs,
as fast as ``2 arccos |p·q|`` alone, against 2000 × 1.4 µs one by one):

- :func:`screw_path`, the screw at many fractions: ``exp(s ξ)`` has the closed form rotation
  ``exp(s ω)`` and translation ``s v + c_1(s) ω × v + c_2(s) ω × (ω × v)`` with
  ``c_1 = (1 - cos sθ)/θ² = 2 sin²(sθ/2)/θ²``, ``c_2 = (sθ - sin sθ)/θ³`` (``J_l(sω) s v`` expanded);
- :func:`quat_angles`, the angle between one quaternion and many: for unit 4-vectors ``p``, ``q`` with
  ``p·q ≥ 0`` (else ``-q``) at an angle α in R⁴, the rotation angle is ``2α = 2 arccos(p·q)``, and where
  ``p·q > 1 - 10⁻⁴`` (turns under 1.6°), where arccos loses half the digits, ``4 arcsin(‖p - q‖ / 2)``.

The tests check both against mink to 1e-12. :func:`quat_angle` and :func:`rotation_log` are MuJoCo's
``mju_subQuat`` (mink's ``SO3`` is built on MuJoCo's C quaternion routines too), seven times faster than
the same through ``SO3`` objects (1.4 against 9 µs) and right at the half turn.
"""

from __future__ import annotations

import math

import mink
import mujoco
import numpy as np
from mink.lie.utils import skew
from scipy.spatial.transform import Rotation

from mjcplan.errors import PoseError, short

UNIT_QUAT_TOLERANCE = 1e-6
SMALL_ANGLE = 1e-9  # rad: below it a relative rotation is none (the screw degenerates to a slide)
NEAR_ONE = 1.0 - 1e-4  # |p·q| above it: quat_angles uses the chord form (arccos' slope there is at most 71)


def as_pose(pose, name: str = "pose") -> np.ndarray:
    """Return ``pose`` as a float (7,) array, or raise :class:`PoseError` saying what is wrong (complex
    numbers, whose imaginary part a float conversion would drop, and booleans are refused)."""
    try:
        raw = np.asarray(pose)
        real = not (raw.dtype.kind in "cb" or (raw.dtype.kind == "O" and any(isinstance(v, (complex, bool)) for v in raw.flat)))
        arr = raw.astype(float) if real else None
    except (TypeError, ValueError):  # "abc", a dict, [0, 0, "z", ...], ragged lists: not numbers at all
        raise PoseError(f"{name} must be 7 numbers [x, y, z, qw, qx, qy, qz], got {type(pose).__name__} {short(pose)}") from None
    if arr is None:
        raise PoseError(f"{name} must be 7 real numbers [x, y, z, qw, qx, qy, qz], got {raw.dtype} {short(pose)}")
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


# ---------------------------------------------------------------------- conversions


def to_se3(pose: np.ndarray) -> mink.SE3:
    """A pose as mink's transform."""
    return mink.SE3(np.concatenate([pose[3:7], pose[:3]]).astype(float))


def from_se3(transform: mink.SE3) -> np.ndarray:
    """mink's transform as a pose, ``qw >= 0``."""
    params = transform.wxyz_xyz
    quat = params[:4] if params[0] >= 0 else -params[:4]
    return np.concatenate([params[4:], quat])


def rotation(pose: np.ndarray) -> Rotation:
    """The rotation part of a pose, as scipy's (for batches of points and its conversions)."""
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


# ---------------------------------------------------------------------- group operations


def compose(pose_a: np.ndarray, pose_b: np.ndarray) -> np.ndarray:
    """``a ∘ b``: pose ``b`` (expressed in frame ``a``) in the world frame."""
    return from_se3(to_se3(pose_a) @ to_se3(pose_b))


def inverse(pose: np.ndarray) -> np.ndarray:
    """The inverse transform of a pose."""
    return from_se3(to_se3(pose).inverse())


def quat_angle(quat_a: np.ndarray, quat_b: np.ndarray) -> float:
    """Angle (rad, [0, π]) of the rotation from unit quaternion ``quat_a`` to ``quat_b`` (``[qw, qx, qy, qz]``)."""
    omega = rotation_log(quat_a, quat_b)
    return math.hypot(omega[0], omega[1], omega[2])


def quat_angles(quats: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """:func:`quat_angle` from each row of ``quats`` (N, 4) to ``quat`` (4,), vectorised (module docstring)."""
    quats = np.asarray(quats, dtype=float)
    dots = quats @ quat
    angles = 2.0 * np.arccos(np.minimum(np.abs(dots), 1.0))
    near = np.flatnonzero(np.abs(dots) > NEAR_ONE)  # where arccos loses digits: the chord form
    if near.size:
        difference = quats[near] - np.copysign(1.0, dots[near])[:, None] * quat
        chord = np.sqrt(np.einsum("ij,ij->i", difference, difference))
        angles[near] = 4.0 * np.arcsin(np.minimum(0.5 * chord, 1.0))
    return angles


def rotation_angle(pose_a: np.ndarray, pose_b: np.ndarray) -> float:
    """Angle (rad) of the relative rotation between two poses (shortest arc)."""
    return quat_angle(pose_a[3:7], pose_b[3:7])


# ---------------------------------------------------------------------- interpolation


def rotation_log(quat_a: np.ndarray, quat_b: np.ndarray) -> np.ndarray:
    """``ω = log(R_a^{-1} R_b)`` (3,), in ``a``'s frame, the shortest arc (``‖ω‖ ≤ π``).

    MuJoCo's ``mju_subQuat``, not ``SO3.log``: mink's log multiplies the quaternion by ``sign(qw)``,
    which is 0 for an exact half turn (``qw = 0``), and returns no rotation at all there."""
    omega = np.empty(3)
    mujoco.mju_subQuat(omega, np.ascontiguousarray(quat_b, dtype=float), np.ascontiguousarray(quat_a, dtype=float))
    return omega


def interpolate(pose_a: np.ndarray, pose_b: np.ndarray, fraction: float) -> np.ndarray:
    """Straight line in position, shortest-arc slerp in rotation; ``fraction`` in [0, 1]."""
    turn = rotation_log(pose_a[3:7], pose_b[3:7])
    quat = (mink.SO3(np.asarray(pose_a[3:7], dtype=float)) @ mink.SO3.exp(fraction * turn)).wxyz
    position = pose_a[:3] + fraction * (pose_b[:3] - pose_a[:3])
    return np.concatenate([position, quat if quat[0] >= 0 else -quat])


def screw_twist(pose_a: np.ndarray, pose_b: np.ndarray, long_way: bool = False) -> np.ndarray:
    """The twist ``[v, ω]`` (6,) in ``a``'s frame with ``T_a exp(ξ) = T_b`` (module docstring).

    mink's ``SE3.log``, but for two cases where its rotation part is not the one wanted: an exact half
    turn (its ``SO3.log`` returns 0) and the long way; there ``v = J_l(ω)^{-1} t`` with mink's
    ``SO3.ljacinv``, accurate at these angles (|θ| ≥ π; at small θ its 1 - cos θ loses the digits)."""
    relative = to_se3(pose_a).inverse() @ to_se3(pose_b)
    twist = relative.log()
    omega = rotation_log(pose_a[3:7], pose_b[3:7])
    angle = float(np.linalg.norm(omega))
    if long_way and angle >= SMALL_ANGLE:
        omega = omega * (angle - 2.0 * np.pi) / angle
    elif np.abs(twist[3:] - omega).max() <= 1e-12:
        return twist
    return np.concatenate([mink.SO3.ljacinv(omega) @ relative.translation(), omega])


def screw_interpolate(pose_a: np.ndarray, pose_b: np.ndarray, fraction: float, long_way: bool = False) -> np.ndarray:
    """The screw motion from ``a`` to ``b`` at ``fraction`` (module docstring); ``long_way`` turns the other
    way round the same line. Without rotation it is the straight line."""
    twist = screw_twist(pose_a, pose_b, long_way)
    if np.linalg.norm(twist[3:]) < SMALL_ANGLE:
        return np.concatenate([pose_a[:3] + fraction * (pose_b[:3] - pose_a[:3]), pose_a[3:7]])
    return from_se3(to_se3(pose_a) @ mink.SE3.exp(fraction * twist))


def screw_path(pose_a: np.ndarray, pose_b: np.ndarray, fractions: np.ndarray, long_way: bool = False) -> np.ndarray:
    """:func:`screw_interpolate` at many fractions at once: (len(fractions), 7), by the closed form of the
    module docstring in one numpy pass (the RRT's edges need hundreds of thousands of poses)."""
    fractions = np.asarray(fractions, dtype=float)
    twist = screw_twist(pose_a, pose_b, long_way)
    v, omega = twist[:3], twist[3:]
    angle = float(np.linalg.norm(omega))
    if angle < SMALL_ANGLE:
        positions = pose_a[:3] + fractions[:, None] * (pose_b[:3] - pose_a[:3])
        return np.hstack([positions, np.tile(pose_a[3:7], (len(fractions), 1))])
    turns = fractions * angle
    c1 = 2.0 * np.sin(0.5 * turns) ** 2 / angle**2  # (1 - cos sθ)/θ², without the cancellation at small sθ
    c2 = (turns - np.sin(turns)) / angle**3
    w_v = skew(omega) @ v  # ω × v (np.cross costs 10 µs on 3-vectors)
    local = fractions[:, None] * v + c1[:, None] * w_v + c2[:, None] * (skew(omega) @ w_v)
    rot_a = rotation(pose_a)
    positions = rot_a.apply(local) + pose_a[:3]
    xyzw = (rot_a * Rotation.from_rotvec(fractions[:, None] * omega)).as_quat()
    quats = np.column_stack([xyzw[:, 3], xyzw[:, :3]])
    quats[quats[:, 0] < 0] *= -1.0
    return np.hstack([positions, quats])


# ---------------------------------------------------------------------- motion of the object's points
#
# How far an object moves is measured on its material, never at its frame's origin, which a scene's author
# places freely (docs/design.md §7): ``points`` (k, 3) are points in the object frame (its convex hull's
# vertices). Both measures below are convex in the point (the norm of an affine map), so over a convex body
# their largest value is at one of its hull's vertices: the vertices give the exact largest over the body.


def quat_matrices(quats: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of unit quaternions ``[qw, qx, qy, qz]`` (n, 4), vectorised."""
    w, x, y, z = np.asarray(quats, dtype=float).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


def largest_displacements(points: np.ndarray, poses: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """For each row of ``poses`` (n, 7), the largest straight-line distance any of ``points`` (object frame)
    is from where it is at ``pose``, m (n,). A metric on poses: the largest of k Euclidean distances."""
    poses = np.asarray(poses, dtype=float)
    points = np.asarray(points, dtype=float)
    # (R_i - R) p + (t_i - t) for every pose i and point p: one (n, 3, 3) difference, one product.
    rotations = quat_matrices(poses[:, 3:7]) - quat_matrices(pose[None, 3:7])
    moved = np.einsum("nij,kj->nki", rotations, points) + (poses[:, None, :3] - pose[:3])
    return np.sqrt(np.einsum("nki,nki->nk", moved, moved)).max(axis=1)


def largest_displacement(points: np.ndarray, pose_a: np.ndarray, pose_b: np.ndarray) -> float:
    """The largest distance between where one of ``points`` (object frame) is at ``pose_a`` and at ``pose_b``, m."""
    return float(largest_displacements(points, np.asarray(pose_b, dtype=float)[None], np.asarray(pose_a, dtype=float))[0])


def screw_travel(points: np.ndarray, pose_a: np.ndarray, pose_b: np.ndarray) -> float:
    """The longest path any of ``points`` (object frame) traces along the screw motion from ``a`` to ``b``
    (:func:`screw_interpolate`), m. With the twist ``[v, ω]`` (:func:`screw_twist`, in ``a``'s frame), the
    point ``p`` moves at the constant speed ``|v + ω × p|`` along its helix, so the travel up to a fraction
    ``s`` is ``s`` times this and the straight-line displacement is never more."""
    twist = screw_twist(pose_a, pose_b)
    velocities = twist[:3] + np.cross(twist[3:], np.asarray(points, dtype=float))
    return float(np.sqrt(np.einsum("ki,ki->k", velocities, velocities)).max())
