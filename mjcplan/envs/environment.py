"""The tasks as dm_control environments, and the plan as a policy (issue #18).

``env = load(scene)`` is a ``dm_control.rl.control.Environment`` (the ``dm_env`` interface) over the replay's
physics (:func:`build_physics_model`: one model, built one way); ``PlanPolicy(scene, plan)`` is the replay's
controller as a policy on ``TimeStep``s; :func:`mjcplan.replay` runs that policy in that environment.

**Actions**: one (9,) float64 array per physics step (2 ms), in the model's actuator order, named (tab-joined)
``base_x, joint1 .. joint7, gripper``:

- ``base_x``: the base's position target along its rail, m (a stiff position servo), ``[-1.6, 1.6]``;
- ``joint1..7``: arm joint torques, N m, bounded by the motors' limits ``±(50 50 30 30 30 20 20)``; unbounded
  (``±mjMAXVAL``) with ``torque_limits="reported"``, where the motors apply whatever is asked;
- ``gripper``: the opening the finger servo drives to, m, ``[0, 0.084]``. Its force is capped at the grip
  force (30 N), so ``0`` squeezes whatever lies between the pads at 30 N. With ``grasp="weld"`` the object is
  welded to the hand (as it lies in the hand at that moment) while the command is narrower than the opening
  the fingers had at reset, and let go when it opens past that.

**Observations** (float64, SI, world frame unless said): ``time`` (1,) s; ``joint_positions``,
``joint_velocities`` (12,) of ``JOINT_NAMES`` (``base_x`` m; the compliance hinges, the base's lean that a
real robot would need an IMU for, and ``joint1..7`` rad; the fingers' half-openings m); ``joint_torques`` (7,) N m, what the arm motors applied; ``ft_wrench`` (6,)
the flange F/T sensor, force N and torque N m in the sensor's frame (what the flange exerts on the gripper);
``tcp_pose``, ``object_pose`` (7,) ``[x y z qw qx qy qz]``; ``tcp_in_object`` (7,) the in-hand pose (the TCP
in the object's frame); ``contact_forces`` (2, 3) N, the gripper's and every other contact's (the table, the
floor...) force on the object; ``contact_points`` (2,) how many contact points each. Positions and
velocities are those after the step; the forces were computed during it. All of it is MuJoCo sensors that
the model builder adds, read in one copy per step.

**Reward** per step = progress − torque penalty − slip penalty, where

- progress = (e_before − e_after) / e_start, with e = |object position − goal| + r · (rotation to the goal),
  r the object's radius (r · angle: how far its farthest point turns): an episode's progress sums to 1 when
  the object ends at the goal, to 0 where it started;
- torque penalty = Σ_j max(0, |commanded τ_j| / limit_j − 1) · Δt: a second at twice one joint's limit costs
  what reaching the goal earns;
- slip penalty = the growth, this step, of the largest in-hand offset d = |Δp| + 0.1 m/rad · |Δθ| (the TCP
  in the object's frame, from where it was when the hand took hold: its pads touch the object, or the weld
  holds), over 5 mm: over a grasp it sums to the largest slip / 5 mm, so slipping by the replay verdict's
  tolerance (5 mm, or 3°) costs what reaching the goal earns.

**Termination**: at ``time_limit`` (discount 1), or when the object drops: its origin falls ``DROP_HEIGHT``
below the lower of its start and goal heights (discount 0). ``drop_terminates=False`` runs on regardless, as
:func:`mjcplan.replay` does to measure where the object ended.

**The policy**: computed torque on the arm, τ = bias(q, q̇) + J_pᵀ F̂_h + J_rᵀ τ̂_h + K_p (q_ref − q) +
K_d (q̇_ref − q̇): the robot's gravity and Coriolis terms (from the controller's own model of the robot, at
the observed joint state) and the planner's hand wrench as feed-forward, refreshed every
``FEEDFORWARD_EVERY`` steps, and a moderately stiff joint PD along the time-parameterised trajectory (see
``KP``) every step; the base tracks the planned ``base_x``; the gripper command follows the phases ``close``,
``move``, ``hold``, ``release``, ``rest`` (:class:`ReplayTiming`). The same schedule (``phase``,
``reference``, ``path_index``) tells :class:`mjcplan.envs.replaying.Measurements` what an observation was meant to be.

Speed: a replay steps this environment some 15000 times, so the per-step code (the ``Physics.step`` below,
the task's hooks, the policy) is written to cost about what the former bare ``mj_step`` loop's controller did.
dm_control's MuJoCo wrapper (and with it a rendering backend) is imported when an environment is made.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass

import mujoco
import numpy as np
from dm_control.rl import control
from dm_env import specs

from mjcplan.errors import ParameterError
from mjcplan.poses import compose, inverse, quat_angle, rotation_angle
from mjcplan.scene import ARM_JOINTS, COMPLIANCE_JOINTS, FINGER_JOINTS, Scene, load_scene

TORQUE_MODES = ("enforced", "reported")
GRASP_MODELS = ("friction", "weld")
ACTION_NAMES = ("base_x", *ARM_JOINTS, "gripper")  # the robot MJCF's actuator order
JOINT_NAMES = ("base_x", *COMPLIANCE_JOINTS, *ARM_JOINTS, *FINGER_JOINTS)  # the robot's qpos order
ARM = slice(3, 10)  # joint1..7 in JOINT_NAMES
OBJECT_SPEED = 0.05  # m/s
OBJECT_TURN = 0.2  # rad/s
JOINT_SPEED = 0.3  # rad/s
BASE_SPEED = 0.05  # m/s
MIN_STEP_TIME = 0.02  # s per path step
# s over which the move's speed ramps up from rest and back down to it (see PlanPolicy.path_time): started
# at full speed, the reference velocity's step put K_d q̇ into one physics step (the flip's J3 jumped by
# 0.44 of its limit at the move's first step).
MOVE_RAMP = 0.3
# Joint servo gains. Moderate on purpose: the feed-forward carries the planned load, and a stiffer servo
# (measured with 3.3x these gains) makes a rigid grasp fight the supports: an object in line contact
# then rests on one end of the line after a few mm of tracking error and the hand carries the roll
# moment (tatami_unload J4 went 0.95 -> 1.11 of its limit). A real arm's reducers are compliant too.
KP = np.array([1200.0, 1200.0, 900.0, 900.0, 600.0, 300.0, 300.0])  # N m/rad
KD = np.array([66.0, 66.0, 44.0, 44.0, 27.0, 16.0, 16.0])  # N m s/rad
FEEDFORWARD_EVERY = 4  # physics steps (8 ms) between updates of the feed-forward torque
NOSLIP_ITERATIONS = 20  # see build_physics_model
FINGER_CLEARANCE = 0.002  # m each pad stands off the object before ``close``
HINGE_SETTLE_ITERATIONS = 4
DROP_HEIGHT = 0.1  # m below the lower of the object's start and goal heights: dropped
SLIP_ROTATION_LENGTH = 0.1  # m/rad: 3 deg of in-hand turn weigh as 5 mm of travel (the verdict's 5 mm / 3 deg)
SLIP_SCALE = 0.005  # m of in-hand slip that cost what the whole progress earns
TORQUE_PENALTY = 1.0  # per second and per unit of torque over a limit (in units of that limit)
OBSERVATION_SHAPES = {"time": (1,), "joint_positions": (12,), "joint_velocities": (12,), "joint_torques": (7,),
                      "ft_wrench": (6,), "tcp_pose": (7,), "object_pose": (7,), "tcp_in_object": (7,),
                      "contact_forces": (2, 3), "contact_points": (2,)}


def build_physics_model(scene: Scene, remove=(), torque_limits: str = "enforced", grasp: str = "friction",
                        grip_force: float | None = None) -> mujoco.MjModel:
    """The replay's (and the environment's) model: an :class:`mujoco.MjSpec` edit of the scene.

    The compliance hinges are live (their stiffness and damping are in the MJCF); the object is a free body;
    environment bodies named in ``remove`` (``("table",)``) are deleted. The grasp is one of

    - ``"friction"`` (the default): nothing but the fingers holds the object. One force-limited servo drives
      the coupled fingers (``gripper`` in the robot MJCF) and squeezes at the grip force (30 N, the MJCF's
      ``gripper_grip_force``; ``grip_force=`` overrides it); the pads collide with the object with their own
      friction (0.6, priority 1, condim 3: up to four corner points per pad face). Contacts use elliptic
      friction cones (the planner's inscribed pyramids lie inside them) and MuJoCo's noslip solver
      (``NOSLIP_ITERATIONS``): MuJoCo's soft contacts otherwise let a static grasp creep under a steady
      tangential load (measured on the 1 kg bar of tests/test_grasp_physics.py held 5 s in the air: 4.4 mm
      of creep without it, 0.13 mm with 5 iterations, 0.04 mm / 0.14 deg with 20);
    - ``"weld"``: the rigid-attachment idealisation: a weld ``grasp`` between the gripper and the object
      transmits any force and torque, and the gripper does not collide with the object. The paper's
      table-removed comparison ("the robot followed the same motion") uses it. The environment sets the
      weld's relative pose when it attaches.

    ``torque_limits="enforced"`` keeps the arm motors' force ranges (they saturate, as the real robot's
    would); ``"reported"`` removes them to show the torque the motion needs. The sensors behind the
    environment's observations are added (``obs_*``); the robot's own ``hand_force``/``hand_torque`` stay.
    """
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
        weld.active = False  # attached by the environment when the hand closes
    _add_observation_sensors(spec)
    return spec.compile()


def _add_observation_sensors(spec: mujoco.MjSpec) -> None:
    """The sensors behind the observations, in the order of ``OBSERVATION_SHAPES`` (after the robot's F/T)."""
    sensor, obj = mujoco.mjtSensor, mujoco.mjtObj
    spec.add_sensor(name="obs_time", type=sensor.mjSENS_CLOCK)
    for kind, key in ((sensor.mjSENS_JOINTPOS, "position"), (sensor.mjSENS_JOINTVEL, "velocity")):
        for joint in JOINT_NAMES:
            spec.add_sensor(name=f"obs_{key}_{joint}", type=kind, objtype=obj.mjOBJ_JOINT, objname=joint)
    for joint in ARM_JOINTS:
        spec.add_sensor(name=f"obs_torque_{joint}", type=sensor.mjSENS_ACTUATORFRC, objtype=obj.mjOBJ_ACTUATOR, objname=joint)
    frames = (("tcp", obj.mjOBJ_SITE, "tcp", obj.mjOBJ_UNKNOWN, ""),
              ("object", obj.mjOBJ_XBODY, "object", obj.mjOBJ_UNKNOWN, ""),  # xbody: the body frame (= its free joint's qpos)
              ("tcp_in_object", obj.mjOBJ_SITE, "tcp", obj.mjOBJ_XBODY, "object"))
    for name, objtype, objname, reftype, refname in frames:
        for kind, part in ((sensor.mjSENS_FRAMEPOS, "pos"), (sensor.mjSENS_FRAMEQUAT, "quat")):
            spec.add_sensor(name=f"obs_{name}_{part}", type=kind, objtype=objtype, objname=objname, reftype=reftype, refname=refname)
    # Contact sensors, net force: [number of contact points, force (3,) of side 1 on side 2, world frame].
    found_and_force, netforce = 1 | 2, 3
    spec.add_sensor(name="obs_hand_contact", type=sensor.mjSENS_CONTACT, objtype=obj.mjOBJ_XBODY, objname="gripper_base",
                    reftype=obj.mjOBJ_BODY, refname="object", intprm=[found_and_force, netforce, 1])
    spec.add_sensor(name="obs_object_contact", type=sensor.mjSENS_CONTACT, objtype=obj.mjOBJ_BODY, objname="object",
                    intprm=[found_and_force, netforce, 1])


@dataclass(frozen=True)
class ReplayTiming:
    """Durations of the phases that are not the planned motion (s), and the back-off distance (m)."""

    close: float = 0.5
    hold: float = 1.0
    open: float = 0.3
    back_off_time: float = 0.7  # the shortest back-off; longer where a joint would pass JOINT_SPEED
    rest: float = 1.0
    back_off: float = 0.05  # m, the shortest back-off (longer where the pads held material deeper in)

    def __post_init__(self):
        for name in ("close", "hold", "open", "back_off_time", "rest", "back_off"):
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


def back_off_configuration(scene: Scene, q_final: np.ndarray, grasp, distance: float) -> np.ndarray:
    """The scene qpos with the TCP ``distance`` back along its approach axis from where it is at ``q_final``
    (IK on the planning model, seeded at ``q_final``; the best effort if IK does not converge)."""
    from mjcplan.robot.kinematics import ArmModel  # the planning model: built only when a release is replayed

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


def _set_weld(model: mujoco.MjModel, data: mujoco.MjData, eq: int) -> None:
    """Weld relpose = the object's pose in the gripper frame, as it is in ``data`` now."""
    b1, b2 = model.eq_obj1id[eq], model.eq_obj2id[eq]
    relative = compose(inverse(np.concatenate([data.xpos[b1], data.xquat[b1]])), np.concatenate([data.xpos[b2], data.xquat[b2]]))
    model.eq_data[eq, 0:3] = 0.0  # anchor at body2's origin
    model.eq_data[eq, 3:6] = relative[:3]
    model.eq_data[eq, 6:10] = relative[3:]
    model.eq_data[eq, 10] = 1.0  # torque scale


def _as_slice(indices):
    """A slice where the indices are consecutive (numpy copies slices several times faster than index lists)."""
    indices = np.asarray(indices)
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices


@functools.cache
def _physics_class():
    """dm_control's MuJoCo ``Physics`` with a leaner ``step`` (defined on first use: importing dm_control's
    MuJoCo wrapper picks a rendering backend)."""
    from dm_control.mujoco import engine

    class Physics(engine.Physics):
        """``step`` does what dm_control's does (for the Euler-type integrators: ``mj_step2``, then ``mj_step1``
        with ``legacy_step``), with its check for new MuJoCo warnings reduced to one test while there are none:
        the replay takes one step per action, and the generic check (a context manager) costs ~4 µs a step."""

        def _reload_from_data(self, data):
            super()._reload_from_data(data)
            self._mj = (self.model.ptr, self.data.ptr)
            self._mj_warnings = self.data.ptr.warning.number  # a live view
            self._clean = not self._mj_warnings.any()
            if self._mj[0].opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
                raise ParameterError("mjcplan's Physics steps the Euler-type integrators only, not RK4")

        def after_reset(self):
            super().after_reset()
            self._clean = not self.data.ptr.warning.number.any()  # mj_resetData clears the warnings

        def step(self, nstep: int = 1) -> None:
            if not self._clean:  # warnings were raised before: dm_control's own check picks out the new ones
                return super().step(nstep)
            model, data = self._mj
            if self.legacy_step:
                mujoco.mj_step2(model, data)
                if nstep > 1:
                    mujoco.mj_step(model, data, nstep - 1)
                mujoco.mj_step1(model, data)
            else:
                mujoco.mj_step(model, data, nstep)
            warnings = self._mj_warnings
            if warnings.any():  # all of them new: raise (or, in suppress_physics_errors, log) as dm_control does
                self._clean = False
                names = ", ".join(name for name, count in zip(mujoco.mjtWarning.__members__, warnings) if count)
                message = f"Physics state is invalid. Warning(s) raised: {names}"
                if getattr(self, "_warnings_cause_exception", True):
                    raise control.PhysicsError(message)
                logging.warning(message)

    return Physics


class ManipulationTask(control.Task):
    """Move the scene's object to its goal pose; see the module docstring for the spec."""

    def __init__(self, scene: Scene, model: mujoco.MjModel, grasp: str, initial_qpos=None, drop_terminates: bool = True):
        self.scene, self.grasp = scene, grasp
        self.initial_qpos = scene.start_qpos.copy() if initial_qpos is None else np.array(initial_qpos, dtype=float)
        if self.initial_qpos.shape != (model.nq,):
            raise ParameterError(f"initial_qpos must have the scene's {model.nq} qpos entries, got shape {self.initial_qpos.shape}")
        self.drop_terminates = drop_terminates
        if tuple(model.actuator(i).name for i in range(model.nu)) != ACTION_NAMES:
            raise ParameterError(f"the robot's actuators must be {', '.join(ACTION_NAMES)}, in that order")
        self.weld = model.equality("grasp").id if grasp == "weld" else None
        robot = scene.robot
        self.inverse_limits = 1.0 / robot.torque_limits
        self.hinge_q, self.hinge_v = robot.compliance_qpos_adr, robot.compliance_dof_adr
        self.hinge_stiffness = model.jnt_stiffness[[model.dof_jntid[d] for d in self.hinge_v]]
        self._goal_position, self._goal_quat = scene.goal_pose[:3].tolist(), scene.goal_pose[3:].copy()
        self.radius = float(np.max(np.linalg.norm(scene.object.mesh.vertices, axis=1)))
        self.drop_z = min(scene.start_pose[2], scene.goal_pose[2]) - DROP_HEIGHT
        self.timestep = float(model.opt.timestep)
        limited = model.actuator_ctrllimited.astype(bool)
        self._action_spec = specs.BoundedArray(
            (model.nu,), np.float64, np.where(limited, model.actuator_ctrlrange[:, 0], -mujoco.mjMAXVAL),
            np.where(limited, model.actuator_ctrlrange[:, 1], mujoco.mjMAXVAL), name="\t".join(ACTION_NAMES))
        self._observation_spec = {name: specs.Array(shape, np.float64, name=name) for name, shape in OBSERVATION_SHAPES.items()}
        self._layout(model)
        self._reset_state()

    def _layout(self, model: mujoco.MjModel) -> None:
        """Where each observation lies in ``sensordata``."""
        def block(*names):
            ids = [model.sensor(n).id for n in names]
            start = int(model.sensor_adr[ids[0]])
            stop = start + sum(int(model.sensor_dim[i]) for i in ids)
            if any(model.sensor_adr[b] != model.sensor_adr[a] + model.sensor_dim[a] for a, b in zip(ids, ids[1:])):
                raise AssertionError(f"sensors {names} are not contiguous")
            return slice(start, stop)

        self._slices = {
            "time": block("obs_time"),
            "joint_positions": block(*(f"obs_position_{j}" for j in JOINT_NAMES)),
            "joint_velocities": block(*(f"obs_velocity_{j}" for j in JOINT_NAMES)),
            "joint_torques": block(*(f"obs_torque_{j}" for j in ARM_JOINTS)),
            "ft_wrench": block("hand_force", "hand_torque"),
            "tcp_pose": block("obs_tcp_pos", "obs_tcp_quat"),
            "object_pose": block("obs_object_pos", "obs_object_quat"),
            "tcp_in_object": block("obs_tcp_in_object_pos", "obs_tcp_in_object_quat"),
        }
        self._contacts = block("obs_hand_contact", "obs_object_contact")  # [n_h, f_h (3), n_o, f_o (3)]
        # contact_forces, contact_points = M @ that: the hand's force on the object is f_h; the others' is
        # -f_o - f_h (f_o: the object's on everything it touches); the others' points n_o - n_h.
        m = np.zeros((8, 8))
        m[0:3, 1:4] = np.eye(3)
        m[3:6, 1:4] = m[3:6, 5:8] = -np.eye(3)
        m[6, 0], m[7, 0], m[7, 4] = 1.0, -1.0, 1.0
        self._contact_map = m
        self._object_pos = self._slices["object_pose"].start
        self._in_hand = self._slices["tcp_in_object"].start
        self._hand_points = self._contacts.start

    def _reset_state(self):
        self.attached = False
        self.torque_excess = 0.0
        self.error_start = self.error = 1.0
        self.grip_reference, self.slip_max = None, 0.0
        self.progress = self.slip = 0.0
        self.dropped = False

    # -- dm_control.rl.control.Task ------------------------------------------------------------------------
    def initialize_episode(self, physics):
        """The robot at ``initial_qpos``, the base leaning as far as its own weight bends the compliance
        hinges (the robot stood there before: starting upright, the base would sag at once)."""
        model, data = physics.model.ptr, physics.data.ptr
        self._sensordata, self._ctrl = data.sensordata, data.ctrl  # live views, read every step
        data.qpos[:] = self.initial_qpos
        data.qvel[:] = 0.0
        for _ in range(HINGE_SETTLE_ITERATIONS):  # fixed point of k θ = -bias(θ): converges in a few steps
            mujoco.mj_forward(model, data)
            data.qpos[self.hinge_q] = -data.qfrc_bias[self.hinge_v] / self.hinge_stiffness
        if self.weld is not None:
            data.eq_active[self.weld] = 0
        mujoco.mj_forward(model, data)
        self._reset_state()
        self.reset_opening = float(np.sum(data.qpos[self.scene.robot.finger_qpos_adr]))
        self.error = self.error_start = self._goal_error()

    def before_step(self, action, physics):
        action = np.asarray(action, dtype=np.float64)
        self._ctrl[:] = action
        excess = np.abs(action[1:8]) * self.inverse_limits
        self.torque_excess = float(np.sum(excess[excess > 1.0] - 1.0)) if excess.max() > 1.0 else 0.0
        if self.weld is not None:
            attach = bool(action[8] < self.reset_opening)
            if attach != self.attached:
                model, data = physics.model.ptr, physics.data.ptr
                if attach:
                    _set_weld(model, data, self.weld)
                data.eq_active[self.weld] = int(attach)
                self.attached = attach
                mujoco.mj_step1(model, data)  # the coming step's constraints, with the weld as it is now

    def after_step(self, physics):
        sensors = self._sensordata
        error = self._goal_error()
        self.progress = (self.error - error) / self.error_start
        self.error = error
        if self.attached or sensors[self._hand_points] > 0:
            at = self._in_hand
            pos, quat = sensors[at : at + 3].tolist(), sensors[at + 3 : at + 7]
            if self.grip_reference is None:  # the hand just took hold: slip counts from here
                self.grip_reference, self.slip_max = (pos, quat.copy()), 0.0
            ref_pos, ref_quat = self.grip_reference
            offset = math.dist(pos, ref_pos) + SLIP_ROTATION_LENGTH * quat_angle(ref_quat, quat)
            self.slip = (offset - self.slip_max) / SLIP_SCALE if offset > self.slip_max else 0.0
            self.slip_max = max(self.slip_max, offset)
        else:
            self.grip_reference, self.slip = None, 0.0
        self.dropped = bool(sensors[self._object_pos + 2] < self.drop_z)

    def _goal_error(self) -> float:
        sensors, at = self._sensordata, self._object_pos
        error = (math.dist(sensors[at : at + 3].tolist(), self._goal_position)
                 + self.radius * quat_angle(self._goal_quat, sensors[at + 3 : at + 7]))
        return max(error, 1e-6)

    def get_observation(self, physics):
        values = self._sensordata.copy()
        s = self._slices
        obs = {name: values[where] for name, where in s.items()}
        contacts = self._contact_map @ values[self._contacts]
        obs["contact_forces"] = contacts[:6].reshape(2, 3)
        obs["contact_points"] = contacts[6:]
        return obs

    def get_reward(self, physics):
        return self.progress - TORQUE_PENALTY * self.torque_excess * self.timestep - self.slip

    def get_termination(self, physics):
        return 0.0 if self.drop_terminates and self.dropped else None

    def action_spec(self, physics):
        return self._action_spec

    def observation_spec(self, physics):
        return dict(self._observation_spec)


def load(scene, remove=(), grasp: str = "friction", time_limit: float | None = None, *, torque_limits: str = "enforced",
         grip_force: float | None = None, initial_qpos=None, drop_terminates: bool = True) -> control.Environment:
    """The task of ``scene`` (a :class:`Scene` or a scene file) as a ``dm_control.rl.control.Environment``.

    ``remove``, ``grasp``, ``torque_limits``, ``grip_force``: as :func:`build_physics_model`. ``time_limit`` in s
    (``None``: none). ``initial_qpos``: where episodes start (the scene's qpos layout; default its ``start``
    keyframe; ``PlanPolicy.initial_qpos`` is where a plan's replay starts). ``drop_terminates``: whether a
    dropped object ends the episode. Actions, observations, reward, termination: the module docstring."""
    from dm_control.mujoco import wrapper

    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    if time_limit is not None and not (time_limit > 0):
        raise ParameterError(f"time_limit must be a positive duration in s or None, got {time_limit!r}")
    if grip_force is not None and not (np.isfinite(grip_force) and grip_force > 0):
        raise ParameterError(f"grip_force must be a positive force in N, got {grip_force!r}")
    model = build_physics_model(scene, tuple(remove), torque_limits, grasp, grip_force)
    physics = _physics_class().from_model(wrapper.MjModel(model))
    task = ManipulationTask(scene, model, grasp, initial_qpos, drop_terminates)
    return control.Environment(physics, task, time_limit=float("inf") if time_limit is None else float(time_limit))


class PlanPolicy:
    """The replay's controller as a policy: ``action = policy(timestep)`` (see the module docstring).

    Also the plan's schedule: ``phase(t)``, ``reference(t)``, ``path_index(t)`` and the phase boundaries
    (``move_end``, ``hold_end``, ``open_end``, ``release_end``, ``end_time``), which the replay's measurements
    use. ``initial_qpos`` is where its episode starts: the trajectory's first configuration, the pads
    ``FINGER_CLEARANCE`` off the object. Stateful (the feed-forward is refreshed every few steps); a
    ``FIRST`` time step resets it."""

    def __init__(self, scene: Scene, plan, grasp: str = "friction", trajectory=None, timing: ReplayTiming = ReplayTiming()):
        trajectory = trajectory or plan.robot_trajectory
        if trajectory is None or len(trajectory.qpos) == 0 or plan.grasp is None:
            raise ParameterError("the plan has no robot trajectory to replay: plan with optimise_motion=True and check plan.success")
        if grasp not in GRASP_MODELS:
            raise ParameterError(f"grasp must be one of {', '.join(GRASP_MODELS)}, got {grasp!r}")
        self.scene, self.grasp_model, self.timing = scene, grasp, timing
        robot = scene.robot
        self.qpos = trajectory.qpos
        self.wrenches = np.hstack([trajectory.hand_forces, trajectory.hand_torques])
        self.predicted_torques = trajectory.predicted_torques
        self.path = plan.object_path
        self.grasp = plan.grasp
        times = time_parameterise(self.path, self.qpos, scene) + timing.close
        self.times = times
        self.durations = np.maximum(np.diff(times), 1e-9)
        self.velocities = np.diff(self.qpos, axis=0) / self.durations[:, None]  # each path step's, at full speed
        self.knot_velocities = knot_velocities(self.velocities)
        # Phase boundaries: close | move | hold | release (open, back off) | rest.
        self.ramp = min(MOVE_RAMP, float(times[-1] - times[0]))
        self.move_end = times[-1] + self.ramp
        self.hold_end = self.move_end + timing.hold
        self.open_end = self.hold_end + timing.open
        self.back_off = back_off_distance(scene, self.grasp, timing.back_off) if timing.back_off > 0 else 0.0
        self.q_back = back_off_configuration(scene, self.qpos[-1], self.grasp, self.back_off) if self.back_off > 0 else self.qpos[-1]
        self.back_off_time = back_off_duration(self.q_back[robot.arm_qpos_adr] - self.qpos[-1, robot.arm_qpos_adr],
                                               timing.back_off_time)
        self.release_end = self.open_end + self.back_off_time
        self.end_time = self.release_end + timing.rest
        self.open_width = min(self.grasp.width + 4 * FINGER_CLEARANCE, robot.gripper_max_opening)
        self.hold_command = 0.0 if grasp == "friction" else self.grasp.width  # friction: 0 squeezes at the force limit
        initial = self.qpos[0].copy()
        initial[robot.finger_qpos_adr] = self.grasp.width / 2.0 + FINGER_CLEARANCE
        self.initial_qpos = initial
        # The controller's own model of the robot (the scene as written: the same links and masses), for the
        # bias forces and the TCP Jacobian at the observed joint state.
        self.model = scene.model
        self.data = mujoco.MjData(scene.model)
        self.data.qpos[:] = scene.start_qpos
        model = self.model
        joints = [model.joint(j).id for j in JOINT_NAMES]
        self._robot_q = _as_slice(model.jnt_qposadr[joints])
        self._robot_v = _as_slice(model.jnt_dofadr[joints])
        self.arm_q, self.base_q = robot.arm_qpos_adr, robot.base_qpos_adr
        self.arm_v = _as_slice(robot.arm_dof_adr)
        self.tcp = robot.tcp_site
        self.jac = np.zeros((6, model.nv))
        self.bias = np.zeros(model.nv)
        self._segments()
        self.reset()

    def _segments(self) -> None:
        """The reference K_p q_ref + K_d q̇_ref on each piece of the schedule, for the per-step code: on the
        move's path steps the cubic Hermite through the poses (control points times K_p, and times K_d / d_k
        for the velocity, which the path's rate then scales), then hold, back-off (a smoothstep) and rest."""
        arm, base = self.qpos[:, self.arm_q], self.qpos[:, self.base_q]
        back_arm, back_base = self.q_back[self.arm_q], float(self.q_back[self.base_q])
        back_time = max(self.back_off_time, 1e-9)
        self._times = self.times.tolist()
        self._inverse_durations = (1.0 / self.durations).tolist()
        # Per path step k, the arm's Hermite control points (q_k, d_k m_k, q_k+1, d_k m_k+1), (N-1, 4, 7).
        slopes = self.knot_velocities[:, self.arm_q]
        d = self.durations[:, None]
        points = np.stack([arm[:-1], d * slopes[:-1], arm[1:], d * slopes[1:]], axis=1)
        self._hermite_position = KP * points
        self._hermite_velocity = KD * points * (1.0 / self.durations)[:, None, None]
        base_slopes = self.knot_velocities[:, self.base_q]
        self._hermite_base = np.stack([base[:-1], self.durations * base_slopes[:-1], base[1:], self.durations * base_slopes[1:]], axis=1)
        self._base = base.tolist()
        self._wrench_step = np.diff(self.wrenches, axis=0)
        self._close = KP * arm[0]
        self._hold = KP * arm[-1]
        self._back_c = KP * arm[-1]
        self._back_d = KP * (back_arm - arm[-1])
        self._back_v = KD * (back_arm - arm[-1]) / back_time
        self._back_base = (float(base[-1]), back_base - float(base[-1]), 1.0 / back_time)
        self._rest = KP * back_arm

    def reset(self) -> None:
        self.k = 0
        self.steps = 0
        self.feedforward = np.zeros(7)

    # -- the schedule --------------------------------------------------------------------------------------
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

    def path_time(self, t: float) -> tuple[float, float]:
        """(the path's time at replay time ``t``, its rate d/dt). ``times`` are the path steps' instants at
        full speed; during the move the speed ramps linearly from 0 to full over ``ramp`` s and back to 0
        over the last ``ramp`` s, so the move takes ``ramp`` s longer and its reference velocity starts and
        ends at 0. Before and after the move, t itself (rate 1)."""
        start, ramp = self._times[0], self.ramp
        u, total = t - start, self._times[-1] - start
        if not (0.0 <= u < total + ramp) or ramp <= 0.0:
            return t, 1.0
        if u < ramp:
            return start + 0.5 * u * u / ramp, u / ramp
        if u <= total:
            return start + u - 0.5 * ramp, 1.0
        late = u - total
        return start + total - 0.5 * ramp + late - 0.5 * late * late / ramp, (ramp - late) / ramp

    def path_index(self, t: float) -> int:
        """The path step whose interval contains replay time ``t``."""
        if self._times[0] <= t < self.move_end:
            return self._move_state(t)[0]
        return self._index(t)

    def _index(self, tau: float) -> int:
        """The step whose interval holds path time ``tau`` (the last pose from its instant on)."""
        times = self._times
        if tau < times[self.k]:
            self.k = 0
        while self.k < len(times) - 1 and tau >= times[self.k + 1]:
            self.k += 1
        return self.k

    def _move_state(self, t: float) -> tuple[int, float, float]:
        """During the move: (the path step k, the fraction α through it, the path's rate) at replay time ``t``;
        never the last pose (rounding can put the ramp's end a hair past it)."""
        tau, rate = self.path_time(t)
        k = min(self._index(tau), len(self._times) - 2)
        return k, (tau - self._times[k]) * self._inverse_durations[k], rate

    def _wrench_at(self, k: int, alpha: float) -> np.ndarray:
        return self.wrenches[k] + alpha * self._wrench_step[k]

    def reference(self, t: float):
        """(q_ref, v_ref (both in the scene's qpos layout), planned hand wrench (6,)) at time ``t``."""
        if self.times[0] <= t < self.move_end and len(self.times) > 1:
            k, alpha, rate = self._move_state(t)
            d = self.durations[k]
            points = np.stack([self.qpos[k], d * self.knot_velocities[k], self.qpos[k + 1], d * self.knot_velocities[k + 1]])
            value, slope = hermite(alpha)
            return value @ points, (slope @ points) * (rate / d), self._wrench_at(k, alpha)
        nq = self.model.nq
        if t < self.times[0]:
            return self.qpos[0], np.zeros(nq), np.zeros(6)  # the object rests: the hand carries nothing
        if t < self.open_end:
            return self.qpos[-1], np.zeros(nq), self.wrenches[-1]
        s, rate = smoothstep(min(1.0, (t - self.open_end) / max(self.back_off_time, 1e-9)))
        q_ref = self.qpos[-1] + s * (self.q_back - self.qpos[-1])
        v_ref = (self.q_back - self.qpos[-1]) * (rate / max(self.back_off_time, 1e-9))
        return q_ref, v_ref, np.zeros(6)

    def planned_wrench(self, t: float) -> np.ndarray:
        """The planned hand wrench (6,) at time ``t``: :meth:`reference`'s third item, without the rest."""
        if self.times[0] <= t < self.move_end and len(self.times) > 1:
            return self._wrench_at(*self._move_state(t)[:2])
        return self.reference(t)[2]

    def gripper_command(self, t: float) -> float:
        return self.open_width if t >= self.hold_end else self.hold_command

    # -- the policy ----------------------------------------------------------------------------------------
    def __call__(self, timestep) -> np.ndarray:
        """The action for ``timestep`` (``reference(t)`` from the per-step tables, the same numbers)."""
        obs = timestep.observation
        if timestep.first():
            self.reset()
        t = float(obs["time"][0])
        wrench = None
        if self._times[0] <= t < self.move_end:
            k, alpha, rate = self._move_state(t)
            value, slope = hermite(alpha)
            reference = value @ self._hermite_position[k] + rate * (slope @ self._hermite_velocity[k])
            base = float(value @ self._hermite_base[k])
            if self.steps % FEEDFORWARD_EVERY == 0:
                wrench = self._wrench_at(k, alpha)
        elif t < self._times[0]:
            reference, base = self._close, self._base[0]
        elif t < self.open_end:
            reference, base, wrench = self._hold, self._base[-1], self.wrenches[-1]
        elif t < self.release_end:
            start, step, inverse_time = self._back_base
            s, rate = smoothstep(min(1.0, (t - self.open_end) * inverse_time))
            reference, base = self._back_c + s * self._back_d + rate * self._back_v, start + s * step
        else:
            reference, base = self._rest, self._back_base[0] + self._back_base[1]
        positions, velocities = obs["joint_positions"], obs["joint_velocities"]
        if self.steps % FEEDFORWARD_EVERY == 0:  # quasi-static: bias and Jacobian change slowly
            self._update_feedforward(positions, velocities, wrench)
        self.steps += 1
        action = np.empty(9)
        action[0] = base
        action[1:8] = reference + self.feedforward - KP * positions[ARM] - KD * velocities[ARM]
        action[8] = self.open_width if t >= self.hold_end else self.hold_command
        return action

    def _update_feedforward(self, positions, velocities, wrench) -> None:
        model, data = self.model, self.data
        data.qpos[self._robot_q] = positions
        data.qvel[self._robot_v] = velocities
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_comVel(model, data)
        mujoco.mj_rne(model, data, 0, self.bias)
        feedforward = self.bias[self.arm_v]
        if wrench is not None:
            mujoco.mj_jacSite(model, data, self.jac[:3], self.jac[3:], self.tcp)
            feedforward = feedforward + wrench @ self.jac[:, self.arm_v]
        self.feedforward = feedforward
