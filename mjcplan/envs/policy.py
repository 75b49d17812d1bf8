"""The plan as a controller (:class:`PlanPolicy`): computed torque and joint PD along the planned
trajectory, the planned hand wrench as feed-forward, the gripper's phases (close, move, hold, release,
rest). The one controller the replay and the dm_control environment share."""

from __future__ import annotations

import mujoco
import numpy as np

from mjcplan.envs.arrival import Arrival, arrival_direction
from mjcplan.envs.backoff import plan_back_off
from mjcplan.envs.model import ARM, GRASP_MODELS, JOINT_NAMES, HandSensor, as_slice
from mjcplan.envs.schedule import (
    FINGER_CLEARANCE,
    ReplayTiming,
    back_off_distance,
    hermite,
    knot_velocities,
    smoothstep,
    time_parameterise,
)
from mjcplan.errors import ParameterError
from mjcplan.scene import Scene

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
RELAX_TIME_CONSTANTS = 5.0  # over ``ReplayTiming.relax`` (PlanPolicy._relax): e^-5 of the servo's push left
YIELD_LIMIT = 1.5  # the relax's yield at most this times the push it measured first (PlanPolicy._relax)
# s of ``close`` over which a hand started short of the grasp (``approach_from``) moves in to it, the fingers
# open; they close in the rest of ``close``.
APPROACH_TIME = 0.25


