"""Physical replay of a plan in MuJoCo (the paper's simulated verification, Sec. VI.C).

Four parts, each one step of what a real robot run would be:

**Model** (:func:`build_physics_model`, an :class:`mujoco.MjSpec` edit of the scene, no second scene file):
the compliance hinges are live (their stiffness and damping are in the MJCF); the object is a free body;
environment bodies named in ``remove`` (``("table",)``) are deleted. The grasp is one of

- ``"friction"`` (the default): nothing but the fingers holds the object. One force-limited servo drives
  the coupled fingers (``gripper`` in the robot MJCF) and squeezes at the grip force (30 N, the MJCF's
  ``gripper_grip_force``; ``grip_force=`` overrides it); the pads collide with the object with their own
  friction (0.6, priority 1, condim 3: up to four corner points per pad face). Contacts use elliptic
  friction cones (the planner's inscribed pyramids lie inside them) and MuJoCo's noslip solver
  (``NOSLIP_ITERATIONS``): MuJoCo's soft contacts otherwise let a static grasp creep under a steady
  tangential load (measured on the 1 kg bar of tests/test_grasp_physics.py held 5 s in the air: 4.4 mm
  of creep without it, 0.13 mm with 5 iterations, 0.04 mm / 0.14 deg with 20);
- ``"weld"``: the rigid-attachment idealisation: a weld between the gripper and the object transmits any
  force and torque, and the gripper does not collide with the object. The paper's table-removed
  comparison ("the robot followed the same motion") uses it; its report and log say ``grasp_model="weld"``.

``torque_limits="enforced"`` keeps the arm motors' force ranges (they saturate, as the real robot's
would); ``"reported"`` removes them to show the torque the motion needs.

**Timing** (:class:`ReplayTiming`): phases ``close`` (the fingers close on the object resting on its
support), ``move`` (the planned motion, quasi-static: the object at most 5 cm/s and 0.2 rad/s, the arm
joints 0.3 rad/s, the base 5 cm/s), ``hold`` (1 s at the goal), ``release`` (the fingers open, then the
hand backs off 5 cm along its approach axis), ``rest`` (1 s: the object must stay at the goal by itself).

**Control** (:class:`PlanController`): computed torque on the arm motors, τ = bias(q, q̇) + J_pᵀ F̂_h +
J_rᵀ τ̂_h + K_p (q_ref − q) + K_d (q̇_ref − q̇): the robot's own gravity and Coriolis terms and the
planner's hand wrench as feed-forward, a moderately stiff joint PD for what the prediction misses (see
``KP`` for why not stiffer). The base holds ``base_x`` with its position actuator.

**Measurement** (:class:`Measurements`): joint torques are the arm actuators' forces; the hand wrench comes
from the F/T sensor at the flange (``mj_forward`` after ``mj_step`` so sensors match the state), moved to
the TCP and corrected for the gripper's own weight; the in-hand pose is the TCP pose in the object frame
against the planned grasp. :class:`ReplayReport` summarises them; its verdict says whether the plan held.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from .errors import ParameterError
from .mcaplog import ReplayLogger, ReplaySample, json_list
from .poses import compose, inverse, rotation_angle
from .scene import ARM_JOINTS, GRAVITY, Scene

TORQUE_MODES = ("enforced", "reported")
GRASP_MODELS = ("friction", "weld")
OBJECT_SPEED = 0.05  # m/s
OBJECT_TURN = 0.2  # rad/s
JOINT_SPEED = 0.3  # rad/s
BASE_SPEED = 0.05  # m/s
MIN_STEP_TIME = 0.02  # s per path step
# Joint servo gains. Moderate on purpose: the feed-forward carries the planned load, and a stiffer servo
# (measured with 3.3x these gains) makes a rigid grasp fight the supports: an object in line contact
# then rests on one end of the line after a few mm of tracking error and the hand carries the roll
# moment (tatami_unload J4 went 0.95 -> 1.11 of its limit). A real arm's reducers are compliant too.
KP = np.array([1200.0, 1200.0, 900.0, 900.0, 600.0, 300.0, 300.0])  # N m/rad
KD = np.array([66.0, 66.0, 44.0, 44.0, 27.0, 16.0, 16.0])  # N m s/rad
FEEDFORWARD_EVERY = 4  # physics steps (8 ms) between updates of the feed-forward torque
NOSLIP_ITERATIONS = 20  # see "friction" above
FINGER_CLEARANCE = 0.002  # m each pad stands off the object before ``close``
HINGE_SETTLE_ITERATIONS = 4
# The verdict's clauses (the numbers): where the object must be, how far it may move in the hand,
# and how far over the payload a measured (noisy, dynamic) hand force may go.
GOAL_POSITION_TOLERANCE = 0.02  # m
GOAL_ROTATION_TOLERANCE = np.radians(5.0)
SLIP_TOLERANCE = 0.005  # m
SLIP_ROTATION_TOLERANCE = np.radians(3.0)
PAYLOAD_MARGIN = 1.05


@dataclass(frozen=True)
class ReplayTiming:
    """Durations of the phases that are not the planned motion (s), and the back-off distance (m)."""

    close: float = 0.5
    hold: float = 1.0
    open: float = 0.3
    back_off_time: float = 0.7
    rest: float = 1.0
    back_off: float = 0.05

    def __post_init__(self):
        for name in ("close", "hold", "open", "back_off_time", "rest", "back_off"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ParameterError(f"ReplayTiming.{name} must be a finite number >= 0, got {value!r}")


@dataclass
class ReplayReport:
    scene_name: str
    variant: str
    torque_limits_mode: str
    grasp_model: str
    grip_force: float  # N per pad (friction grasp); nan for the weld
    peak_torque: np.ndarray  # (7,) N m
    torque_limits: np.ndarray  # (7,)
    peak_torque_ratio: np.ndarray  # (7,)
    peak_hand_force: float  # N, measured (the hand's force on the object) during move and hold
    peak_hand_force_predicted: float  # N
    payload_force: float  # N
    hand_force_error_rms: float  # N, measured vs predicted along the motion
    peak_hand_torque: float  # N m, |torque| the hand applied about the TCP
    peak_grasp_wrench: np.ndarray  # (6,) largest |force|, |torque| per axis at the TCP in the gripper frame
    in_hand_slip: float  # m, largest TCP offset in the object frame from the planned grasp (move, hold)
    in_hand_rotation: float  # rad
    hold_drift: float  # m, how far the TCP moved in the object frame from the start to the end of hold (creep)
    hold_drift_rotation: float  # rad
    release_distance: float  # m, TCP from its grasp position in the object frame after release and rest
    max_tracking_error: float  # m, object vs planned path
    goal_position_error: float  # m, at the end of hold
    goal_rotation_error: float  # rad
    rest_position_error: float  # m, after release and rest
    rest_rotation_error: float  # rad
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
        """At the goal at the end of hold and after release."""
        return (self.goal_position_error <= GOAL_POSITION_TOLERANCE and self.goal_rotation_error <= GOAL_ROTATION_TOLERANCE
                and self.rest_position_error <= GOAL_POSITION_TOLERANCE and self.rest_rotation_error <= GOAL_ROTATION_TOLERANCE)

    @property
    def realtime_factor(self) -> float:
        return self.sim_time / max(self.wall_time, 1e-9)

    @property
    def failures(self) -> tuple[str, ...]:
        """The clauses of the verdict that fail: a subset of ``torque``, ``slip``, ``payload``, ``hold``, ``rest``."""
        failed = []
        if not self.within_limits:
            failed.append("torque")
        if not (self.in_hand_slip <= SLIP_TOLERANCE and self.in_hand_rotation <= SLIP_ROTATION_TOLERANCE):
            failed.append("slip")
        if not self.peak_hand_force <= PAYLOAD_MARGIN * self.payload_force:
            failed.append("payload")
        if not (self.goal_position_error <= GOAL_POSITION_TOLERANCE and self.goal_rotation_error <= GOAL_ROTATION_TOLERANCE):
            failed.append("hold")
        if not (self.rest_position_error <= GOAL_POSITION_TOLERANCE and self.rest_rotation_error <= GOAL_ROTATION_TOLERANCE):
            failed.append("rest")
        return tuple(failed)

    @property
    def ok(self) -> bool:
        return not self.failures

    @property
    def verdict(self) -> str:
        """"OK: ..." or "FAIL: ..." naming every clause: torques, in-hand slip, payload, goal after hold and release."""
        failed = set(self.failures)
        ratio = self.peak_torque_ratio
        worst = int(np.argmax(ratio))
        saturated = [f"joint{j + 1}" for j, r in enumerate(ratio) if r >= 0.999]
        if self.torque_limits_mode == "enforced" and saturated:
            torque = "motors saturated at their limits: " + ", ".join(saturated)
        elif "torque" not in failed:
            torque = f"torques within limits (peak {ratio[worst]:.2f} of joint{worst + 1}'s)"
        else:
            torque = "over the torque limits: " + ", ".join(f"joint{j + 1} {r:.2f}x" for j, r in enumerate(ratio) if r > 1.0)
        clauses = [torque]
        slip = f"in-hand slip {self.in_hand_slip * 1000:.1f} mm / {np.degrees(self.in_hand_rotation):.1f} deg"
        clauses.append(slip + (f" (over {SLIP_TOLERANCE * 1000:.0f} mm / {np.degrees(SLIP_ROTATION_TOLERANCE):.0f} deg)" if "slip" in failed else ""))
        if "payload" in failed:
            clauses.append(f"hand force {self.peak_hand_force:.1f} N over the payload's {self.payload_force:.1f} N")
        else:
            clauses.append(f"hand force {self.peak_hand_force:.1f} N within the payload's {self.payload_force:.1f} N")
        hold = f"{self.goal_position_error * 100:.1f} cm / {np.degrees(self.goal_rotation_error):.1f} deg"
        rest = f"{self.rest_position_error * 100:.1f} cm / {np.degrees(self.rest_rotation_error):.1f} deg"
        clauses.append(("NOT at the goal" if "hold" in failed else "at the goal") + f" after hold ({hold})")
        clauses.append(("NOT at the goal" if "rest" in failed else "at the goal") + f" after release ({rest})")
        return f"{'OK' if not failed else 'FAIL'}: " + "; ".join(clauses)


def build_physics_model(scene: Scene, remove=(), torque_limits: str = "enforced", grasp: str = "friction",
                        grip_force: float | None = None) -> mujoco.MjModel:
    """The replay model: see the module docstring. The weld's relative pose is set at the start of a replay."""
    if torque_limits not in TORQUE_MODES:
        raise ParameterError(f"torque_limits must be one of {', '.join(TORQUE_MODES)}, got {torque_limits!r}")
    if grasp not in GRASP_MODELS:
        raise ParameterError(f"grasp must be one of {', '.join(GRASP_MODELS)}, got {grasp!r}")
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
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    if grasp == "friction":
        spec.option.noslip_iterations = NOSLIP_ITERATIONS
        force = scene.robot.gripper_grip_force if grip_force is None else float(grip_force)
        spec.actuator("gripper").forcerange = [-force, force]
    else:
        for body in ("gripper_base", "left_finger", "right_finger"):
            spec.add_exclude(bodyname1=body, bodyname2="object")
        weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name="grasp", name1="gripper_base", name2="object",
                                 objtype=mujoco.mjtObj.mjOBJ_BODY)
        weld.solref = [0.01, 1.0]
    return spec.compile()


