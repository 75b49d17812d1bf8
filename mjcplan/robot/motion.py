"""Robot motion along the object path (paper Sec. V, eq. 3): mink differential IK per path step.

For each object pose of the path the hand target is ``pose ∘ grasp``. Starting from the grasp's IK
solution at the start pose, each step solves, until the TCP is within ε_p = 5 mm and ε_R = 2° (at most
``max_iterations`` QPs, daqp):

- a FrameTask on ``tcp`` (the paper's FK constraint, as a task), with mink's damping as the ‖Δq‖²
  objective of eq. 3 (least joint motion);
- ConfigurationLimit (joint ranges) and VelocityLimit (joint speed per QP);
- collision avoidance of the arm links and the gripper against the environment, and of the arm links
  (not the gripper, which holds it) against the object at the path pose (mink's CollisionAvoidanceLimit,
  5 mm clearance);
- :class:`~mjcplan.robot.limits.JointTorqueLimit` with the plan's hand wrench at that step;
- :class:`~mjcplan.robot.limits.BaseStepLimit`: the base moves along x only, by at most d_x per path step (the
  compliance hinges do not exist in the planning model: they stay at 0).

A step that does not converge, or whose torques exceed the limits, fails the trajectory with a reason
(:func:`missed_step_reason`: which limit held the arm, by how much, what to change; the grasp loop then
moves on). Where the base was at its step limit (``base_outrun``), the planner cuts the path finer there
and solves again (:func:`mjcplan.planning.executed.follow_the_hand`). ``torque_limit=False`` gives the
paper's baseline: the same sequential IK without the torque constraint.
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from mjcplan.robot.kinematics import GRIPPER_BODIES, ArmModel, ik_velocity
from mjcplan.robot.limits import BaseStepLimit, JointTorqueLimit
from mjcplan.scene import Scene

POSITION_TOLERANCE = 5e-3  # m, ε_p
ROTATION_TOLERANCE = np.radians(2.0)  # rad, ε_R
JOINT_SPEED_PER_QP = 0.2  # rad per QP iteration (dt = 1): keeps the linearisations valid
SHOULDER, WRIST = "link2", "link6"  # bodies whose origins lie on joint 2's and joint 6's axes
STRETCHED = 1e-3  # m: the wrist this near its reach is at full stretch (the TCP Jacobian loses a rank there)
NEAR_MISS = 2.0  # a step that ends within this times the tolerances, no limit holding it, is cut finer and solved again


@dataclass
class RobotTrajectory:
    success: bool
    reason: str
    qpos: np.ndarray  # (N, scene nq): data.qpos[:] = qpos[i] shows step i
    arm_q: np.ndarray  # (N, planning nq): base_x, joint1..7, fingers
    predicted_torques: np.ndarray  # (N, 7) τ = g + J_pᵀ F_h + J_rᵀ τ_h, N m
    torque_limits: np.ndarray  # (7,)
    hand_forces: np.ndarray  # (N, 3)
    hand_torques: np.ndarray  # (N, 3)
    position_errors: np.ndarray  # (N,) m
    rotation_errors: np.ndarray  # (N,) rad
    step_times: np.ndarray  # (N,) s
    torque_limited: bool
    base_outrun: int | None = None  # the failed step, when the base was at its base_step there (the hand outran it)
    missed: int | None = None  # the failed step, when it missed by a little, no limit at its end: a finer cut may reach it

    @property
    def peak_torque_ratio(self) -> np.ndarray:
        if len(self.predicted_torques) == 0:
            return np.full(7, np.nan)
        return np.max(np.abs(self.predicted_torques), axis=0) / self.torque_limits


def optimise_robot_motion(scene: Scene, candidate, path: np.ndarray, hand_forces: np.ndarray,
                          hand_torques: np.ndarray | None = None, torque_limit: bool = True,
                          max_iterations: int = 30, collision_avoidance: bool = True) -> RobotTrajectory:
    """See the module docstring. ``candidate`` is a :class:`~mjcplan.grasping.grasps.GraspCandidate`."""
    problem = _checkout(scene)
    try:
        return _optimise(scene, problem, candidate, path, hand_forces, hand_torques, torque_limit, max_iterations,
                         collision_avoidance)
    finally:
        _PROBLEMS.setdefault(scene, []).append(problem)


@dataclass
class _MotionProblem:
    """The planning model with the motion's task and limits, built once per scene and reused: nothing in
    them outlives a trajectory but what each one sets again (the fingers, the configuration, the
    object's pose, the target, the wrench, the base's reference)."""

    arm: ArmModel
    frame: mink.FrameTask
    torque: JointTorqueLimit
    base: BaseStepLimit
    fixed: list  # ConfigurationLimit, VelocityLimit, BaseStepLimit
    collision: mink.CollisionAvoidanceLimit
    wrist_reach: float  # m, the wrist centre's largest distance from the shoulder (the elbow straight)


# Idle problems per loaded scene: a call takes one (or builds one) and gives it back, so calls at the same
# time (threads) never share one.
_PROBLEMS: "weakref.WeakKeyDictionary[Scene, list]" = weakref.WeakKeyDictionary()


def _checkout(scene: Scene) -> _MotionProblem:
    idle = _PROBLEMS.get(scene)
    if idle:
        return idle.pop()
    arm = ArmModel(scene)
    model = arm.model
    base = BaseStepLimit(model, "base_x", scene.robot.base_step)
    velocity = mink.VelocityLimit(model, {name: JOINT_SPEED_PER_QP for name in [model.joint(j).name for j in range(model.njnt)]
                                          if name.startswith("joint")})
    arm_geoms = [int(g) for g in arm.robot_geoms if model.geom_bodyid[g] != model.body("base").id]
    env_geoms = [int(g) for g in arm.environment_geoms]
    # The arm's links keep clear of the object too (the gripper holds it; the object is the planning model's
    # mocap body, placed at each path pose): a check at the start and goal IK alone let a panel stood on
    # its edge swing through links 2-4 between them.
    gripper = {model.body(name).id for name in GRIPPER_BODIES}
    links = [g for g in arm_geoms if model.geom_bodyid[g] not in gripper]
    pairs = [(arm_geoms, env_geoms), (links, [int(g) for g in arm.object_geoms])]
    collision = mink.CollisionAvoidanceLimit(model, pairs, minimum_distance_from_collisions=0.005,
                                             collision_detection_distance=0.03)
    return _MotionProblem(arm, mink.FrameTask("tcp", "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3),
                          JointTorqueLimit(model, "tcp", arm.arm_dof, scene.robot.torque_limits), base,
                          [mink.ConfigurationLimit(model), velocity, base], collision, wrist_reach(arm))


def wrist_distance(arm: ArmModel, data: mujoco.MjData) -> float:
    """m from the shoulder (``link2``'s origin, on joint 2's axis) to the wrist centre (``link6``'s, on joint 6's)
    in ``data`` (its kinematics done): only joint 4, the elbow, changes it."""
    model = arm.model
    return float(np.linalg.norm(data.xpos[model.body(WRIST).id] - data.xpos[model.body(SHOULDER).id]))


def wrist_reach(arm: ArmModel, samples: int = 2001) -> float:
    """The largest :func:`wrist_distance` over joint 4's range (the rest configuration otherwise): the arm's
    reach at full stretch, whatever the hand's orientation."""
    data = mujoco.MjData(arm.model)
    low, high = arm.joint_range[4]
    best = 0.0
    for angle in np.linspace(low, high, samples):
        data.qpos[:] = arm.q_rest
        data.qpos[arm.arm_qpos[3]] = angle
        mujoco.mj_kinematics(arm.model, data)
        best = max(best, wrist_distance(arm, data))
    return best


