"""The validity check of the object-motion RRT, composed of small constraints (paper Sec. IV.B).

For an object pose and a grasp, the TCP is ``pose ∘ grasp``. In order, cheapest first:

- :class:`ReachConstraint`: the TCP is within the arm's reach from the shoulder, with the base where
  :func:`~mjcplan.compliance.base_position_for_tcp` puts it;
- :class:`CrustConstraint`: the object is in ``contact`` for the crust thickness, fixed or, in the
  dynamic mode, the base compliance's at that TCP (zero out of reach);
- :class:`ForceConstraint`: the force QP finds a hand force within the payload (with the planning hand
  torque bound of :mod:`mjcplan.statics`).

:class:`ObjectMotionValidity` runs them and returns ``(ok, reason, NodeInfo)`` as the RRT expects.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .compliance import base_position_for_tcp, dynamic_thickness, shoulder_position, tcp_displacement
from .contacts import ContactSet
from .crust import COLLISION, CONTACT, crust_model
from .scene import Scene
from .statics import DEFAULT_FRICTION, PLANNING_HAND_TORQUE, solve_hand_force

DYNAMIC = "dynamic"


@dataclass(frozen=True, eq=False)
class NodeInfo:
    """What the planner learnt about a pose: stored with every node and every path pose."""

    tcp: np.ndarray
    thickness: float
    contacts: ContactSet
    hand_force: np.ndarray
    hand_torque: np.ndarray


def tcp_position(pose: np.ndarray, grasp_position: np.ndarray) -> np.ndarray:
    """World TCP position for the object at ``pose`` (MuJoCo's C rotation: this runs per check)."""
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, grasp_position, pose[3:7])
    return out + pose[:3]


class ReachConstraint:
    """The TCP within ``tcp_reach`` of the shoulder."""

    def __init__(self, scene: Scene):
        self.scene = scene

    def check(self, tcp: np.ndarray) -> tuple[str, float]:
        """(reason or "", the base position used)."""
        base_x = base_position_for_tcp(self.scene, tcp)
        distance = np.linalg.norm(tcp - shoulder_position(self.scene, base_x))
        if distance > self.scene.robot.tcp_reach:
            return f"TCP out of reach ({distance:.2f} m from the shoulder > {self.scene.robot.tcp_reach:.2f} m)", base_x
        return "", base_x


class CrustConstraint:
    """The object in the crust: M_e overlaps the environment, M_o does not."""

    def __init__(self, scene: Scene, thickness):
        self.scene = scene
        self.crust = crust_model(scene)
        self.thickness = thickness

    def thickness_at(self, tcp: np.ndarray) -> float:
        return dynamic_thickness(self.scene, tcp) if self.thickness == DYNAMIC else float(self.thickness)

    def thickness_in_reach(self, tcp: np.ndarray, base_x: float) -> float:
        """:meth:`thickness_at` for a TCP already known to be in reach from ``base_x``."""
        if self.thickness != DYNAMIC:
            return float(self.thickness)
        return float(np.linalg.norm(tcp_displacement(self.scene, tcp, base_x)))

    def check(self, pose: np.ndarray, thickness: float):
        state = self.crust.classify_unchecked(pose, thickness)
        if state.status == CONTACT:
            return state, ""
        if state.status == COLLISION:
            return state, f"in collision ({-state.min_distance * 1000:.1f} mm deep)"
        gap = "nothing within the crust" if not np.isfinite(state.min_distance) else f"{state.min_distance * 1000:.1f} mm away"
        return state, f"not in contact ({gap}, crust {thickness * 1000:.1f} mm)"


class ForceConstraint:
    """The least hand force that balances the object is within the payload."""

    def __init__(self, scene: Scene, mu: float = DEFAULT_FRICTION, hand_torque_limit: float | None = PLANNING_HAND_TORQUE):
        self.scene = scene
        self.mu = mu
        self.hand_torque_limit = hand_torque_limit
        self.com_local = scene.object.com

    def check(self, pose: np.ndarray, contacts: ContactSet, tcp: np.ndarray):
        com = tcp_position(pose, self.com_local)
        result = solve_hand_force(self.scene.object.mass, com, contacts, tcp, self.scene.robot.max_hand_force,
                                  mu=self.mu, hand_torque_limit=self.hand_torque_limit)
        return result, ("" if result.feasible else f"force: {result.reason}")


class ObjectMotionValidity:
    """Reach, crust contact and force for one grasp: the RRT's validity callable."""

    def __init__(self, scene: Scene, grasp_in_object: np.ndarray, thickness, mu: float = DEFAULT_FRICTION,
                 hand_torque_limit: float | None = PLANNING_HAND_TORQUE):
        self.grasp_position = np.asarray(grasp_in_object[:3], dtype=float)
        self.reach = ReachConstraint(scene)
        self.crust = CrustConstraint(scene, thickness)
        self.force = ForceConstraint(scene, mu, hand_torque_limit)

    def __call__(self, pose: np.ndarray):
        tcp = tcp_position(pose, self.grasp_position)
        reason, base_x = self.reach.check(tcp)
        if reason:
            return False, reason, None
        thickness = self.crust.thickness_in_reach(tcp, base_x)
        if thickness <= 0.0:
            return False, "TCP out of reach (zero crust thickness)", None
        state, reason = self.crust.check(pose, thickness)
        if reason:
            return False, reason, None
        result, reason = self.force.check(pose, state.contacts, tcp)
        if reason:
            return False, reason, None
        return True, "", NodeInfo(tcp, thickness, state.contacts, result.hand_force, result.hand_torque)