def time_parameterise(path: np.ndarray, qpos: np.ndarray, scene: Scene) -> np.ndarray:
    """Cumulative times (s) of each path step under the quasi-static speed limits, from 0."""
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


def _site_pose(data: mujoco.MjData, site: int) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, data.site_xmat[site])
    return np.concatenate([data.site_xpos[site], quat])


def back_off_configuration(scene: Scene, q_final: np.ndarray, grasp, distance: float) -> np.ndarray:
    """The scene qpos with the TCP ``distance`` back along its approach axis from where it is at ``q_final``
    (IK on the planning model, seeded at ``q_final``; the best effort if IK does not converge)."""
    from .kinematics import ArmModel  # the planning model: built only when a release is replayed

    arm = ArmModel(scene)
    arm.set_fingers(min(grasp.width + 4 * FINGER_CLEARANCE, scene.robot.gripper_max_opening))
    q = np.zeros(arm.model.nq)
    q[arm.base_qpos] = q_final[scene.robot.base_qpos_adr]
    q[arm.arm_qpos] = q_final[scene.robot.arm_qpos_adr]
    q = arm.with_fingers(q)
    arm.data.qpos[:] = q
    mujoco.mj_kinematics(arm.model, arm.data)
    tcp = _site_pose(arm.data, arm.tcp_site)
    target = compose(tcp, np.array([0.0, 0.0, -distance, 1.0, 0.0, 0.0, 0.0]))  # -z of the TCP: out along the approach
    result = arm.solve_tcp(target, q)
    out = q_final.copy()
    out[scene.robot.base_qpos_adr] = result.q[arm.base_qpos]
    out[scene.robot.arm_qpos_adr] = result.q[arm.arm_qpos]
    return out


