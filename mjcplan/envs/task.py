"""The tasks as dm_control environments, and the plan as a policy.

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
``reference``, ``path_index``) tells :class:`mjcplan.envs.measurements.Measurements` what an observation was meant to be.

Speed: a replay steps this environment some 15000 times, so the per-step code (the ``Physics.step`` below,
the task's hooks, the policy's table lookup, the measurements' one copy) is kept to a few plain-float and
small-array operations: the replay stays within about 2x of ``mj_step`` alone (benchmarks/components.py).
dm_control's MuJoCo wrapper (and with it a rendering backend) is imported when an environment is made.
"""

from __future__ import annotations

import functools
import logging
import math

import mujoco
import numpy as np
from dm_control.rl import control
from dm_env import specs

from mjcplan.bodies import ARM_JOINTS
from mjcplan.envs.model import (
    ACTION_NAMES,
    JOINT_NAMES,
    OBSERVATION_SHAPES,
    build_physics_model,
    check_grip_force,
    lean_base,
    set_weld,
)
from mjcplan.errors import ParameterError
from mjcplan.scene import Scene, load_scene

DROP_HEIGHT = 0.1  # m below the lower of the object's start and goal heights: dropped
SLIP_ROTATION_LENGTH = 0.1  # m/rad: 3 deg of in-hand turn weigh as 5 mm of travel (the verdict's 5 mm / 3 deg)
SLIP_SCALE = 0.005  # m of in-hand slip that cost what the whole progress earns
TORQUE_PENALTY = 1.0  # per second and per unit of torque over a limit (in units of that limit)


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
            if np.count_nonzero(warnings):  # all of them new: raise (or, in suppress_physics_errors, log) as dm_control does
                self._clean = False
                names = ", ".join(name for name, count in zip(mujoco.mjtWarning.__members__, warnings) if count)
                message = f"Physics state is invalid. Warning(s) raised: {names}"
                if getattr(self, "_warnings_cause_exception", True):
                    raise control.PhysicsError(message)
                logging.warning(message)

    return Physics


