"""What the planner returns (the paper's Fig. 2, the box after the loop): a :class:`ManipulationPlan`
(object path, grasp, hand forces, robot trajectory), one :class:`GraspAttempt` per grasp the loop tried,
and, when no grasp succeeded, a :class:`PlanFailure` that says where and why.

``to_dict()`` gives each as plain JSON-ready values (the CLI's ``--json`` output and the plan file's
header use it); :meth:`GraspAttempt.from_dict` reads one back.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from mjcplan.grasping.grasps import Grasp, GraspCandidate
from mjcplan.outcomes import PlanStage, RejectionKind, RRTStatus
from mjcplan.robot.motion import RobotTrajectory


@dataclass(frozen=True)
class GraspAttempt:
    """How one grasp's attempt ended: the ``stage`` it stopped at (the last stage it reached when it
    succeeded), the RRT's ``status``, the rejection ``kind`` that decided it (the start's or goal's, or a
    step's; ``None`` for a search that ran out or an attempt that succeeded), the readable ``reason`` (empty
    on success), the RRT's rejections by kind and its size and time. ``grasp`` is ``None`` for what ended the
    loop between grasps (the time limit, grasp filtering)."""

    grasp: int | None
    stage: PlanStage
    status: RRTStatus | None = None
    kind: RejectionKind | None = None
    reason: str = ""
    rejections: tuple = ()  # ((kind, count), ...), most common first
    iterations: int = 0
    nodes: int = 0
    time: float = 0.0  # s, the RRT's search and smoothing
    success: bool = False

    def to_dict(self) -> dict:
        return {"grasp": self.grasp, "stage": str(self.stage), "status": None if self.status is None else str(self.status),
                "kind": None if self.kind is None else str(self.kind), "reason": self.reason,
                "rejections": [[str(kind), int(n)] for kind, n in self.rejections], "iterations": int(self.iterations),
                "nodes": int(self.nodes), "time": float(self.time), "success": bool(self.success)}

    @classmethod
    def from_dict(cls, data: dict) -> "GraspAttempt":
        """The inverse of :meth:`to_dict`; also reads a version-2 plan file's per-grasp outcome."""
        def enum(kind, value):
            return None if value is None else kind(value)

        return cls(data.get("grasp"), PlanStage(data["stage"]), enum(RRTStatus, data.get("status")),
                   enum(RejectionKind, data.get("kind")), data.get("reason", ""),
                   tuple((_rejection_key(k), int(n)) for k, n in data.get("rejections", ())),
                   int(data.get("iterations") or 0), int(data.get("nodes") or 0), float(data.get("time") or 0.0),
                   bool(data.get("success", False)))


def _rejection_key(key: str):
    """A rejection counter's key read back: its kind where it names one (the RRT keys by kind)."""
    try:
        return RejectionKind(key)
    except ValueError:
        return key


@dataclass(frozen=True)
class PlanFailure:
    """Why a plan failed: where it stopped, how many grasps were tried, every rejection by kind over all
    of them (``causes``, most common first) and each grasp's :class:`GraspAttempt` (``per_grasp``, the
    plan's ``attempts``)."""

    stage: PlanStage
    grasps_tried: int
    causes: dict
    per_grasp: tuple[GraspAttempt, ...]
    detail: str = ""  # the reason of a failure before any grasp (filtering, time)

    def summary(self) -> str:
        """One line: the grasps tried and how they ended, what stopped the loop, the most common rejections."""
        tried = [a for a in self.per_grasp if a.grasp is not None]
        if not tried:
            return f"{self.stage}: {self.detail or (self.per_grasp[-1].reason if self.per_grasp else 'no grasp tried')}"
        # An RRT's end is its kind or status; a later stage ran after a successful RRT: it failed.
        ends = Counter(f"{a.stage}: {a.kind or (a.status if a.stage == PlanStage.OBJECT_MOTION else 'failed')}" for a in tried)
        line = f"{len(tried)} grasp(s) tried (" + ", ".join(f"{end} x{n}" for end, n in ends.most_common()) + ")"
        if self.per_grasp[-1].grasp is None:
            line += f", then {self.per_grasp[-1].stage}: {self.per_grasp[-1].reason[:60]}"
        top = list(self.causes.items())[:3]
        return line + ("; most rejected: " + ", ".join(f"{kind} x{n}" for kind, n in top) if top else "")

    def to_dict(self) -> dict:
        return {"stage": str(self.stage), "grasps_tried": self.grasps_tried,
                "causes": {str(k): int(n) for k, n in self.causes.items()}, "summary": self.summary()}


@dataclass
class ManipulationPlan:
    """The planner's output: object path, grasp, forces, robot trajectory. Rows of the arrays are the
    path's steps; a failed plan keeps none of a grasp's path, forces or trajectory."""

    success: bool
    reason: str
    scene_name: str
    thickness_mode: str  # "dynamic" or the fixed thickness in metres, as text
    sampler: str
    seed: int
    grasp: Grasp | None = None
    candidate: GraspCandidate | None = None  # the grasp's IK at start and goal, and its score
    object_path: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))  # (N, 7) poses
    hand_forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (N, 3) N, as executed
    hand_torques: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (N, 3) N m about the TCP
    static_hand_forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # the paper's static QP
    thicknesses: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (N,) m, the crust at each step
    contact_counts: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))  # (N,)
    robot_trajectory: RobotTrajectory | None = None  # once motion is optimised
    baseline_trajectory: RobotTrajectory | None = None  # sequential IK without the torque limit (the paper's comparison)
    stats: dict = field(default_factory=dict)
    attempts: tuple[GraspAttempt, ...] = ()  # one per grasp tried, in order (the successful one last)
    failure: PlanFailure | None = None

    def to_dict(self) -> dict:
        """The plan's summary as JSON-ready values (no arrays but the grasp's pose and the peak ratios)."""
        out = {"success": self.success, "reason": self.reason, "scene": self.scene_name, "thickness": self.thickness_mode,
               "sampler": self.sampler, "seed": self.seed,
               "planning_time": self.stats.get("time_total"), "rrt_time": self.stats.get("time_rrt"),
               "grasp": None if self.grasp is None else {"index": self.grasp.index, "tcp_in_object": self.grasp.tcp_in_object.tolist()},
               "path_steps": len(self.object_path), "grasps_tried": self.stats.get("grasps_tried"),
               "grip_margin": self.stats.get("grip_margin", 1.0)}
        if "margin_search" in self.stats:  # asked for a margin, planned at the full grip: why
            out["margin_search"] = self.stats["margin_search"]
        if self.failure is not None:  # the structured breakdown: where it stopped, rejections by kind
            out["failure"] = self.failure.to_dict()
        if self.robot_trajectory is not None:
            out["predicted_peak_torque_ratio"] = self.robot_trajectory.peak_torque_ratio.round(4).tolist()
        if self.baseline_trajectory is not None and len(self.baseline_trajectory.qpos):
            out["sequential_ik_peak_torque_ratio"] = self.baseline_trajectory.peak_torque_ratio.round(4).tolist()
        return out