class PlanController:
    """The replay's controller: the phases, the reference along the time-parameterised trajectory, the
    computed-torque arm command, the base and gripper commands. ``control(data)`` writes ``data.ctrl``."""

    def __init__(self, scene: Scene, model: mujoco.MjModel, plan, trajectory, grasp_model: str, timing: ReplayTiming):
        self.scene, self.model, self.grasp_model, self.timing = scene, model, grasp_model, timing
        robot = scene.robot
        self.qpos = trajectory.qpos
        self.wrenches = np.hstack([trajectory.hand_forces, trajectory.hand_torques])
        self.predicted_torques = trajectory.predicted_torques
        self.path = plan.object_path
        self.grasp = plan.grasp
        times = time_parameterise(self.path, self.qpos, scene) + timing.close
        self.times = times
        self.durations = np.maximum(np.diff(times), 1e-9)
        self.velocities = np.diff(self.qpos, axis=0) / self.durations[:, None]
        # Phase boundaries: close | move | hold | release (open, back off) | rest.
        self.move_end = times[-1]
        self.hold_end = self.move_end + timing.hold
        self.open_end = self.hold_end + timing.open
        self.release_end = self.open_end + timing.back_off_time
        self.end_time = self.release_end + timing.rest
        self.q_back = back_off_configuration(scene, self.qpos[-1], self.grasp, timing.back_off) if timing.back_off > 0 else self.qpos[-1]
        self.arm_q, self.arm_v = robot.arm_qpos_adr, robot.arm_dof_adr
        self.arm_act = np.array([model.actuator(j).id for j in ARM_JOINTS])
        self.base_act = model.actuator("base_x").id
        self.gripper_act = model.actuator("gripper").id
        self.tcp = robot.tcp_site
        self.open_width = min(self.grasp.width + 4 * FINGER_CLEARANCE, robot.gripper_max_opening)
        self.weld = model.equality("grasp").id if grasp_model == "weld" else None
        self.jacp = np.zeros((3, model.nv))
        self.jacr = np.zeros((3, model.nv))
        self.feedforward = np.zeros(7)
        self.k = 0
        self.steps = 0

    def initial_state(self, data: mujoco.MjData) -> None:
        """The robot at the trajectory's first configuration, the fingers just off the object, the base
        leaning as far as its own weight bends the compliance hinges (the robot stood there before it
        grasped: starting upright, the base would sag during ``close`` and press the object down)."""
        data.qpos[:] = self.qpos[0]
        data.qpos[self.scene.robot.finger_qpos_adr] = self.grasp.width / 2.0 + FINGER_CLEARANCE
        data.qvel[:] = 0.0
        hinges = self.scene.robot.compliance_qpos_adr
        dofs = self.scene.robot.compliance_dof_adr
        stiffness = self.model.jnt_stiffness[[self.model.dof_jntid[d] for d in dofs]]
        for _ in range(HINGE_SETTLE_ITERATIONS):  # fixed point of k θ = -bias(θ): converges in a few steps
            mujoco.mj_forward(self.model, data)
            data.qpos[hinges] = -data.qfrc_bias[dofs] / stiffness
        mujoco.mj_forward(self.model, data)
        if self.weld is not None:
            _set_weld(self.model, data)
            data.eq_active[self.weld] = 1
            mujoco.mj_forward(self.model, data)

    def phase(self, t: float) -> str:
        if t < self.times[0]:
            return "close"
        if t < self.move_end:
            return "move"
        if t < self.hold_end:
            return "hold"
        if t < self.release_end:
            return "release"
        return "rest"

    def path_index(self, t: float) -> int:
        """The path step whose interval contains ``t`` (monotone in time: replays run forwards)."""
        while self.k < len(self.times) - 1 and t >= self.times[self.k + 1]:
            self.k += 1
        return self.k

    def reference(self, t: float):
        """(q_ref, v_ref, planned hand wrench (6,)) at time ``t``."""
        k = self.path_index(t)
        if self.times[0] <= t < self.move_end and k < len(self.times) - 1:
            alpha = (t - self.times[k]) / self.durations[k]
            q_ref = self.qpos[k] + alpha * (self.qpos[k + 1] - self.qpos[k])
            wrench = self.wrenches[k] + alpha * (self.wrenches[k + 1] - self.wrenches[k])
            return q_ref, self.velocities[k], wrench
        if t < self.times[0]:
            return self.qpos[0], np.zeros(self.model.nq), np.zeros(6)  # the object rests: the hand carries nothing
        if t < self.open_end:
            return self.qpos[-1], np.zeros(self.model.nq), self.wrenches[-1]
        alpha = min(1.0, (t - self.open_end) / max(self.timing.back_off_time, 1e-9))
        q_ref = self.qpos[-1] + alpha * (self.q_back - self.qpos[-1])
        v_ref = (self.q_back - self.qpos[-1]) / max(self.timing.back_off_time, 1e-9) if alpha < 1.0 else np.zeros(self.model.nq)
        return q_ref, v_ref, np.zeros(6)

    def control(self, data: mujoco.MjData) -> None:
        t = data.time
        q_ref, v_ref, wrench = self.reference(t)
        if self.steps % FEEDFORWARD_EVERY == 0:  # quasi-static: bias and Jacobian change slowly
            mujoco.mj_jacSite(self.model, data, self.jacp, self.jacr, self.tcp)
            arm_v = self.arm_v
            self.feedforward = data.qfrc_bias[arm_v] + self.jacp[:, arm_v].T @ wrench[:3] + self.jacr[:, arm_v].T @ wrench[3:]
        self.steps += 1
        data.ctrl[self.arm_act] = (self.feedforward + KP * (q_ref[self.arm_q] - data.qpos[self.arm_q])
                                   + KD * (v_ref[self.arm_q] - data.qvel[self.arm_v]))
        data.ctrl[self.base_act] = q_ref[self.scene.robot.base_qpos_adr]
        released = t >= self.hold_end
        if self.grasp_model == "friction":
            data.ctrl[self.gripper_act] = self.open_width if released else 0.0  # 0: squeeze at the force limit
        else:
            data.ctrl[self.gripper_act] = self.open_width if released else self.grasp.width
            data.eq_active[self.weld] = 0 if released else 1


