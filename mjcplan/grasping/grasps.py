"""The grasping stage's results: a grasp in the object frame, its check at a pose, a candidate
(feasible at start and goal, with its score) and the filter's report; the rejection causes."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from mjcplan.poses import compose, rotation

FEASIBLE, COLLIDED, UNREACHABLE, INFEASIBLE_WIDTH = "feasible", "collided", "unreachable", "infeasible width"
# PoseCheck.cause: why a grasp was rejected at a pose, one value per test of check_grasp (in its order).
TOO_WIDE, GRIPPER_COLLISION, OUT_OF_REACH, IK_FAILED, ROBOT_COLLISION = (
    "too wide", "gripper collision", "out of reach", "ik failed", "robot collision")
REJECTION_CAUSES = (TOO_WIDE, GRIPPER_COLLISION, OUT_OF_REACH, IK_FAILED, ROBOT_COLLISION)


class GraspFilteringTimeout(Exception):
    """The deadline given to :func:`filter_grasps` (the planner's ``max_time``) passed before it finished;
    the message says how far it got. The planner turns it into a failed plan with that reason."""


def check_deadline(deadline: float | None, stage: str) -> None:
    if deadline is not None and time.perf_counter() > deadline:
        raise GraspFilteringTimeout(f"time limit reached during grasp {stage}: raise max_time (--max-time); a scene's "
                                    "first grasp filtering takes longest, later plans of the same scene reuse it")


@dataclass(frozen=True, eq=False)
class Grasp:
    """A TCP pose in the object frame, closing on ``width`` of material ``depth`` in from its edge."""

    tcp_in_object: np.ndarray  # (7,) pose
    width: float
    depth: float
    index: int

    @property
    def closing_axis(self) -> np.ndarray:
        return rotation(self.tcp_in_object).apply([0.0, 1.0, 0.0])

    @property
    def approach(self) -> np.ndarray:
        return rotation(self.tcp_in_object).apply([0.0, 0.0, 1.0])

    def tcp_pose(self, object_pose: np.ndarray) -> np.ndarray:
        """The TCP pose in the world for the object at ``object_pose``."""
        return compose(object_pose, self.tcp_in_object)

    def tcp_position(self, object_pose: np.ndarray) -> np.ndarray:
        """``tcp_pose(object_pose)[:3]``, the same arithmetic (the object's quaternion applied to the grasp's
        position, as mink's SE3 product does), without building the transforms."""
        position = np.empty(3)
        mujoco.mju_rotVecQuat(position, np.asarray(self.tcp_in_object[:3], dtype=float), np.asarray(object_pose[3:7], dtype=float))
        return position + object_pose[:3]


@dataclass(frozen=True, eq=False)
class GraspSet:
    grasps: list
    infeasible_width: int  # antipodal pairs rejected because they do not fit the gripper
    parameters: dict


@dataclass(frozen=True, eq=False)
class PoseCheck:
    """Feasibility of one grasp at one object pose."""

    status: str  # feasible | collided | unreachable | infeasible width
    detail: str
    q: np.ndarray | None = None  # ArmModel configuration (base_x, joint1..7)
    position_error: float = np.inf
    rotation_error: float = np.inf
    cause: str = ""  # one of REJECTION_CAUSES when rejected, "" when feasible
    geoms: tuple = ()  # what the gripper or the robot cuts: environment geom names ("object" for the object)
    miss: float = np.nan  # m by which it missed: gripper penetration, TCP beyond the reach, IK's position error


@dataclass(frozen=True, eq=False)
class GraspCandidate:
    """A grasp feasible at start and goal, with its IK solutions and score."""

    grasp: Grasp
    start: PoseCheck
    goal: PoseCheck
    start_hand_force: float
    goal_hand_force: float
    score: float


@dataclass(frozen=True, eq=False)
class GraspReport:
    candidates: list  # GraspCandidate, best first
    rejected: list = field(default_factory=list)  # (Grasp, "start"|"goal", PoseCheck)
    infeasible_width: int = 0

