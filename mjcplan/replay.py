"""Physical replay of a plan in MuJoCo (the paper's simulated verification, Sec. VI.C).

**Model** (``build_physics_model``, an :class:`mujoco.MjSpec` edit of the scene, no second scene file):
the compliance hinges are live (their stiffness and damping are in the MJCF); the object is a free body;
environment bodies named in ``remove`` (``("table",)``) are deleted; the hand holds the object with a
**weld** between the gripper and the object at the planned grasp, and the gripper's geoms do not collide
with the object. A weld transmits any force *and torque*: the hand can twist the object as hard as the
arm's joints allow, more than a real 30 N parallel grip might (the planner budgets 5 N m of hand torque;
the log reports what the weld actually carried). ``torque_limits="enforced"`` keeps the arm motors'
force ranges (they saturate, as the real robot's would); ``"reported"`` removes them to show the torque
the motion needs (the paper's with/without-table comparison).

**Time** (``time_parameterise``): quasi-static; each path step lasts long enough that the object moves
at most 5 cm/s and 0.2 rad/s, the arm joints 0.3 rad/s and the base 5 cm/s, then 1 s of hold at the end.

**Control**: computed-torque feedback on the arm motors, τ = bias(q, q̇) + J_pᵀ F̂_h + J_rᵀ τ̂_h +
K_p (q_ref − q) + K_d (q̇_ref − q̇): the robot's own gravity and Coriolis terms and the planner's
predicted hand wrench as feed-forward, a moderately stiff joint PD for what the prediction misses (a
removed table, the compliant base); see ``KP`` for why not stiffer. Position servos alone would sag by τ/K_p under a 40 N m load; the feed-forward makes the
actuator torque what the joint really has to deliver, which is what the paper plots. The base holds
``base_x`` with its position actuator; the fingers hold the grasp width.

**Measurements**: joint torques are the arm actuators' forces; the hand wrench comes from the F/T sensor at
the flange (``mj_forward`` after ``mj_step`` so sensors match the state); contact forces from
``mj_contactForce``. :class:`ReplayReport` summarises them and says whether the plan held.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from .errors import ParameterError
from .mcaplog import ReplayLogger, ReplaySample, json_list
from .poses import rotation_angle
from .scene import ARM_JOINTS, GRAVITY, Scene

TORQUE_MODES = ("enforced", "reported")
OBJECT_SPEED = 0.05  # m/s
OBJECT_TURN = 0.2  # rad/s
JOINT_SPEED = 0.3  # rad/s
BASE_SPEED = 0.05  # m/s
# Joint servo gains. Moderate on purpose: the feed-forward carries the planned load, and a stiffer servo
# (measured with 3.3x these gains) makes the rigid grasp fight the supports: an object in line contact
# then rests on one end of the line after a few mm of tracking error and the hand carries the roll
# moment (tatami_unload J4 went 0.95 -> 1.11 of its limit). A real arm's reducers are compliant too.
KP = np.array([1200.0, 1200.0, 900.0, 900.0, 600.0, 300.0, 300.0])  # N m/rad
KD = np.array([66.0, 66.0, 44.0, 44.0, 27.0, 16.0, 16.0])  # N m s/rad
FEEDFORWARD_EVERY = 4  # physics steps (8 ms) between updates of the feed-forward torque
GOAL_POSITION_TOLERANCE = 0.02  # m: the verdict's "at the goal"
GOAL_ROTATION_TOLERANCE = np.radians(5.0)


@dataclass
class ReplayReport:
    scene_name: str
    variant: str
    torque_limits_mode: str
    peak_torque: np.ndarray  # (7,) N m
    torque_limits: np.ndarray  # (7,)
    peak_torque_ratio: np.ndarray  # (7,)
    peak_hand_force: float  # N, measured (the hand's force on the object)
    peak_hand_force_predicted: float  # N
    hand_force_error_rms: float  # N, measured vs predicted along the motion
    peak_hand_torque: float  # N m, what the weld carried
    max_tracking_error: float  # m, object vs planned path
    goal_position_error: float  # m
    goal_rotation_error: float  # rad
    compliance_peak: np.ndarray  # (2,) rad, |compliance_x|, |compliance_y|
    sim_time: float
    wall_time: float
    log_path: str | None
    message_counts: dict = field(default_factory=dict)

    @property
    def within_limits(self) -> bool:
        """Every joint under its limit (with enforced limits a saturated motor counts as over)."""
        if self.torque_limits_mode == "enforced":
            return bool(np.all(self.peak_torque_ratio < 0.999))
        return bool(np.all(self.peak_torque_ratio <= 1.0))

    @property
    def at_goal(self) -> bool:
        return self.goal_position_error <= GOAL_POSITION_TOLERANCE and self.goal_rotation_error <= GOAL_ROTATION_TOLERANCE

    @property
    def realtime_factor(self) -> float:
        return self.sim_time / max(self.wall_time, 1e-9)

    @property
    def verdict(self) -> str:
        worst = int(np.argmax(self.peak_torque_ratio))
        where = f"object {self.goal_position_error * 100:.1f} cm / {np.degrees(self.goal_rotation_error):.1f} deg from the goal"
        saturated = [f"joint{j + 1}" for j, r in enumerate(self.peak_torque_ratio) if r >= 0.999]
        if self.torque_limits_mode == "enforced" and saturated:
            head = "motors saturated at their limits: " + ", ".join(saturated)
        elif self.within_limits:
            head = f"torques within limits (peak {self.peak_torque_ratio[worst]:.2f} of joint{worst + 1}'s)"
        else:
            over = [f"joint{j + 1} {r:.2f}x" for j, r in enumerate(self.peak_torque_ratio) if r > 1.0]
            head = "over the torque limits: " + ", ".join(over)
        return f"{'OK' if self.within_limits and self.at_goal else 'FAIL'}: {head}; {where}"


def build_physics_model(scene: Scene, remove=(), torque_limits: str = "enforced") -> mujoco.MjModel:
    """The replay model: see the module docstring. The weld's relative pose is set by :func:`replay`."""
    if torque_limits not in TORQUE_MODES:
        raise ParameterError(f"torque_limits must be one of {', '.join(TORQUE_MODES)}, got {torque_limits!r}")
    spec = mujoco.MjSpec.from_file(str(scene.path))
    environment = set(scene.environment_body_names) - {"world"}
    for name in remove:
        if name not in environment:
            raise ParameterError(f"cannot remove '{name}': the scene's environment bodies are {', '.join(sorted(environment))}")
        spec.delete(spec.body(name))
    if torque_limits == "reported":
        for joint in ARM_JOINTS:
            actuator = spec.actuator(joint)
            actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
            actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for body in ("gripper_base", "left_finger", "right_finger"):
        spec.add_exclude(bodyname1=body, bodyname2="object")
    weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name="grasp", name1="gripper_base", name2="object",
                             objtype=mujoco.mjtObj.mjOBJ_BODY)
    weld.solref = [0.01, 1.0]
    return spec.compile()