def _optimise(scene: Scene, problem: _MotionProblem, candidate, path, hand_forces, hand_torques, torque_limit: bool,
              max_iterations: int, collision_avoidance: bool) -> RobotTrajectory:
    """:func:`optimise_robot_motion` on ``problem``."""
    grasp = candidate.grasp
    arm, frame, torque, base = problem.arm, problem.frame, problem.torque, problem.base
    arm.set_fingers(grasp.width)
    model = arm.model
    n = len(path)
    hand_torques = np.zeros((n, 3)) if hand_torques is None else hand_torques
    configuration = arm.configuration
    configuration.update(arm.with_fingers(candidate.start.q))
    limits = problem.fixed + ([problem.collision] if collision_avoidance else []) + ([torque] if torque_limit else [])

    qs = np.zeros((n, model.nq))
    taus = np.zeros((n, 7))
    pos_errors = np.zeros(n)
    rot_errors = np.zeros(n)
    step_times = np.zeros(n)
    reason, outrun, missed = "", None, None
    for i in range(n):
        t0 = time.perf_counter()
        target = grasp.tcp_pose(path[i])
        frame.set_target(mink.SE3(np.concatenate([target[3:7], target[:3]])))
        torque.set_wrench(hand_forces[i], hand_torques[i])
        base.set_reference(configuration.q[arm.base_qpos])
        arm.set_object(path[i])
        configuration.data.mocap_pos[:] = arm.data.mocap_pos
        configuration.data.mocap_quat[:] = arm.data.mocap_quat
        mujoco.mj_kinematics(model, configuration.data)  # the object's geoms at this pose for the clearance
        pos_err, rot_err = arm.site_error(configuration.data, target)  # its kinematics are at configuration.q
        for _ in range(max_iterations):
            if pos_err < POSITION_TOLERANCE * 0.2 and rot_err < ROTATION_TOLERANCE * 0.2:
                break
            try:
                dq = ik_velocity(configuration, [frame], 1.0, 1e-3, limits)
            except mink.NoSolutionFound:
                break
            # configuration.integrate_inplace, without its kinematics: the update below redoes them anyway.
            mujoco.mj_integratePos(model, configuration.data.qpos, dq, 1.0)
            configuration.update(arm.with_fingers(configuration.q))
            pos_err, rot_err = arm.site_error(configuration.data, target)
        qs[i] = configuration.q
        taus[i] = torque.torques(configuration.q)
        pos_errors[i], rot_errors[i] = pos_err, rot_err
        step_times[i] = time.perf_counter() - t0
        if pos_err > POSITION_TOLERANCE or rot_err > ROTATION_TOLERANCE:
            hand_step = float(np.linalg.norm(target[:3] - grasp.tcp_pose(path[i - 1])[:3])) if i else 0.0
            reason, outrun, missed = _missed(problem, configuration, i, pos_err, rot_err, hand_step,
                                             np.abs(taus[i]) / torque.torque_max if torque_limit else None)
            break
        if torque_limit and np.any(np.abs(taus[i]) > scene.robot.torque_limits + 1e-6):
            j = int(np.argmax(np.abs(taus[i]) / scene.robot.torque_limits))
            reason = f"step {i}: joint{j + 1} needs {abs(taus[i, j]):.1f} N m > {scene.robot.torque_limits[j]:.0f} N m"
            break
    done = i + 1
    full = np.array([arm.to_scene_qpos(qs[k], path[k], finger_opening=grasp.width) for k in range(done)])
    return RobotTrajectory(
        success=not reason, reason=reason, qpos=full, arm_q=qs[:done], predicted_torques=taus[:done],
        torque_limits=scene.robot.torque_limits.copy(), hand_forces=np.asarray(hand_forces)[:done],
        hand_torques=np.asarray(hand_torques)[:done], position_errors=pos_errors[:done],
        rotation_errors=rot_errors[:done], step_times=step_times[:done], torque_limited=torque_limit, base_outrun=outrun, missed=missed)


