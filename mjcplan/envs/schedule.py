"""When the replay does what: the time parameterisation of the planned path (object, joint and base
speed limits), the spline that interpolates it, the phase durations, and the back-off after release."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mjcplan.errors import ParameterError
from mjcplan.poses import compose, rotation_angle
from mjcplan.scene import Scene

OBJECT_SPEED = 0.05  # m/s
OBJECT_TURN = 0.2  # rad/s
JOINT_SPEED = 0.3  # rad/s
BASE_SPEED = 0.05  # m/s
MIN_STEP_TIME = 0.02  # s per path step
FINGER_CLEARANCE = 0.002  # m each pad stands off the object before ``close``


@dataclass(frozen=True)
class ReplayTiming:
    """Durations of the phases that are not the planned motion (s), and the back-off distance (m)."""

    close: float = 0.5
    hold: float = 1.0
    open: float = 0.3
    back_off_time: float = 0.7  # the shortest back-off; longer where a joint would pass JOINT_SPEED
    rest: float = 1.0
    back_off: float = 0.05  # m, the shortest back-off (longer where the pads held material deeper in)
    relax: float = 0.5  # s between hold and open: the arm lets go of its load first (PlanPolicy)

    def __post_init__(self):
        for name in ("close", "hold", "open", "back_off_time", "rest", "back_off", "relax"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ParameterError(f"ReplayTiming.{name} must be a finite number >= 0, got {value!r}")


def time_parameterise(path: np.ndarray, qpos: np.ndarray, scene: Scene) -> np.ndarray:
    """Cumulative times (s) of each path step under the quasi-static speed limits, from 0: the object at
    most 5 cm/s and 0.2 rad/s, the arm joints 0.3 rad/s, the base 5 cm/s."""
    times = np.zeros(len(path))
    arm = scene.robot.arm_qpos_adr
    base = scene.robot.base_qpos_adr
    for i in range(1, len(path)):
        duration = max(
            np.linalg.norm(path[i, :3] - path[i - 1, :3]) / OBJECT_SPEED,
            rotation_angle(path[i - 1], path[i]) / OBJECT_TURN,
            np.max(np.abs(qpos[i, arm] - qpos[i - 1, arm])) / JOINT_SPEED,
            abs(qpos[i, base] - qpos[i - 1, base]) / BASE_SPEED,
            MIN_STEP_TIME,
        )
        times[i] = times[i - 1] + duration
    return times


def knot_velocities(velocities: np.ndarray) -> np.ndarray:
    """(N, nq) joint velocities at the N path poses from the N-1 steps' own: the mean of the two steps
    either side (the ends take their step's), so the reference's velocity is continuous across poses (the
    piecewise-linear reference jumped at each, by K_d Δq̇ in one physics step: the flip's J2 +0.09 of its
    limit at one pose, 0.91 -> 1.01)."""
    if len(velocities) == 0:
        return np.zeros((1, velocities.shape[1]))
    inner = 0.5 * (velocities[:-1] + velocities[1:])
    return np.vstack([velocities[:1], inner, velocities[-1:]])


def hermite(alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """The cubic Hermite basis at ``alpha`` in [0, 1] for the control points (p0, m0, p1, m1) (m the end
    slopes times the interval) and its derivative in ``alpha``: q = value @ points, dq/dα = slope @ points."""
    a2 = alpha * alpha
    a3 = a2 * alpha
    value = np.array([2 * a3 - 3 * a2 + 1, a3 - 2 * a2 + alpha, 3 * a2 - 2 * a3, a3 - a2])
    slope = np.array([6 * a2 - 6 * alpha, 3 * a2 - 4 * alpha + 1, 6 * alpha - 6 * a2, 3 * a2 - 2 * alpha])
    return value, slope


def smoothstep(alpha: float) -> tuple[float, float]:
    """(s, ds/dα) of s = 3α² − 2α³ on [0, 1]: a move that starts and ends at rest (the back-off; a
    linear ramp's velocity step put K_d q̇ into one physics step: 1.6x joint 4's limit on crate_push)."""
    return alpha * alpha * (3.0 - 2.0 * alpha), 6.0 * alpha * (1.0 - alpha)


def back_off_duration(arm_change: np.ndarray, minimum: float) -> float:
    """s for the back-off's smoothstep: ``minimum``, or longer so that no joint passes the move's
    ``JOINT_SPEED`` (the smoothstep's peak speed is 1.5x its mean)."""
    return max(float(minimum), 1.5 * float(np.max(np.abs(arm_change), initial=0.0)) / JOINT_SPEED)


def _site_pose(data: mujoco.MjData, site: int) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, data.site_xmat[site])
    return np.concatenate([data.site_xpos[site], quat])


def back_off_distance(scene: Scene, grasp, minimum: float) -> float:
    """m the hand backs off along its approach axis after letting go: ``minimum``, or far enough that the
    pads clear the material they held (the grasp's depth in from the edge, plus the pads' reach beyond the
    TCP towards it, plus 1 cm). A pad 58 mm in from an edge once stayed on it after a 5 cm back-off and
    held the object up through the rest phase."""
    reach = float(scene.robot.pad_centre[1] + scene.robot.pad_half_size[1])
    return max(float(minimum), float(grasp.depth) + reach + 0.01)


def open_hand_arm(scene: Scene, q_final: np.ndarray, grasp):
    """(the planning model's :class:`~mjcplan.robot.kinematics.ArmModel` with its fingers open to let go of
    ``grasp``, its qpos at the scene configuration ``q_final``, kinematics computed): where a release starts."""
    from mjcplan.robot.kinematics import ArmModel  # the planning model: built only when a release is replayed

    arm = ArmModel(scene)
    arm.set_fingers(min(grasp.width + 4 * FINGER_CLEARANCE, scene.robot.gripper_max_opening))
    q = np.zeros(arm.model.nq)
    q[arm.base_qpos] = q_final[scene.robot.base_qpos_adr]
    q[arm.arm_qpos] = q_final[scene.robot.arm_qpos_adr]
    q = arm.with_fingers(q)
    arm.data.qpos[:] = q
    mujoco.mj_kinematics(arm.model, arm.data)
    return arm, q


def back_off_configuration(scene: Scene, q_final: np.ndarray, grasp, distance: float) -> np.ndarray:
    """The scene qpos with the TCP ``distance`` back along its approach axis from where it is at ``q_final``
    (IK on the planning model, seeded at ``q_final``; the best effort if IK does not converge)."""
    arm, q = open_hand_arm(scene, q_final, grasp)
    tcp = _site_pose(arm.data, arm.tcp_site)
    target = compose(tcp, np.array([0.0, 0.0, -distance, 1.0, 0.0, 0.0, 0.0]))  # -z of the TCP: out along the approach
    result = arm.solve_tcp(target, q)
    out = q_final.copy()
    out[scene.robot.base_qpos_adr] = result.q[arm.base_qpos]
    out[scene.robot.arm_qpos_adr] = result.q[arm.arm_qpos]
    return out

