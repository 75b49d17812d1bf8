"""What a replay measured, and its verdict: peak joint torques against their limits, the hand's force,
slip in the hand, where the object ended after hold and after rest (:class:`ReplayReport`), computed
step by step from any controller's run (:class:`Measurements`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from mjcplan.bodies import COMPLIANCE_JOINTS
from mjcplan.envs.model import JOINT_NAMES, HandSensor
from mjcplan.envs.policy import PlanPolicy
from mjcplan.files.replaylog import ReplaySample
from mjcplan.goals import DEFAULT_POSITION_TOLERANCE, DEFAULT_ROTATION_TOLERANCE
from mjcplan.outcomes import times_limit
from mjcplan.poses import quat_angles, rotation_angle
from mjcplan.scene import Scene

# The verdict's clauses (docs/design.md §9): where the object must be, how far it may move in the hand,
# and how far over the payload a measured (noisy, dynamic) hand force may go.
# The goal's defaults; a scene may state its own (mjcplan.goals): the report carries the scene's.
GOAL_POSITION_TOLERANCE = DEFAULT_POSITION_TOLERANCE  # m, at the centre of mass
GOAL_ROTATION_TOLERANCE = DEFAULT_ROTATION_TOLERANCE  # rad
SLIP_TOLERANCE = 0.005  # m
SLIP_ROTATION_TOLERANCE = np.radians(3.0)
# Where the pads took hold, against the planned grasp: the compliant base leans 1-4 mrad under the arm before
# the fingers close (the TCP 1-4 mm off on the four tasks). Slip counts from where the pads took hold; this
# bounds the placement itself.
GRASP_OFFSET_TOLERANCE = 0.01  # m
GRASP_OFFSET_ROTATION_TOLERANCE = np.radians(5.0)
PAYLOAD_MARGIN = 1.05
# N the hand may still press on the object at the end of rest: "after release" means by itself (a pad left on
# the material after the back-off once held a case up that could not stand alone, and it read "at the goal").
RELEASE_FORCE_TOLERANCE = 0.5
LEAN = slice(JOINT_NAMES.index(COMPLIANCE_JOINTS[0]), JOINT_NAMES.index(COMPLIANCE_JOINTS[-1]) + 1)  # the compliance hinges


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
    in_hand_slip: float  # m, largest TCP move in the object frame since the pads took hold (move, hold)
    in_hand_rotation: float  # rad
    grasp_offset: float  # m, where the pads took hold (the TCP in the object frame) from the planned grasp
    grasp_offset_rotation: float  # rad
    hold_drift: float  # m, how far the TCP moved in the object frame from the start to the end of hold (creep)
    hold_drift_rotation: float  # rad
    release_distance: float  # m, TCP from its grasp position in the object frame after release and rest
    max_tracking_error: float  # m, object vs planned path
    goal_position_error: float  # m, at the end of hold
    goal_rotation_error: float  # rad
    rest_position_error: float  # m, after release and rest
    rest_rotation_error: float  # rad
    hand_force_after_release: float  # N, the hand's force on the object at the end of rest (0: let go)
    compliance_peak: np.ndarray  # (2,) rad, |compliance_x|, |compliance_y|
    sim_time: float
    wall_time: float
    log_path: str | None
    message_counts: dict = field(default_factory=dict)
    execution: dict = field(default_factory=dict)  # a perturbed replay's start (mjcplan.envs.execution), else {}
    goal_position_tolerance: float = GOAL_POSITION_TOLERANCE  # m, the scene's (mjcplan.goals)
    goal_rotation_tolerance: float = GOAL_ROTATION_TOLERANCE  # rad

    @property
    def within_limits(self) -> bool:
        """Every joint under its limit (with enforced limits a saturated motor counts as over)."""
        if self.torque_limits_mode == "enforced":
            return bool(np.all(self.peak_torque_ratio < 0.999))
        return bool(np.all(self.peak_torque_ratio <= 1.0))

    @property
    def at_goal(self) -> bool:
        """At the goal at the end of hold and after release."""
        return self._near_goal(self.goal_position_error, self.goal_rotation_error) and self._near_goal(
            self.rest_position_error, self.rest_rotation_error)

    def _near_goal(self, position_error: float, rotation_error: float) -> bool:
        return position_error <= self.goal_position_tolerance and rotation_error <= self.goal_rotation_tolerance

    @property
    def realtime_factor(self) -> float:
        return self.sim_time / max(self.wall_time, 1e-9)

    @property
    def failures(self) -> tuple[str, ...]:
        """The clauses of the verdict that fail: a subset of ``torque``, ``grasp``, ``slip``, ``payload``,
        ``hold``, ``rest``."""
        failed = []
        if not self.within_limits:
            failed.append("torque")
        if not (self.grasp_offset <= GRASP_OFFSET_TOLERANCE and self.grasp_offset_rotation <= GRASP_OFFSET_ROTATION_TOLERANCE):
            failed.append("grasp")
        if not (self.in_hand_slip <= SLIP_TOLERANCE and self.in_hand_rotation <= SLIP_ROTATION_TOLERANCE):
            failed.append("slip")
        if not self.peak_hand_force <= PAYLOAD_MARGIN * self.payload_force:
            failed.append("payload")
        if not self._near_goal(self.goal_position_error, self.goal_rotation_error):
            failed.append("hold")
        if not (self._near_goal(self.rest_position_error, self.rest_rotation_error)
                and self.hand_force_after_release <= RELEASE_FORCE_TOLERANCE):
            failed.append("rest")
        return tuple(failed)

    @property
    def ok(self) -> bool:
        return not self.failures

    def to_dict(self) -> dict:
        """The report as JSON-ready values, rounded to what the measurement resolves (the CLI's ``--json``,
        the replay benchmark's rows)."""
        return {"variant": self.variant, "torque_limits": self.torque_limits_mode, "grasp_model": self.grasp_model,
                "grip_force": None if np.isnan(self.grip_force) else self.grip_force, "verdict": self.verdict,
                "ok": self.ok, "failures": list(self.failures),
                "within_limits": self.within_limits, "peak_torque_ratio": self.peak_torque_ratio.round(4).tolist(),
                "peak_torque": self.peak_torque.round(3).tolist(), "peak_hand_force": round(self.peak_hand_force, 3),
                "peak_hand_force_predicted": round(self.peak_hand_force_predicted, 3),
                "goal_position_error": round(self.goal_position_error, 5), "goal_rotation_error": round(self.goal_rotation_error, 5),
                "rest_position_error": round(self.rest_position_error, 5), "rest_rotation_error": round(self.rest_rotation_error, 5),
                "hand_force_after_release": round(self.hand_force_after_release, 3),
                "in_hand_slip": round(self.in_hand_slip, 5), "in_hand_rotation": round(self.in_hand_rotation, 5),
                "grasp_offset": round(self.grasp_offset, 5), "grasp_offset_rotation": round(self.grasp_offset_rotation, 5),
                "peak_grasp_wrench": self.peak_grasp_wrench.round(3).tolist(),
                "realtime_factor": round(self.realtime_factor, 1), "log": self.log_path}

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
            torque = "over the torque limits: " + ", ".join(f"joint{j + 1} {times_limit(r)}" for j, r in enumerate(ratio) if r > 1.0)
        clauses = [torque]
        slip = f"in-hand slip {self.in_hand_slip * 1000:.1f} mm / {np.degrees(self.in_hand_rotation):.1f} deg"
        clauses.append(slip + (f" (over {SLIP_TOLERANCE * 1000:.0f} mm / {np.degrees(SLIP_ROTATION_TOLERANCE):.0f} deg)" if "slip" in failed else ""))
        offset = f"{self.grasp_offset * 1000:.1f} mm / {np.degrees(self.grasp_offset_rotation):.1f} deg off the planned grasp"
        clauses.append(f"took hold {offset}" + (f" (over {GRASP_OFFSET_TOLERANCE * 1000:.0f} mm / "
                                                 f"{np.degrees(GRASP_OFFSET_ROTATION_TOLERANCE):.0f} deg)" if "grasp" in failed else ""))
        if "payload" in failed:
            clauses.append(f"hand force {self.peak_hand_force:.1f} N over the payload's {self.payload_force:.1f} N")
        elif self.peak_hand_force > self.payload_force:  # within the margin the verdict allows: say it
            clauses.append(f"hand force {self.peak_hand_force:.1f} N within the payload's {self.payload_force:.1f} N "
                           f"+{(PAYLOAD_MARGIN - 1) * 100:.0f} % ({PAYLOAD_MARGIN * self.payload_force:.1f} N)")
        else:
            clauses.append(f"hand force {self.peak_hand_force:.1f} N within the payload's {self.payload_force:.1f} N")
        hold = f"{self.goal_position_error * 100:.1f} cm / {np.degrees(self.goal_rotation_error):.1f} deg"
        rest = f"{self.rest_position_error * 100:.1f} cm / {np.degrees(self.rest_rotation_error):.1f} deg"
        clauses.append(("NOT at the goal" if "hold" in failed else "at the goal") + f" after hold ({hold})")
        placed = self._near_goal(self.rest_position_error, self.rest_rotation_error)
        clauses.append(("at the goal" if placed else "NOT at the goal") + f" after release ({rest})")
        if self.hand_force_after_release > RELEASE_FORCE_TOLERANCE:
            clauses.append(f"NOT let go: the hand still presses on it with {self.hand_force_after_release:.1f} N")
        return f"{'OK' if not failed else 'FAIL'}: " + "; ".join(clauses)


# One physics step's row in Measurements' record: the observations the report reads (slices of the row).
_TIME, _TORQUES, _LEAN, _FT, _TCP_QUAT, _OBJECT, _IN_HAND = (slice(0, 1), slice(1, 8), slice(8, 10), slice(10, 16),
                                                            slice(16, 20), slice(20, 27), slice(27, 34))
ROW_WIDTH = 34


class Measurements:
    """Turns the environment's observations into the report: :meth:`after_step` after every physics step
    (records the step: a copy of the observations the report reads, into one array), :meth:`sample` at each
    logged instant (the log's sample), :meth:`report` at the end (the peaks and errors over the recorded
    steps, computed on the whole array at once). ``policy`` is the plan's schedule (a :class:`PlanPolicy`):
    which phase an instant belongs to and what the planner predicted there. Any controller's run in the
    environment can be measured so, with the plan it is compared against."""

    def __init__(self, scene: Scene, model: mujoco.MjModel, plan, capacity: int = 8192):
        robot = scene.robot
        self.scene, self.model = scene, model
        self.sensor = HandSensor(model, robot)
        self.grasp_in_object = plan.grasp.tcp_in_object
        self.limits = robot.torque_limits
        self.took_hold = None  # the TCP in the object frame at the move's first step
        self.grasp_offset = (0.0, 0.0)
        self._rows = np.empty((max(int(capacity), 1), ROW_WIDTH))
        self._count = 0
        self._policy = None
        self._gather = None  # where record() finds a row in sensordata (use_layout)

    def hand_wrench(self, obs: dict):
        """(sensor force, sensor torque in the world frame, hand force on the object, hand torque about the
        TCP, the grasp wrench at the TCP in the gripper frame (6,)): :meth:`hand_wrenches` of one observation."""
        return tuple(value[0] for value in self.hand_wrenches(obs["tcp_pose"][None, 3:], obs["ft_wrench"][None]))

    def hand_wrenches(self, tcp_quats: np.ndarray, ft_wrenches: np.ndarray):
        """:meth:`hand_wrench` of N observations at once: :meth:`HandSensor.wrenches`."""
        return self.sensor.wrenches(tcp_quats, ft_wrenches)

    def in_hand(self, obs: dict) -> tuple[float, float]:
        """(m, rad) the TCP moved in the object frame since the pads took hold (before: from the planned grasp)."""
        tcp_in_object = obs["tcp_in_object"]
        reference = self.grasp_in_object if self.took_hold is None else self.took_hold
        offset = tcp_in_object[:3] - reference[:3]
        return math.sqrt(float(offset @ offset)), rotation_angle(tcp_in_object, reference)

    def release_distance(self, obs: dict) -> float:
        """m, the TCP from its planned grasp position in the object frame."""
        return float(np.linalg.norm(obs["tcp_in_object"][:3] - self.grasp_in_object[:3]))

    def sample(self, obs: dict, policy: PlanPolicy) -> ReplaySample:
        """The log's sample at this instant (the peaks are :meth:`report`'s)."""
        t = float(obs["time"][0])
        k = policy.path_index(t)
        _, _, wrench = policy.reference(t)
        sensor_force, sensor_torque, hand_force, _, grasp_wrench = self.hand_wrench(obs)
        slip, slip_rotation = self.in_hand(obs)
        return ReplaySample(t, policy.phase(t), obs["joint_torques"].copy(), self.limits, policy.predicted_torques[k],
                            sensor_force, sensor_torque, hand_force, wrench[:3], self.scene.robot.max_hand_force,
                            obs["object_pose"].copy(), policy.path[k], k, grasp_wrench, slip, slip_rotation)

    def goal_error(self, obs: dict) -> tuple[float, float]:
        # at the centre of mass, less any turn about the scene's symmetry axis (mjcplan.goals)
        return self.scene.goal_tolerance.errors(obs["object_pose"], self.scene.goal_pose, self.scene.object.com)

    def after_step(self, obs: dict, policy: PlanPolicy) -> None:
        """Every physics step: the step recorded (what :meth:`report` reads), and where the pads took hold
        at the move's first step (from then on the log's slip counts from there)."""
        row = self._next_row()
        row[_TIME] = obs["time"]
        row[_TORQUES] = obs["joint_torques"]
        row[_LEAN] = obs["joint_positions"][LEAN]
        row[_FT] = obs["ft_wrench"]
        row[_TCP_QUAT] = obs["tcp_pose"][3:]
        row[_OBJECT] = obs["object_pose"]
        row[_IN_HAND] = obs["tcp_in_object"]
        self._recorded(row, obs, policy)

    def record(self, sensordata: np.ndarray, obs: dict, policy: PlanPolicy) -> None:
        """:meth:`after_step` for a loop that steps the task itself: the row gathered from MuJoCo's
        ``sensordata`` in one take (its places from :meth:`use_layout`), ``obs`` the task's live views of it."""
        if self._gather is None:
            raise RuntimeError("Measurements.record needs the task's layout first: call use_layout(task.observation_slices)")
        row = self._next_row()
        sensordata.take(self._gather, out=row)
        self._recorded(row, obs, policy)

    def _next_row(self) -> np.ndarray:
        if self._count == len(self._rows):
            self._rows = np.concatenate([self._rows, np.empty_like(self._rows)])
        self._count += 1
        return self._rows[self._count - 1]

    def _recorded(self, row: np.ndarray, obs: dict, policy: PlanPolicy) -> None:
        """After a row is written: where the pads took hold, at the move's first step."""
        self._policy = policy
        if self.took_hold is None and policy.times[0] <= row[0] < policy.hold_end:  # the phase is move or hold
            self.grasp_offset = self.in_hand(obs)
            self.took_hold = obs["tcp_in_object"].copy()

    def use_layout(self, slices: dict) -> None:
        """Where :meth:`record` finds each part of a row in ``sensordata``: ``slices`` are the task's
        observations' places (``ManipulationTask`` keeps them), the row's order is :meth:`after_step`'s."""
        def where(name):
            return np.arange(slices[name].start, slices[name].stop)

        self._gather = np.concatenate([where("time"), where("joint_torques"), where("joint_positions")[LEAN],
                                       where("ft_wrench"), where("tcp_pose")[3:], where("object_pose"),
                                       where("tcp_in_object")])
        if len(self._gather) != ROW_WIDTH:
            raise AssertionError(f"a recorded row has {ROW_WIDTH} numbers, the layout gives {len(self._gather)}")

    def _held(self, rows: np.ndarray, policy: PlanPolicy) -> dict:
        """Over the recorded steps of move and hold (the hand holds; during close the object rests on its
        support and the sensor sees the fingers): the peaks of hand force, torque, grasp wrench and in-hand
        slip, the force and tracking errors along the move, the in-hand pose at hold's first and last step."""
        out = {"force": 0.0, "predicted": 0.0, "torque": 0.0, "grasp_wrench": np.zeros(6), "slip": (0.0, 0.0),
               "force_rms": 0.0, "track": 0.0, "hold": None}
        if policy is None or self.took_hold is None:  # no step recorded in move or hold
            return out
        t = rows[:, 0]
        rows = rows[(t >= policy.times[0]) & (t < policy.hold_end)]
        t = rows[:, 0]
        planned = policy.planned_wrenches(t)[:, :3]
        _, _, force, torque, grasp_wrench = self.hand_wrenches(rows[:, _TCP_QUAT], rows[:, _FT])
        in_hand = rows[:, _IN_HAND]
        offsets = in_hand[:, :3] - self.took_hold[:3]
        out.update(force=_largest_norm(force), predicted=_largest_norm(planned), torque=_largest_norm(torque),
                   grasp_wrench=np.abs(grasp_wrench).max(axis=0),
                   slip=(_largest_norm(offsets), _largest_angle(in_hand, self.took_hold)))
        move = t < policy.move_end
        if move.any():
            error = force[move] - planned[move]
            out["force_rms"] = float(np.sqrt(np.einsum("ij,ij->", error, error) / move.sum()))
            steps = policy.move_states(t[move])[0] if len(policy.times) > 1 else np.zeros(move.sum(), dtype=int)
            out["track"] = _largest_norm(rows[move][:, _OBJECT][:, :3] - policy.path[steps, :3])
        if not move.all():
            out["hold"] = (in_hand[~move][0], in_hand[~move][-1])
        return out

    def report(self, final: dict, remove=(), torque_limits: str = "reported", grasp: str = "friction",
               grip_force: float = float("nan"), wall_time: float = 0.0) -> ReplayReport:
        """The report of a run whose last observation is ``final`` (the other arguments say how it ran)."""
        rows, policy = self._rows[: self._count], self._policy
        rest_error = self.goal_error(final)
        hold_error = rest_error
        after = np.flatnonzero(rows[:, 0] >= policy.hold_end) if policy is not None else ()
        if len(after):  # where the object was when hold ended
            hold_error = self.goal_error({"object_pose": rows[after[0], _OBJECT]})
        held = self._held(rows, policy)
        drift = (0.0, 0.0)
        if held["hold"] is not None:
            first, last = held["hold"]
            drift = float(np.linalg.norm(last[:3] - first[:3])), rotation_angle(first, last)
        peak_tau = np.abs(rows[:, _TORQUES]).max(axis=0, initial=0.0)
        return ReplayReport(
            scene_name=self.scene.name, variant=variant_name(remove), torque_limits_mode=torque_limits,
            grasp_model=grasp, grip_force=grip_force, peak_torque=peak_tau, torque_limits=self.limits.copy(),
            peak_torque_ratio=peak_tau / self.limits, peak_hand_force=held["force"],
            peak_hand_force_predicted=held["predicted"], payload_force=self.scene.robot.max_hand_force,
            hand_force_error_rms=held["force_rms"], peak_hand_torque=held["torque"], peak_grasp_wrench=held["grasp_wrench"],
            in_hand_slip=held["slip"][0], in_hand_rotation=held["slip"][1], grasp_offset=self.grasp_offset[0],
            grasp_offset_rotation=self.grasp_offset[1], hold_drift=drift[0],
            hold_drift_rotation=drift[1], release_distance=self.release_distance(final),
            max_tracking_error=held["track"], goal_position_error=hold_error[0], goal_rotation_error=hold_error[1],
            rest_position_error=rest_error[0], rest_rotation_error=rest_error[1],
            hand_force_after_release=float(np.linalg.norm(final["contact_forces"][0])),
            compliance_peak=np.abs(rows[:, _LEAN]).max(axis=0, initial=0.0), sim_time=float(final["time"][0]),
            wall_time=wall_time, log_path=None, goal_position_tolerance=self.scene.goal_tolerance.position,
            goal_rotation_tolerance=self.scene.goal_tolerance.rotation)


def _largest_angle(poses: np.ndarray, reference: np.ndarray) -> float:
    """The largest rotation angle from ``reference`` to the rows of ``poses`` (N, 7): found vectorised, its
    value :func:`rotation_angle`'s (the per-step number it once was)."""
    return rotation_angle(poses[int(np.argmax(quat_angles(poses[:, 3:], reference[3:])))], reference)


def _largest_norm(vectors: np.ndarray) -> float:
    """The largest Euclidean norm of the rows of ``vectors`` (N, 3), 0 for none."""
    return float(np.sqrt(np.einsum("ij,ij->i", vectors, vectors).max(initial=0.0)))


def variant_name(remove) -> str:
    return ("without " + ", ".join(remove)) if remove else "with everything"