class Measurements:
    """Reads the sensors after each logged step and keeps the peaks the report needs."""

    def __init__(self, scene: Scene, model: mujoco.MjModel, plan):
        robot = scene.robot
        self.scene, self.model = scene, model
        self.arm_act = np.array([model.actuator(j).id for j in ARM_JOINTS])
        self.tcp, self.ft_site = robot.tcp_site, robot.ft_site
        self.gripper_body = model.body("gripper_base").id
        self.gripper_mass = float(model.body_subtreemass[self.gripper_body])
        self.force_adr = model.sensor_adr[model.sensor("hand_force").id]
        self.torque_adr = model.sensor_adr[model.sensor("hand_torque").id]
        self.obj_adr = scene.object.qpos_adr
        self.grasp_in_object = plan.grasp.tcp_in_object
        self.limits = robot.torque_limits
        self.peak_tau = np.zeros(7)
        self.peak_force = self.peak_force_pred = self.peak_hand_torque = 0.0
        self.peak_grasp_wrench = np.zeros(6)
        self.slip = self.slip_rotation = 0.0
        self.force_sq_err, self.force_samples = 0.0, 0
        self.max_track = 0.0
        self.compliance_peak = np.zeros(2)
        self.compliance_adr = robot.compliance_qpos_adr
        self.hold_first = self.hold_last = None

    def hand_wrench(self, data: mujoco.MjData):
        """(sensor force, sensor torque in the world frame, hand force on the object, hand torque about the
        TCP, the grasp wrench at the TCP in the gripper frame (6,)).

        The sensor reads the force the flange exerts on the gripper subtree (at rest, holding nothing,
        +m_g g upwards). Quasi-statically the gripper is in balance between that, its weight at its centre
        of mass c_g and the object's reaction, so the hand's wrench on the object about the TCP p_t is
        F_h = F_s − m_g g ẑ and τ_h = τ_s + (p_s − p_t) × F_s + (c_g − p_t) × (−m_g g ẑ)."""
        site_rot = data.site_xmat[self.ft_site].reshape(3, 3)
        sensor_force = site_rot @ data.sensordata[self.force_adr : self.force_adr + 3]
        sensor_torque = site_rot @ data.sensordata[self.torque_adr : self.torque_adr + 3]
        weight = np.array([0.0, 0.0, -self.gripper_mass * GRAVITY])
        tcp_pos = data.site_xpos[self.tcp]
        hand_force = sensor_force + weight
        hand_torque = (sensor_torque + np.cross(data.site_xpos[self.ft_site] - tcp_pos, sensor_force)
                       + np.cross(data.subtree_com[self.gripper_body] - tcp_pos, weight))
        tcp_rot = data.site_xmat[self.tcp].reshape(3, 3)
        grasp_wrench = np.concatenate([tcp_rot.T @ hand_force, tcp_rot.T @ hand_torque])
        return sensor_force, sensor_torque, hand_force, hand_torque, grasp_wrench

    def tcp_in_object(self, data: mujoco.MjData) -> np.ndarray:
        return compose(inverse(data.qpos[self.obj_adr : self.obj_adr + 7]), _site_pose(data, self.tcp))

    def in_hand(self, data: mujoco.MjData) -> tuple[float, float]:
        """(m, rad) of the TCP pose in the object frame against the planned grasp."""
        tcp_in_object = self.tcp_in_object(data)
        return (float(np.linalg.norm(tcp_in_object[:3] - self.grasp_in_object[:3])),
                rotation_angle(tcp_in_object, self.grasp_in_object))

    def drift(self) -> tuple[float, float]:
        """(m, rad) the in-hand pose moved during hold."""
        if self.hold_first is None:
            return 0.0, 0.0
        return float(np.linalg.norm(self.hold_last[:3] - self.hold_first[:3])), rotation_angle(self.hold_first, self.hold_last)

    def sample(self, data: mujoco.MjData, controller: PlanController) -> ReplaySample:
        t = data.time
        phase = controller.phase(t)
        k = controller.path_index(t)
        _, _, wrench = controller.reference(t)
        tau = data.actuator_force[self.arm_act].copy()
        sensor_force, sensor_torque, hand_force, hand_torque, grasp_wrench = self.hand_wrench(data)
        slip, slip_rotation = self.in_hand(data)
        obj_pose = data.qpos[self.obj_adr : self.obj_adr + 7].copy()
        planned = controller.path[k]
        holding = phase in ("move", "hold")
        self.peak_tau = np.maximum(self.peak_tau, np.abs(tau))
        if holding:  # not during close: the object rests on its support, the sensor sees the fingers' own dynamics
            self.peak_force = max(self.peak_force, float(np.linalg.norm(hand_force)))
            self.peak_force_pred = max(self.peak_force_pred, float(np.linalg.norm(wrench[:3])))
            self.peak_hand_torque = max(self.peak_hand_torque, float(np.linalg.norm(hand_torque)))
            self.peak_grasp_wrench = np.maximum(self.peak_grasp_wrench, np.abs(grasp_wrench))
            self.slip, self.slip_rotation = max(self.slip, slip), max(self.slip_rotation, slip_rotation)
        if phase == "hold":
            self.hold_last = self.tcp_in_object(data)
            if self.hold_first is None:
                self.hold_first = self.hold_last
        if phase == "move":
            self.force_sq_err += float(np.sum((hand_force - wrench[:3]) ** 2))
            self.force_samples += 1
            self.max_track = max(self.max_track, float(np.linalg.norm(obj_pose[:3] - planned[:3])))
        self.compliance_peak = np.maximum(self.compliance_peak, np.abs(data.qpos[self.compliance_adr]))
        return ReplaySample(t, phase, tau, self.limits, controller.predicted_torques[k], sensor_force, sensor_torque,
                            hand_force, wrench[:3], self.scene.robot.max_hand_force, obj_pose, planned, k, grasp_wrench,
                            slip, slip_rotation)

    def goal_error(self, data: mujoco.MjData) -> tuple[float, float]:
        obj = data.qpos[self.obj_adr : self.obj_adr + 7]
        goal = self.scene.goal_pose
        return float(np.linalg.norm(obj[:3] - goal[:3])), rotation_angle(obj, goal)