class PlanPolicy:
    """The replay's controller as a policy: ``action = policy(timestep)`` (see the module docstring).

    Also the plan's schedule: ``phase(t)``, ``reference(t)``, ``path_index(t)`` and the phase boundaries
    (``move_end``, ``hold_end``, ``open_end``, ``release_end``, ``end_time``), which the replay's measurements
    use. ``initial_qpos`` is where its episode starts: the trajectory's first configuration, the pads
    ``FINGER_CLEARANCE`` off the object. ``approach_from`` (a scene qpos) starts the hand short of the grasp
    instead: over the first ``APPROACH_TIME`` of ``close`` it moves in to the trajectory's first configuration
    (a smoothstep), the fingers held at the opening ``approach_from`` gives them, and then they close; the
    episode should start there (``initial_qpos`` is then ``approach_from``). Stateful (the
    feed-forward is refreshed every few steps); a ``FIRST`` time step resets it."""

    def __init__(self, scene: Scene, plan, grasp: str = "friction", trajectory=None, timing: ReplayTiming = ReplayTiming(),
                 approach_from=None):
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
        # Phase boundaries: close | move | hold | release (relax, open, back off) | rest.
        self.ramp = min(MOVE_RAMP, float(times[-1] - times[0]))
        self.move_end = times[-1] + self.ramp
        self.hold_end = self.move_end + timing.hold
        self.relax_end = self.hold_end + timing.relax
        self.open_end = self.relax_end + timing.open
        self.back_off = back_off_distance(scene, self.grasp, timing.back_off) if timing.back_off > 0 else 0.0
        self.back_path = plan_back_off(scene, self.qpos[-1], self.grasp, self.back_off, self.path[-1])  # a straight retreat
        self.q_back = self.back_path.end
        self.back_off_time = self.back_path.duration(scene, timing.back_off_time)
        self.release_end = self.open_end + self.back_off_time
        self.end_time = self.release_end + timing.rest
        self.open_width = min(self.grasp.width + 4 * FINGER_CLEARANCE, robot.gripper_max_opening)
        self.hold_command = 0.0 if grasp == "friction" else self.grasp.width  # friction: 0 squeezes at the force limit
        # The opening's ramp starts where the finger servo pushes with the grip force on pads at the grasp's width.
        squeeze = robot.gripper_grip_force / float(scene.model.actuator_gainprm[scene.model.actuator("gripper").id, 0])
        self.open_from = max(self.hold_command, self.grasp.width - squeeze)
        initial = self.qpos[0].copy()
        initial[robot.finger_qpos_adr] = self.grasp.width / 2.0 + FINGER_CLEARANCE
        self.approach = None
        if approach_from is not None:
            approach = np.array(approach_from, dtype=float)
            if approach.shape != initial.shape:
                raise ParameterError(f"approach_from must be a scene qpos of {initial.shape[0]} numbers, got shape {approach.shape}")
            initial = approach
            self.approach = (approach[robot.arm_qpos_adr], float(approach[robot.base_qpos_adr]),
                             float(np.sum(approach[robot.finger_qpos_adr])))
        self.initial_qpos = initial
        # The controller's own model of the robot (the scene as written: the same links and masses), for the
        # bias forces and the TCP Jacobian at the observed joint state.
        self.model = scene.model
        self.data = mujoco.MjData(scene.model)
        self.data.qpos[:] = scene.start_qpos
        model = self.model
        joints = [model.joint(j).id for j in JOINT_NAMES]
        self._robot_q = as_slice(model.jnt_qposadr[joints])
        self._robot_v = as_slice(model.jnt_dofadr[joints])
        self.arm_q, self.base_q = robot.arm_qpos_adr, robot.base_qpos_adr
        self.sensor = HandSensor(model, robot)
        self.yields = grasp == "friction"  # the weld's reference neither arrives nor yields (docs/design.md §9)
        self.arm_v = as_slice(robot.arm_dof_adr)
        self.tcp = robot.tcp_site
        self.arrival = Arrival(*arrival_direction(model, self.data, self.qpos, self.tcp), KP,  # envs/arrival.py
                               model.dof_frictionloss[self.arm_v], robot.max_hand_force, model.opt.timestep, timing.hold)
        self.jac = np.zeros((6, model.nv))
        self.bias = np.zeros(model.nv)
        self._segments()
        self._tabulate()
        self.reset()

    def _segments(self) -> None:
        """The reference K_p q_ref + K_d q̇_ref on each piece of the schedule, for the per-step code: on the
        move's path steps the cubic Hermite through the poses (control points times K_p, and times K_d / d_k
        for the velocity, which the path's rate then scales), then hold, back-off (a smoothstep) and rest."""
        arm, base = self.qpos[:, self.arm_q], self.qpos[:, self.base_q]
        back_arm = self.q_back[self.arm_q]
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
        self._rest = KP * back_arm

    def reset(self) -> None:
        self.k = 0
        self.steps = 0
        self.feedforward = np.zeros(7)
        self.relaxed = np.zeros(7)  # rad the arm's reference has yielded during relax (see _relax)
        self.yield_bound = None  # N m, how far its servo torque may yield (set at relax's first step)
        self.arrival.reset()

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
            return self.qpos[-1], np.zeros(nq), self.wrenches[-1] * float(self.carried_share(np.array([t]))[0])
        s, rate = smoothstep(min(1.0, (t - self.open_end) / max(self.back_off_time, 1e-9)))
        q_ref, dq_ds = self.back_path.at(np.array([s]))
        return q_ref[0], dq_ds[0] * (rate / max(self.back_off_time, 1e-9)), np.zeros(6)

    def move_states(self, t: np.ndarray):
        """:meth:`_move_state` of each instant of ``t`` (an array, every one within the move), vectorised:
        (path steps k, fractions α, rates); the same arithmetic, element by element."""
        times, start, ramp = self.times, self._times[0], self.ramp
        u, total = t - start, self._times[-1] - start
        tau, rate = t.copy(), np.ones_like(t)
        if ramp > 0.0:
            up, late = u < ramp, u > total
            flat = ~up & ~late
            tau[up], rate[up] = start + 0.5 * u[up] * u[up] / ramp, u[up] / ramp
            tau[flat] = start + u[flat] - 0.5 * ramp
            after = u[late] - total
            tau[late] = start + total - 0.5 * ramp + after - 0.5 * after * after / ramp
            rate[late] = (ramp - after) / ramp
        k = np.minimum(np.searchsorted(times, tau, side="right") - 1, len(times) - 2).clip(0)
        return k, (tau - times[k]) * (1.0 / self.durations)[k], rate

    def planned_wrenches(self, t: np.ndarray) -> np.ndarray:
        """:meth:`planned_wrench` at each instant of the array ``t``, (N, 6), vectorised."""
        out = np.zeros((len(t), 6))
        held = (t >= self.times[0]) & (t < self.relax_end)
        out[held] = self.wrenches[-1] * self.carried_share(t[held])[:, None]
        if len(self.times) > 1:
            move = (t >= self.times[0]) & (t < self.move_end)
            k, alpha, _ = self.move_states(t[move])
            out[move] = self.wrenches[k] + alpha[:, None] * self._wrench_step[k]
        return out

    def planned_wrench(self, t: float) -> np.ndarray:
        """The planned hand wrench (6,) at time ``t``: :meth:`reference`'s third item, without the rest."""
        if self.times[0] <= t < self.move_end and len(self.times) > 1:
            return self._wrench_at(*self._move_state(t)[:2])
        return self.reference(t)[2]

    def carried_share(self, t: np.ndarray) -> np.ndarray:
        """The share of the goal's planned wrench the feed-forward adds at the instants ``t`` (after the move):
        all of it through hold, ramped out over relax (a smoothstep), none from then on."""
        s, _ = smoothstep(np.clip((t - self.hold_end) / max(self.timing.relax, 1e-9), 0.0, 1.0))
        return np.where(t < self.relax_end, 1.0 - s, 0.0)

    def gripper_commands(self, t: np.ndarray) -> np.ndarray:
        """The gripper's command at the instants ``t``: the hold's until relax ends, then over ``open`` a
        smoothstep from ``open_from`` (where the servo still squeezes at the grip force) to ``open_width``: the
        squeeze eases off and the pads draw back along their normals, not in one step (which snapped them open
        in 10 ms)."""
        s, _ = smoothstep(np.clip((t - self.relax_end) / max(self.timing.open, 1e-9), 0.0, 1.0))
        return np.where(t < self.relax_end, self.hold_command, self.open_from + s * (self.open_width - self.open_from))

    def gripper_command(self, t: float) -> float:
        return float(self.gripper_commands(np.array([t]))[0])

    # -- the policy ----------------------------------------------------------------------------------------
    def commands(self, t: np.ndarray):
        """The controller's schedule at the instants ``t`` (an array), vectorised: (K_p q_ref + K_d q̇_ref (N, 7),
        the base's target (N,), the planned wrench the feed-forward adds (N, 6), whether it adds one (N,),
        the gripper's command (N,)), from the per-piece tables of :meth:`_segments`: on the move's path steps
        the cubic Hermite, then hold, back-off (a smoothstep) and rest; ``reference(t)``'s numbers."""
        n = len(t)
        reference, base = np.empty((n, 7)), np.empty(n)
        wrench, carries = np.zeros((n, 6)), np.zeros(n, dtype=bool)
        times0 = self._times[0]
        move = (t >= times0) & (t < self.move_end)
        if move.any():
            k, alpha, rate = self.move_states(t[move])
            value, slope = hermite(alpha)
            position, velocity, along = self._hermite_position[k], self._hermite_velocity[k], self._hermite_base[k]
            reference[move] = (sum(value[j][:, None] * position[:, j] for j in range(4))
                               + rate[:, None] * sum(slope[j][:, None] * velocity[:, j] for j in range(4)))
            base[move] = sum(value[j] * along[:, j] for j in range(4))
            wrench[move] = self.wrenches[k] + alpha[:, None] * self._wrench_step[k]
            carries[move] = True
        close = t < times0
        reference[close], base[close] = self._close, self._base[0]
        approaching = close & (t < APPROACH_TIME) if self.approach is not None else np.zeros(n, dtype=bool)
        if approaching.any():  # the hand moves in from approach_from
            arm_from, base_from, _ = self.approach
            arm_to = self.qpos[0, self.arm_q]
            s, rate = smoothstep(t[approaching] / APPROACH_TIME)
            reference[approaching] = (KP * (arm_from + s[:, None] * (arm_to - arm_from))
                                      + KD * (arm_to - arm_from) * (rate / APPROACH_TIME)[:, None])
            base[approaching] = base_from + s * (self._base[0] - base_from)
        hold = ~move & ~close & (t < self.open_end)  # hold, relax and open: the hand stays at the goal
        reference[hold], base[hold] = self._hold, self._base[-1]
        held = hold & (t < self.relax_end)  # the feed-forward carries the goal's wrench, ramped out over relax
        wrench[held], carries[held] = self.wrenches[-1] * self.carried_share(t[held])[:, None], True
        release = (t >= self.open_end) & (t < self.release_end)
        if release.any():
            inverse_time = 1.0 / max(self.back_off_time, 1e-9)
            s, rate = smoothstep(np.minimum(1.0, (t[release] - self.open_end) * inverse_time))
            q, dq_ds = self.back_path.at(s)  # the straight retreat's waypoints (envs/backoff.py)
            reference[release] = KP * q[:, self.arm_q] + KD * dq_ds[:, self.arm_q] * (rate * inverse_time)[:, None]
            base[release] = q[:, self.base_q]
        rest = t >= self.release_end
        reference[rest], base[rest] = self._rest, float(self.q_back[self.base_q])
        gripper = self.gripper_commands(t)
        if self.approach is not None:
            gripper[t < APPROACH_TIME] = self.approach[2]
        return reference, base, wrench, carries, gripper

    def _tabulate(self) -> None:
        """:meth:`commands` at the instants a replay visits (the physics clock from 0 in steps of the scene's
        timestep, added up as MuJoCo adds it), so that a step on that clock looks its commands up."""
        steps = int(np.ceil(self.end_time / self.model.opt.timestep)) + 2
        self._clock = np.cumsum(np.r_[0.0, np.full(steps - 1, self.model.opt.timestep)])
        reference, base, wrench, carries, gripper = self.commands(self._clock)
        self._actions = np.column_stack([base, reference, gripper])  # each step's action before feed-forward and PD
        self._wrenches = [w if c else None for w, c in zip(wrench, carries.tolist())]

    def __call__(self, timestep) -> np.ndarray:
        """The action for ``timestep`` (a ``FIRST`` one resets the policy): :meth:`act` on its observation."""
        if timestep.first():
            self.reset()
        return self.act(timestep.observation)

    def act(self, obs) -> np.ndarray:
        """The action for the observations ``obs`` (the environment's, or the task's
        ``live_observation()``): :meth:`commands` (looked up on the replay's clock, else computed at the
        observation's time) through feed-forward plus PD."""
        t = obs["time"][0]
        i = self.steps
        if i < len(self._clock) and t == self._clock[i]:
            action, wrench = self._actions[i].copy(), self._wrenches[i]
        else:
            reference, base, wrench, carries, gripper = (column[0] for column in self.commands(np.array([t])))
            action, wrench = np.r_[base, reference, gripper], wrench if carries else None
        positions, velocities = obs["joint_positions"], obs["joint_velocities"]
        if i % FEEDFORWARD_EVERY == 0:  # quasi-static: bias and Jacobian change slowly
            self._update_feedforward(positions, velocities, wrench)
        self.steps = i + 1
        arm = action[1:8]  # K_p q_ref + K_d q̇_ref + feed-forward - K_p q - K_d q̇
        arm += self.feedforward
        arm -= KP * positions[ARM]
        arm -= KD * velocities[ARM]
        if t >= self.move_end and self.yields:  # hold: the reference arrives; from relax on, it yields
            if t < self.hold_end:
                force = self.sensor.hand_force(obs["tcp_pose"][3:], obs["ft_wrench"])
                self.arrival.step(obs["tcp_pose"][:3], self.jac[:3, self.arm_v], self.qpos[-1, self.arm_q] - positions[ARM],
                                  float(np.linalg.norm(force)))
            elif t < self.relax_end:
                self._relax(obs, wrench)
            arm += KP * (self.arrival.offset - self.relaxed)
        return action

    def _relax(self, obs: dict, planned) -> None:
        """One step of relax (docs/design.md §9): the arm's reference yields to the hand's wrench W on the object
        measured by the F/T sensor (:class:`HandSensor`) until it is the planned W_p (ramped out):
        Δq_ref = −(dt / τ) K_p⁻¹ Jᵀ (W − W_p), τ = relax / ``RELAX_TIME_CONSTANTS``, so the servo's push decays
        as exp(−t / τ) whatever held it (a support that stopped the object short, the base's lean, the joints'
        friction). The yield's servo torque (a vector's norm) stays within ``YIELD_LIMIT`` times the first
        step's push with the joints' friction (``yield_bound``; why: docs/design.md §9)."""
        force, torque = self.sensor.hand_force_torque(obs["tcp_pose"][3:], obs["ft_wrench"])
        error = np.r_[force, torque] - (0.0 if planned is None else planned)
        push = error @ self.jac[:, self.arm_v]  # N m, the servo torque that pushes with the error
        if self.yield_bound is None:
            self.yield_bound = YIELD_LIMIT * float(np.linalg.norm(np.abs(push) + self.model.dof_frictionloss[self.arm_v]))
        rate = min(1.0, self.model.opt.timestep * RELAX_TIME_CONSTANTS / max(self.timing.relax, 1e-9))
        self.relaxed += rate * push / KP
        torque = float(np.linalg.norm(KP * self.relaxed))
        if torque > self.yield_bound:
            self.relaxed *= self.yield_bound / torque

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