class ManipulationTask(control.Task):
    """Move the scene's object to its goal pose; see the module docstring for the spec."""

    def __init__(self, scene: Scene, model: mujoco.MjModel, grasp: str, initial_qpos=None, drop_terminates: bool = True,
                 reward: bool = True):
        self.scene, self.grasp_model = scene, grasp  # "friction" | "weld", as PlanPolicy.grasp_model
        self.initial_qpos = scene.start_qpos.copy() if initial_qpos is None else np.array(initial_qpos, dtype=float)
        if self.initial_qpos.shape != (model.nq,):
            raise ParameterError(f"initial_qpos must have the scene's {model.nq} qpos entries, got shape {self.initial_qpos.shape}")
        self.drop_terminates, self.rewarded = drop_terminates, reward
        if tuple(model.actuator(i).name for i in range(model.nu)) != ACTION_NAMES:
            raise ParameterError(f"the robot's actuators must be {', '.join(ACTION_NAMES)}, in that order")
        self.weld = model.equality("grasp").id if grasp == "weld" else None
        robot = scene.robot
        self.inverse_limits = 1.0 / robot.torque_limits
        self._inverse_limits = self.inverse_limits.tolist()
        self._omega = np.empty(3)
        self.hinge_q, self.hinge_v = robot.compliance_qpos_adr, robot.compliance_dof_adr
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
        lean_base(model, data, self.hinge_q, self.hinge_v)
        if self.weld is not None:
            data.eq_active[self.weld] = 0
        mujoco.mj_forward(model, data)
        self._reset_state()
        self.reset_opening = float(np.sum(data.qpos[self.scene.robot.finger_qpos_adr]))
        self.error = self.error_start = self._goal_error()

    def before_step(self, action, physics):
        action = np.asarray(action, dtype=np.float64)
        self._ctrl[:] = action
        if self.rewarded:
            excess = 0.0  # in plain floats: seven numbers a step
            for torque, inverse in zip(action[1:8].tolist(), self._inverse_limits):
                over = abs(torque) * inverse
                if over > 1.0:
                    excess += over - 1.0
            self.torque_excess = excess
        if self.weld is not None:
            attach = bool(action[8] < self.reset_opening)
            if attach != self.attached:
                model, data = physics.model.ptr, physics.data.ptr
                if attach:
                    set_weld(model, data, self.weld)
                data.eq_active[self.weld] = int(attach)
                self.attached = attach
                mujoco.mj_step1(model, data)  # the coming step's constraints, with the weld as it is now

    def after_step(self, physics):
        sensors = self._sensordata
        if not self.rewarded:  # nothing to keep track of but a drop that ends the episode
            self.dropped = self.drop_terminates and bool(sensors[self._object_pos + 2] < self.drop_z)
            return
        error = self._goal_error()
        self.progress = (self.error - error) / self.error_start
        self.error = error
        if self.attached or sensors[self._hand_points] > 0:
            at = self._in_hand
            pos, quat = sensors[at : at + 3].tolist(), sensors[at + 3 : at + 7]
            if self.grip_reference is None:  # the hand just took hold: slip counts from here
                self.grip_reference, self.slip_max = (pos, quat.copy()), 0.0
            ref_pos, ref_quat = self.grip_reference
            offset = math.dist(pos, ref_pos) + SLIP_ROTATION_LENGTH * self._angle(ref_quat, quat)
            self.slip = (offset - self.slip_max) / SLIP_SCALE if offset > self.slip_max else 0.0
            self.slip_max = max(self.slip_max, offset)
        else:
            self.grip_reference, self.slip = None, 0.0
        self.dropped = bool(sensors[self._object_pos + 2] < self.drop_z)

    def _goal_error(self) -> float:
        sensors, at = self._sensordata, self._object_pos
        error = (math.dist(sensors[at : at + 3].tolist(), self._goal_position)
                 + self.radius * self._angle(self._goal_quat, sensors[at + 3 : at + 7]))
        return max(error, 1e-6)

    def _angle(self, quat_a: np.ndarray, quat_b: np.ndarray) -> float:
        """:func:`mjcplan.poses.quat_angle` (MuJoCo's ``mju_subQuat``, the same numbers) into a kept buffer."""
        mujoco.mju_subQuat(self._omega, quat_b, quat_a)
        x, y, z = self._omega.tolist()
        return math.hypot(x, y, z)

    def get_observation(self, physics):
        values = self._sensordata.copy()
        s = self._slices
        obs = {name: values[where] for name, where in s.items()}
        contacts = self._contact_map @ values[self._contacts]
        obs["contact_forces"] = contacts[:6].reshape(2, 3)
        obs["contact_points"] = contacts[6:]
        return obs

    def live_observation(self) -> dict:
        """The observations :meth:`get_observation` copies, as views of MuJoCo's ``sensordata`` instead
        (without ``contact_forces`` and ``contact_points``): read as the state is, after each step, without a
        copy. For a loop that steps the task itself (:func:`mjcplan.replay`); valid from ``initialize_episode``
        on, never to be written."""
        views = {name: self._sensordata[where] for name, where in self._slices.items()}
        for view in views.values():
            view.flags.writeable = False  # a reader's slip would write into MuJoCo's own sensors
        return views

    @property
    def observation_slices(self) -> dict:
        """Where each observation of :meth:`live_observation` lies in ``sensordata`` (name -> slice)."""
        return self._slices

    def step(self, action, physics) -> None:
        """One physics step with ``action``, as ``dm_control``'s ``Environment.step`` takes it (``before_step``,
        the physics, ``after_step``) without the observation, reward and time step it builds."""
        self.before_step(action, physics)
        physics.step()
        self.after_step(physics)

    def get_reward(self, physics):
        if not self.rewarded:
            return 0.0
        return self.progress - TORQUE_PENALTY * self.torque_excess * self.timestep - self.slip

    def get_termination(self, physics):
        return 0.0 if self.drop_terminates and self.dropped else None

    def action_spec(self, physics):
        return self._action_spec

    def observation_spec(self, physics):
        return dict(self._observation_spec)


def load(scene, remove=(), grasp: str = "friction", time_limit: float | None = None, *, torque_limits: str = "enforced",
         grip_force: float | None = None, initial_qpos=None, drop_terminates: bool = True,
         perturbation=None, reward: bool = True) -> control.Environment:
    """The task of ``scene`` (a :class:`Scene` or a scene file) as a ``dm_control.rl.control.Environment``.

    ``remove``, ``grasp``, ``torque_limits``, ``grip_force``: as :func:`build_physics_model`. ``time_limit`` in s
    (``None``: none). ``initial_qpos``: where episodes start (the scene's qpos layout; default its ``start``
    keyframe; ``PlanPolicy.initial_qpos`` is where a plan's replay starts). ``drop_terminates``: whether a
    dropped object ends the episode. ``reward=False``: every reward 0.0, none computed (a run that only
    measures, as :func:`mjcplan.replay`). ``perturbation``: model error applied to the model
    (:class:`~mjcplan.envs.uncertainty.Perturbation`). Actions, observations, reward, termination: the module docstring."""
    from dm_control.mujoco import wrapper

    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    if time_limit is not None and not (time_limit > 0):
        raise ParameterError(f"time_limit must be a positive duration in s or None, got {time_limit!r}")
    check_grip_force(grip_force)
    model = build_physics_model(scene, tuple(remove), torque_limits, grasp, grip_force, perturbation)
    physics = _physics_class().from_model(wrapper.MjModel(model))
    task = ManipulationTask(scene, model, grasp, initial_qpos, drop_terminates, reward)
    return control.Environment(physics, task, time_limit=float("inf") if time_limit is None else float(time_limit))