def time_parameterise(path: np.ndarray, qpos: np.ndarray, scene: Scene) -> np.ndarray:
    """Cumulative times (s) of each path step under the quasi-static speed limits."""
    times = np.zeros(len(path))
    arm = scene.robot.arm_qpos_adr
    base = scene.robot.base_qpos_adr
    for i in range(1, len(path)):
        duration = max(
            np.linalg.norm(path[i, :3] - path[i - 1, :3]) / OBJECT_SPEED,
            rotation_angle(path[i - 1], path[i]) / OBJECT_TURN,
            np.max(np.abs(qpos[i, arm] - qpos[i - 1, arm])) / JOINT_SPEED,
            abs(qpos[i, base] - qpos[i - 1, base]) / BASE_SPEED,
            0.02,
        )
        times[i] = times[i - 1] + duration
    return times


def _set_weld(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Weld relpose = the object's pose in the gripper frame, as it is in ``data`` now."""
    eq = model.equality("grasp").id
    b1, b2 = model.eq_obj1id[eq], model.eq_obj2id[eq]
    rel_pos = data.xmat[b1].reshape(3, 3).T @ (data.xpos[b2] - data.xpos[b1])
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, data.xquat[b1])
    rel_quat = np.zeros(4)
    mujoco.mju_mulQuat(rel_quat, inv, data.xquat[b2])
    model.eq_data[eq, 0:3] = 0.0  # anchor at body2's origin
    model.eq_data[eq, 3:6] = rel_pos
    model.eq_data[eq, 6:10] = rel_quat
    model.eq_data[eq, 10] = 1.0  # torque scale


