"""The kinds of outcome every stage reports, as enums a caller can branch on (never a message's text).

- :class:`CrustStatus`: a pose's crust class (``free`` | ``contact`` | ``collision``);
- :class:`RejectionKind` and :class:`Rejection`: why a pose or an edge fails the object-motion checks;
- :class:`RRTStatus`: how an RRT run ended;
- :class:`PlanStage`: where in the loop of Fig. 2 a grasp (or the whole plan) stopped.

The string enums compare equal to their values (``CrustStatus.CONTACT == "contact"``) and print as them,
so the strings of the public API (``state.status == "contact"``) keep working. Nothing here imports the
rest of mjcplan.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class CrustStatus(StrEnum):
    FREE = "free"
    CONTACT = "contact"
    COLLISION = "collision"


class RejectionKind(StrEnum):
    """Why an object pose (or an edge between two) is not valid for a grasp."""

    REACH = "reach"  # the TCP out of the arm's reach (or zero crust thickness there)
    NO_CONTACT = "no contact"  # nothing within the crust
    PENETRATING = "penetrating"  # the object model cuts the environment
    PAYLOAD = "payload"  # the least hand force exceeds the payload
    GRASP_LIMIT = "grasp limit"  # the two pads cannot transmit the wrench the balance needs
    FORCE = "force"  # no balance at all (no equilibrium with a point force, or the solver failed)
    KINETIC = "kinetic friction"  # a step of an edge whose sliding contacts have no kinetic balance
    PROJECTION = "projection"  # the sampler found no crust pose near the sample


@dataclass(frozen=True)
class Rejection:
    """One rejection: its ``kind``, the readable ``detail`` (what ``str()`` gives) and the number the
    detail quotes, in SI units (``value``: the gap or depth in m, the distance from the shoulder in m, the
    hand force in N), ``None`` where there is none."""

    kind: RejectionKind
    detail: str
    value: float | None = None

    def __str__(self) -> str:
        return self.detail

    def __contains__(self, text: str) -> bool:
        """``"reach" in rejection`` searches the detail, as it did when reasons were strings."""
        return text in self.detail


class RRTStatus(StrEnum):
    SUCCESS = "success"
    START_INVALID = "start invalid"
    GOAL_INVALID = "goal invalid"
    ITERATION_LIMIT = "iteration limit"
    TIME_LIMIT = "time limit"


class PlanStage(StrEnum):
    """Where a grasp's attempt (or a plan) stopped."""

    GRASPS = "grasp filtering"  # no candidate, or the time ran out while filtering
    OBJECT_MOTION = "object motion"  # the RRT
    EXECUTED_FORCES = "executed forces"  # the settled path has steps without a kinetic balance
    ROBOT_MOTION = "robot motion"  # the torque-limited differential IK
    TIME = "time"  # the time limit before this grasp was tried
    DONE = "done"


def times_limit(ratio: float) -> str:
    """A peak over its limit as a multiple of it: two decimals, three where two would round to 1.00 (50.08 of
    50 N m reads 1.002x, not an over-limit 1.00x)."""
    return f"{ratio:.3f}x" if f"{ratio:.2f}" == "1.00" else f"{ratio:.2f}x"