def _metadata(scene: Scene, plan, trajectory, remove, torque_limits, grasp, grip_force, path_steps, extra) -> dict:
    from . import __version__

    meta = {"scene": scene.name, "scene_path": str(scene.path.resolve()), "variant": variant_name(remove),
            "torque_limits": torque_limits, "grasp_model": grasp, "grip_force": grip_force, "seed": plan.seed,
            "thickness": plan.thickness_mode, "sampler": plan.sampler, "grasp": plan.grasp.index,
            "mujoco": mujoco.__version__, "mjcplan": __version__, "path_steps": path_steps,
            "trajectory": "optimised" if trajectory.torque_limited else "sequential IK"}
    meta.update(extra or {})
    return meta


def variant_name(remove) -> str:
    return ("without " + ", ".join(remove)) if remove else "with everything"


def _check_replay_arguments(scene, plan, remove, trajectory, log_rate, grip_force):
    """replay()'s arguments, each checked before any work: (remove as a tuple of names, the trajectory)."""
    from .errors import check_number

    if not isinstance(scene, Scene):
        raise ParameterError(f"scene must be a Scene (mjcplan.load_scene), not {type(scene).__name__}")
    if not hasattr(plan, "robot_trajectory") or not hasattr(plan, "object_path"):
        raise ParameterError(f"plan must be a ManipulationPlan (mjcplan.plan, or planfile.load_plan for a file), not {type(plan).__name__}")
    if isinstance(remove, str):
        raise ParameterError(f"remove is a tuple of body names, e.g. remove=({remove!r},), not the string {remove!r}")
    try:
        remove = tuple(dict.fromkeys(remove or ()))  # None: nothing removed; a name given twice: once
    except TypeError:
        raise ParameterError(f"remove is a tuple of environment body names, not {remove!r}") from None
    for name in remove:
        if name not in scene.removable_bodies:
            raise ParameterError(f"cannot remove {name!r}: the scene's environment bodies are {', '.join(scene.removable_bodies)}")
    trajectory = trajectory or plan.robot_trajectory
    if trajectory is None or len(trajectory.qpos) == 0 or plan.grasp is None:
        raise ParameterError("the plan has no robot trajectory to replay: plan with optimise_motion=True and check plan.success")
    if plan.scene_name != scene.name:
        raise ParameterError(f"the plan was made for scene {plan.scene_name!r}, not {scene.name!r}: replay it in its own scene")
    qpos = np.asarray(trajectory.qpos)
    if qpos.ndim != 2 or qpos.shape[1] != scene.model.nq or len(qpos) != len(plan.object_path):
        raise ParameterError(f"the trajectory's qpos has shape {qpos.shape}, the scene needs ({len(plan.object_path)}, "
                             f"{scene.model.nq}): one row per object path step, in the scene's qpos layout")
    for name, values in (("trajectory qpos", qpos), ("object path", plan.object_path), ("hand forces", plan.hand_forces)):
        if not np.all(np.isfinite(np.asarray(values, dtype=float))):
            raise ParameterError(f"the plan's {name} contains NaN or infinite values: it cannot be replayed; plan again")
    check_number(log_rate, "log_rate", minimum=0, inclusive=False, what="a positive number of samples per second")
    if grip_force is not None:
        check_number(grip_force, "grip_force", minimum=0, inclusive=False, what="a positive force in N")
    return remove, trajectory