def replay(scene: Scene, plan, remove=(), torque_limits: str = "reported", log_path=None, trajectory=None,
           log_rate: float = 25.0, settle: float = 0.5, hold: float = 1.0, progress=None, metadata=None,
           fail_after_steps: int | None = None) -> ReplayReport:
    """Replay ``plan`` (its ``robot_trajectory``, or ``trajectory``) in physics; see the module docstring.

    ``fail_after_steps`` raises after that many physics steps (for testing interrupted logs)."""
    trajectory = trajectory or plan.robot_trajectory
    if trajectory is None or len(trajectory.qpos) == 0:
        raise ParameterError("the plan has no robot trajectory to replay: plan with optimise_motion=True and check plan.success")
    remove = tuple(remove)
    model = build_physics_model(scene, remove, torque_limits)
    data = mujoco.MjData(model)
    path = plan.object_path
    qpos_plan = trajectory.qpos
    times = time_parameterise(path, qpos_plan, scene) + settle
    end_time = times[-1] + hold

    robot = scene.robot
    arm_q, arm_v = robot.arm_qpos_adr, robot.arm_dof_adr
    arm_act = np.array([model.actuator(j).id for j in ARM_JOINTS])
    base_act = model.actuator("base_x").id
    finger_act = [model.actuator(n).id for n in ("left_finger", "right_finger")]
    tcp = robot.tcp_site
    ft_site = robot.ft_site
    gripper_mass = float(model.body_subtreemass[model.body("gripper_base").id])
    force_adr = model.sensor_adr[model.sensor("hand_force").id]
    torque_adr = model.sensor_adr[model.sensor("hand_torque").id]
    obj_body = model.body("object").id
    obj_adr = scene.object.qpos_adr
    obj_geoms = set(int(g) for g in range(model.ngeom) if model.geom_bodyid[g] == obj_body)
    env_geom_names = {}
    robot_bodies = set(robot.body_ids)
    for g in range(model.ngeom):
        if model.geom_bodyid[g] != obj_body and model.geom_bodyid[g] not in robot_bodies:
            env_geom_names[g] = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"

    data.qpos[:] = qpos_plan[0]
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    _set_weld(model, data)
    mujoco.mj_forward(model, data)
    opening = float(qpos_plan[0, robot.finger_qpos_adr].mean())

    writer = None
    if log_path is not None:
        meta = {"scene": scene.name, "scene_path": str(scene.path.resolve()), "variant": "without " + ", ".join(remove) if remove else "with everything",
                "torque_limits": torque_limits, "seed": plan.seed, "thickness": plan.thickness_mode, "sampler": plan.sampler,
                "grasp": plan.grasp.index if plan.grasp is not None else "", "mujoco": mujoco.__version__,
                "path_steps": len(path), "trajectory": "optimised" if trajectory.torque_limited else "sequential IK"}
        from . import __version__

        meta["mjcplan"] = __version__
        meta.update(metadata or {})
        writer = ReplayLogger(log_path, meta, model, scene)

    limits = robot.torque_limits
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    peak_tau = np.zeros(7)
    peak_force = peak_force_pred = peak_hand_torque = 0.0
    force_sq_err, force_samples = 0.0, 0
    max_track = 0.0
    compliance_peak = np.zeros(2)
    log_every = max(1, int(round(1.0 / (log_rate * model.opt.timestep))))
    wrenches = np.hstack([trajectory.hand_forces, trajectory.hand_torques])
    durations = np.maximum(np.diff(times), 1e-9)
    velocities = np.diff(qpos_plan, axis=0) / durations[:, None]
    k = 0
    steps = int(np.ceil(end_time / model.opt.timestep))
    wall0 = time.perf_counter()
    try:
        for step in range(steps):
            if fail_after_steps is not None and step >= fail_after_steps:
                raise RuntimeError("replay interrupted (injected failure)")
            t = data.time
            while k < len(times) - 1 and t >= times[k + 1]:
                k += 1
            if k < len(times) - 1 and t >= times[0]:
                alpha = (t - times[k]) / durations[k]
                q_ref = qpos_plan[k] + alpha * (qpos_plan[k + 1] - qpos_plan[k])
                v_ref = velocities[k]
                w = wrenches[k] + alpha * (wrenches[k + 1] - wrenches[k])
            else:
                q_ref, v_ref, w = qpos_plan[k], velocities[0] * 0.0, wrenches[k]
            if step % FEEDFORWARD_EVERY == 0:  # quasi-static: bias and Jacobian change slowly
                mujoco.mj_jacSite(model, data, jacp, jacr, tcp)
                feedforward = data.qfrc_bias[arm_v] + jacp[:, arm_v].T @ w[:3] + jacr[:, arm_v].T @ w[3:]
            data.ctrl[arm_act] = feedforward + KP * (q_ref[arm_q] - data.qpos[arm_q]) + KD * (v_ref[arm_q] - data.qvel[arm_v])
            data.ctrl[base_act] = q_ref[robot.base_qpos_adr]
            data.ctrl[finger_act] = opening
            mujoco.mj_step(model, data)
            if step % log_every and step != steps - 1:
                continue
            mujoco.mj_forward(model, data)
            tau = data.actuator_force[arm_act].copy()
            peak_tau = np.maximum(peak_tau, np.abs(tau))
            site_rot = data.site_xmat[ft_site].reshape(3, 3)
            sensor_force = site_rot @ data.sensordata[force_adr : force_adr + 3]
            sensor_torque = site_rot @ data.sensordata[torque_adr : torque_adr + 3]
            # The sensor reads the force the flange exerts on the gripper subtree (at rest, holding nothing,
            # +m_g g upwards). The gripper is in balance between that force, its weight and the weld's
            # force from the object, so the hand's force on the object is the sensor's minus the weight
            # the gripper itself takes (checked: at rest on the table it reads about zero).
            hand_force = sensor_force - gripper_mass * np.array([0.0, 0.0, GRAVITY])
            pred = w[:3]
            in_motion = times[0] <= t <= times[-1]
            if in_motion:
                force_sq_err += float(np.sum((hand_force - pred) ** 2))
                force_samples += 1
            peak_force = max(peak_force, float(np.linalg.norm(hand_force)))
            peak_force_pred = max(peak_force_pred, float(np.linalg.norm(pred)))
            peak_hand_torque = max(peak_hand_torque, float(np.linalg.norm(sensor_torque)))
            obj_pose = data.qpos[obj_adr : obj_adr + 7].copy()
            planned = path[k]
            track = float(np.linalg.norm(obj_pose[:3] - planned[:3]))
            if in_motion:
                max_track = max(max_track, track)
            compliance_peak = np.maximum(compliance_peak, np.abs(data.qpos[robot.compliance_qpos_adr]))
            if progress and step % (log_every * 50) == 0:
                progress(t, end_time)
            if writer is not None:
                writer.log(data, ReplaySample(t, "move", tau, limits, trajectory.predicted_torques[k], sensor_force, sensor_torque,
                                              hand_force, pred, robot.max_hand_force, obj_pose, planned, k, np.zeros(6), 0.0, 0.0))
        final = data.qpos[obj_adr : obj_adr + 7].copy()
        wall = time.perf_counter() - wall0
        summary = None
        if writer is not None:
            ratio = peak_tau / limits
            summary = {"peak_torque_ratio": json_list(ratio), "peak_hand_force": f"{peak_force:.3f}",
                       "goal_position_error": f"{np.linalg.norm(final[:3] - scene.goal_pose[:3]):.4f}",
                       "goal_rotation_error": f"{rotation_angle(final, scene.goal_pose):.4f}"}
        log_file = str(writer.close(summary)) if writer is not None else None
        counts = dict(writer.counts) if writer is not None else {}
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    goal = scene.goal_pose
    return ReplayReport(
        scene_name=scene.name,
        variant=("without " + ", ".join(remove)) if remove else "with everything",
        torque_limits_mode=torque_limits,
        peak_torque=peak_tau, torque_limits=limits.copy(), peak_torque_ratio=peak_tau / limits,
        peak_hand_force=peak_force, peak_hand_force_predicted=peak_force_pred,
        hand_force_error_rms=float(np.sqrt(force_sq_err / max(force_samples, 1))),
        peak_hand_torque=peak_hand_torque, max_tracking_error=max_track,
        goal_position_error=float(np.linalg.norm(final[:3] - goal[:3])),
        goal_rotation_error=rotation_angle(final, goal),
        compliance_peak=compliance_peak, sim_time=float(data.time), wall_time=wall, log_path=log_file,
        message_counts=counts,
    )