def _missed(problem: _MotionProblem, configuration, step: int, position_error: float, rotation_error: float,
            hand_step: float, torque_ratios) -> tuple[str, int | None, int | None]:
    """(the reason step ``step`` missed its hand pose, the step as ``base_outrun`` or None, the step as
    ``missed`` or None) at the configuration its QPs ended at."""
    arm, base = problem.arm, problem.base
    base_moved = abs(configuration.q[arm.base_qpos] - base.reference)
    q = configuration.q[np.r_[arm.base_qpos, arm.arm_qpos]]
    stretch = (wrist_distance(arm, configuration.data), problem.wrist_reach)
    reason = missed_step_reason(step, position_error, rotation_error, hand_step, base_moved, base.step, q,
                                arm.joint_range, torque_ratios, stretch)
    outrun = step if base_moved >= base.step * (1.0 - 1e-3) else None
    free = (outrun is None and stretch[0] < stretch[1] - STRETCHED and not _at_range_end(q, arm.joint_range)
            and (torque_ratios is None or np.max(torque_ratios) < 1.0 - 1e-3))
    near = position_error <= NEAR_MISS * POSITION_TOLERANCE and rotation_error <= NEAR_MISS * ROTATION_TOLERANCE
    return reason, outrun, step if free and near else None


def _at_range_end(q: np.ndarray, joint_range: np.ndarray) -> list:
    return [k for k in range(len(q)) if min(q[k] - joint_range[k, 0], joint_range[k, 1] - q[k]) < 1e-3]