def replay(scene: Scene, plan, remove=(), torque_limits: str = "reported", grasp: str = "friction",
           grip_force: float | None = None, log_path=None, trajectory=None, log_rate: float = 25.0,
           timing: ReplayTiming = ReplayTiming(), progress=None, metadata=None,
           fail_after_steps: int | None = None) -> ReplayReport:
    """Replay ``plan`` (its ``robot_trajectory``, or ``trajectory``) in physics; see the module docstring.

    ``fail_after_steps`` raises after that many physics steps (for testing interrupted logs)."""
    remove, trajectory = _check_replay_arguments(scene, plan, remove, trajectory, log_rate, grip_force)
    model = build_physics_model(scene, remove, torque_limits, grasp, grip_force)
    data = mujoco.MjData(model)
    force = float(model.actuator_forcerange[model.actuator("gripper").id, 1]) if grasp == "friction" else float("nan")
    controller = PlanController(scene, model, plan, trajectory, grasp, timing)
    measure = Measurements(scene, model, plan)
    controller.initial_state(data)
    writer = None
    if log_path is not None:
        meta = _metadata(scene, plan, trajectory, remove, torque_limits, grasp, force, len(plan.object_path), metadata)
        writer = ReplayLogger(log_path, meta, model, scene)
    log_every = max(1, int(round(1.0 / (log_rate * model.opt.timestep))))
    steps = int(np.ceil(controller.end_time / model.opt.timestep))
    hold_error = None
    wall0 = time.perf_counter()
    try:
        for step in range(steps):
            if fail_after_steps is not None and step >= fail_after_steps:
                raise RuntimeError("replay interrupted (injected failure)")
            controller.control(data)
            mujoco.mj_step(model, data)
            if hold_error is None and data.time >= controller.hold_end:
                hold_error = measure.goal_error(data)
            if step % log_every and step != steps - 1:
                continue
            mujoco.mj_forward(model, data)
            sample = measure.sample(data, controller)
            if progress and step % (log_every * 50) == 0:
                progress(data.time, controller.end_time)
            if writer is not None:
                writer.log(data, sample)
        rest_error = measure.goal_error(data)
        hold_error = hold_error or rest_error
        drift = measure.drift()
        release_distance = float(np.linalg.norm(measure.tcp_in_object(data)[:3] - measure.grasp_in_object[:3]))
        wall = time.perf_counter() - wall0
        report = ReplayReport(
            scene_name=scene.name, variant=variant_name(remove), torque_limits_mode=torque_limits, grasp_model=grasp,
            grip_force=force, peak_torque=measure.peak_tau, torque_limits=measure.limits.copy(),
            peak_torque_ratio=measure.peak_tau / measure.limits, peak_hand_force=measure.peak_force,
            peak_hand_force_predicted=measure.peak_force_pred, payload_force=scene.robot.max_hand_force,
            hand_force_error_rms=float(np.sqrt(measure.force_sq_err / max(measure.force_samples, 1))),
            peak_hand_torque=measure.peak_hand_torque, peak_grasp_wrench=measure.peak_grasp_wrench,
            in_hand_slip=measure.slip, in_hand_rotation=measure.slip_rotation, hold_drift=drift[0],
            hold_drift_rotation=drift[1], release_distance=release_distance, max_tracking_error=measure.max_track,
            goal_position_error=hold_error[0], goal_rotation_error=hold_error[1],
            rest_position_error=rest_error[0], rest_rotation_error=rest_error[1],
            compliance_peak=measure.compliance_peak, sim_time=float(data.time), wall_time=wall, log_path=None)
        if writer is not None:
            report.log_path = str(writer.close(_summary(report)))
            report.message_counts = dict(writer.counts)
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    return report


def _summary(report: ReplayReport) -> dict:
    """The log's ``mjcplan.report`` metadata record."""
    return {"verdict": report.verdict, "grasp_model": report.grasp_model,
            "peak_torque_ratio": json_list(report.peak_torque_ratio), "peak_hand_force": f"{report.peak_hand_force:.3f}",
            "in_hand_slip": f"{report.in_hand_slip:.5f}", "in_hand_rotation": f"{report.in_hand_rotation:.5f}",
            "peak_grasp_wrench": json_list(report.peak_grasp_wrench),
            "goal_position_error": f"{report.goal_position_error:.4f}", "goal_rotation_error": f"{report.goal_rotation_error:.4f}",
            "rest_position_error": f"{report.rest_position_error:.4f}", "rest_rotation_error": f"{report.rest_rotation_error:.4f}"}
