"""Is a grasp feasible at an object pose? Cheapest test first (fingers at the grasp width plus 2 mm):
``collided`` when the gripper alone, put at the TCP, cuts the environment; ``unreachable`` when the TCP
is beyond the arm's reach from any base position on the slide; ``unreachable`` when IK (mink, base along
x, hinges at 0, joints in range) does not reach the TCP to 1 mm and 0.5°; ``collided`` when the robot at
the IK solution penetrates the environment or the object (fingers and palm excepted)."""

from __future__ import annotations

import numpy as np

from mjcplan.contact.compliance import base_position_for_tcp, shoulder_position
from mjcplan.grasping.grasps import (
    COLLIDED,
    FEASIBLE,
    GRIPPER_COLLISION,
    IK_FAILED,
    INFEASIBLE_WIDTH,
    OUT_OF_REACH,
    ROBOT_COLLISION,
    TOO_WIDE,
    UNREACHABLE,
    Grasp,
    PoseCheck,
)
from mjcplan.robot.kinematics import ArmModel
from mjcplan.scene import Scene

WIDTH_CLEARANCE = 0.002  # m left between the open fingers and the material
IK_POSITION_TOLERANCE = 1e-3
IK_ROTATION_TOLERANCE = np.radians(0.5)


# ---------------------------------------------------------------------------------------------- filtering


def _ik_seeds(arm: ArmModel, tcp: np.ndarray) -> list[np.ndarray]:
    base_x = base_position_for_tcp(arm.scene, tcp[:3])
    seeds = []
    for j1_offset in (0.0, -0.6, 0.6):
        q = arm.q_rest.copy()
        q[arm.base_qpos] = base_x
        q[arm.arm_qpos[0]] += j1_offset
        seeds.append(q)
    return seeds


def reach_possible(scene: Scene, tcp: np.ndarray) -> bool:
    """Whether some base position on the slide brings the TCP within reach of the shoulder."""
    base_x = base_position_for_tcp(scene, tcp)
    return bool(np.linalg.norm(tcp - shoulder_position(scene, base_x)) <= scene.robot.tcp_reach)


def check_grasp(scene: Scene, grasp: Grasp, object_pose: np.ndarray, arm: ArmModel | None = None) -> PoseCheck:
    """Feasibility of ``grasp`` with the object at ``object_pose`` (see the module docstring)."""
    arm = arm or ArmModel(scene)
    return precheck_grasp(scene, grasp, object_pose, arm) or ik_check(scene, grasp, object_pose, arm)


def precheck_grasp(scene: Scene, grasp: Grasp, object_pose: np.ndarray, arm: ArmModel) -> PoseCheck | None:
    """The cheap tests of :func:`check_grasp` (width, the gripper alone against the environment, the
    reach from the slide): their rejection, or ``None`` when only IK can tell."""
    return precheck_grasps(scene, [grasp], object_pose, arm)[0]


def precheck_grasps(scene: Scene, grasps: list, object_pose: np.ndarray, arm: ArmModel) -> list:
    """:func:`precheck_grasp` of each of ``grasps`` at one object pose, the gripper's geometry moved to
    all the TCPs of a finger opening at once (:meth:`ArmModel.gripper_distances_many`). Leaves the
    fingers at the last opening asked."""
    max_width = scene.robot.gripper_max_opening - 2 * WIDTH_CLEARANCE
    checks: list = [None] * len(grasps)
    by_opening: dict = {}
    for k, grasp in enumerate(grasps):
        if grasp.width > max_width:
            checks[k] = PoseCheck(INFEASIBLE_WIDTH, f"{grasp.width * 1000:.0f} mm does not fit the {scene.robot.gripper_max_opening * 1000:.0f} mm gripper",
                                  cause=TOO_WIDE, miss=grasp.width - max_width)
        else:
            by_opening.setdefault(grasp.width + 2 * WIDTH_CLEARANCE, []).append(k)
    for opening, ks in by_opening.items():
        arm.set_fingers(opening)
        tcps = np.array([grasps[k].tcp_pose(object_pose) for k in ks])
        for k, tcp, distances in zip(ks, tcps, arm.gripper_distances_many(tcps)):
            hits = sorted(name for name, distance in distances.items() if distance < 0)
            if hits:
                checks[k] = PoseCheck(COLLIDED, "gripper cuts " + ", ".join(hits), cause=GRIPPER_COLLISION, geoms=tuple(hits),
                                      miss=-min(distances.values()))
            elif not reach_possible(scene, tcp[:3]):
                beyond = np.linalg.norm(tcp[:3] - shoulder_position(scene, base_position_for_tcp(scene, tcp[:3]))) - scene.robot.tcp_reach
                checks[k] = PoseCheck(UNREACHABLE, "TCP beyond the arm's reach from every base position", cause=OUT_OF_REACH,
                                      miss=float(beyond))
    return checks


def ik_check(scene: Scene, grasp: Grasp, object_pose: np.ndarray, arm: ArmModel) -> PoseCheck:
    """The expensive half of :func:`check_grasp`: IK from three seeds, then the robot's collisions."""
    tcp = grasp.tcp_pose(object_pose)
    arm.set_fingers(grasp.width + 2 * WIDTH_CLEARANCE)
    best, closest = None, np.inf
    for seed_q in _ik_seeds(arm, tcp):
        result = arm.solve_tcp(tcp, seed_q)
        closest = min(closest, result.position_error)
        if result.position_error < IK_POSITION_TOLERANCE and result.rotation_error < IK_ROTATION_TOLERANCE:
            collisions = arm.robot_collisions(result.q, object_pose)
            if not collisions:
                return PoseCheck(FEASIBLE, "", result.q, result.position_error, result.rotation_error)
            best = best or PoseCheck(COLLIDED, "robot cuts " + ", ".join(sorted({f"{a}-{b}" for a, b in collisions})),
                                     result.q, result.position_error, result.rotation_error, cause=ROBOT_COLLISION,
                                     geoms=tuple(sorted({b for _, b in collisions})))
    if best is not None:
        return best
    return PoseCheck(UNREACHABLE, "IK did not reach the TCP within 1 mm and 0.5 deg", cause=IK_FAILED, miss=float(closest))