def missed_step_reason(step: int, position_error: float, rotation_error: float, hand_step: float, base_moved: float,
                       base_step: float, q: np.ndarray, joint_range: np.ndarray, torque_ratios: np.ndarray | None,
                       stretch: tuple[float, float] | None = None) -> str:
    """Why step ``step`` ended off the hand pose, in one line: the tolerance missed and by how much, then the
    limit that held the arm back and what to change. ``hand_step``: how far the hand pose moved since the
    previous step (m); ``base_moved``: how far the base did (m) against ``base_step``; ``q`` the planning
    base_x and joint1..7 against ``joint_range`` (8, 2); ``torque_ratios``: |τ| over each
    joint's torque bound (None without the torque limit); ``stretch``: (the wrist centre's distance from the
    shoulder, its reach) in m. It suggests only what a user can change: the scene, the seed, the crust."""
    head = (f"step {step}: TCP {position_error * 1000:.1f} mm / {np.degrees(rotation_error):.1f} deg from the hand pose "
            f"(limits {POSITION_TOLERANCE * 1000:.0f} mm / {np.degrees(ROTATION_TOLERANCE):.0f} deg)")
    if base_moved >= base_step * (1.0 - 1e-3) and hand_step > base_step:
        return (f"{head}: the hand pose moved {hand_step * 1000:.1f} mm this step, {(hand_step - base_step) * 1000:.1f} mm "
                f"more than the base can follow (base_step {base_step * 1000:.0f} mm a step, reached; the planner cut the path "
                "finer there): raise the scene's base_step")
    if base_moved >= base_step * (1.0 - 1e-3):
        return (f"{head}: the base moved its full base_step ({base_step * 1000:.0f} mm) and the arm could not make up "
                "the rest: raise the scene's base_step or choose a grasp nearer the base")
    names = ("base_x",) + tuple(f"joint{k}" for k in range(1, 8))
    at_end = _at_range_end(q, joint_range)
    if at_end:
        k = at_end[0]
        return (f"{head}: {names[k]} at the end of its range ({q[k]:.3f} of [{joint_range[k, 0]:.3f}, "
                f"{joint_range[k, 1]:.3f}]): move the task within the robot's range or try another grasp")
    if torque_ratios is not None and np.max(torque_ratios) >= 1.0 - 1e-3:
        j = int(np.argmax(torque_ratios))
        return f"{head}: joint{j + 1} at its torque bound with the plan's hand wrench: a grasp nearer the load or a lighter wrench"
    if stretch is not None and stretch[0] >= stretch[1] - STRETCHED:
        return (f"{head}: the arm at full stretch (the wrist {stretch[0] * 1000:.0f} mm from the shoulder, its reach "
                f"{stretch[1] * 1000:.0f} mm): with this grasp the path takes the hand out of reach of the base's line; "
                "place the object or its goal nearer the base's line, or plan another path (--seed, --thickness)")
    return (f"{head}: not reached in the step's QPs (collision clearance or joint speed; the planner cut the step "
            "finer where it missed by a little): plan another path (--seed, --thickness)")
