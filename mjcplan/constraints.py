"""The validity check of the object-motion RRT, composed of small constraints (paper Sec. IV.B).

For an object pose and a grasp, the TCP is ``pose ∘ grasp``. In order, cheapest first:

- :class:`ReachConstraint`: the TCP is within the arm's reach from the shoulder, with the base where
  :func:`~mjcplan.compliance.base_position_for_tcp` puts it;
- :class:`CrustConstraint`: the object is in ``contact`` for the crust thickness, fixed or, in the
  dynamic mode, the base compliance's at that TCP (zero out of reach);
- :class:`ForceConstraint`: the force QP finds a hand force within the payload and, given the grasp's
  width, a hand wrench the two pads can transmit (:class:`~mjcplan.statics.GraspWrenchModel`; the TCP's
  rotation is ``pose ∘ grasp``'s); without a width the hand is the paper's point force.

:class:`ObjectMotionValidity` runs them and returns ``(ok, reason, NodeInfo)`` as the RRT expects.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .compliance import base_position_for_tcp, dynamic_thickness, shoulder_position, tcp_displacement
from .contacts import ContactSet
from .crust import COLLISION, CONTACT, crust_model
from .errors import ParameterError
from .scene import Scene
from .statics import DEFAULT_FRICTION, GraspWrenchModel, solve_hand_force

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


def tcp_rotation(pose: np.ndarray, grasp_quat: np.ndarray) -> np.ndarray:
    """World ← TCP rotation matrix (3, 3) for the object at ``pose``: ``pose ∘ grasp``, in MuJoCo's C."""
    quat = np.empty(4)
    mujoco.mju_mulQuat(quat, pose[3:7], grasp_quat)
    matrix = np.empty(9)
    mujoco.mju_quat2Mat(matrix, quat)
    return matrix.reshape(3, 3)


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
    """The least hand force that balances the object is within the payload, and the grip transmits it.

    ``grasp_in_object`` (7,) is the TCP in the object frame; with ``grasp_width`` (and ``grasp_depth``,
    the material's reach behind the TCP) the hand's wrench is the scene's gripper's
    (:class:`~mjcplan.statics.GraspWrenchModel`), otherwise a point force at the TCP."""

    def __init__(self, scene: Scene, mu: float = DEFAULT_FRICTION, *, grasp_in_object: np.ndarray | None = None,
                 grasp_width: float | None = None, grasp_depth: float | None = None):
        self.scene = scene
        self.mu = mu
        self.com_local = scene.object.com
        self.grasp = None
        if grasp_width is not None:
            if grasp_in_object is None:
                raise ParameterError("a grasp width needs grasp_in_object, the TCP pose in the object frame")
            self.grasp_quat = np.asarray(grasp_in_object[3:7], dtype=float)
            self.grasp = GraspWrenchModel.from_scene(scene, grasp_width, grasp_depth)

    def check(self, pose: np.ndarray, contacts: ContactSet, tcp: np.ndarray):
        com = tcp_position(pose, self.com_local)
        rot = None if self.grasp is None else tcp_rotation(pose, self.grasp_quat)
        result = solve_hand_force(self.scene.object.mass, com, contacts, tcp, self.scene.robot.max_hand_force,
                                  mu=self.mu, grasp=self.grasp, tcp_rotation=rot)
        return result, ("" if result.feasible else f"force: {result.reason}")


class ObjectMotionValidity:
    """Reach, crust contact and force for one grasp: the RRT's validity callable. Pass the grasp's
    ``grasp_width`` (and ``grasp_depth``) to limit the hand to what the grip transmits."""

    def __init__(self, scene: Scene, grasp_in_object: np.ndarray, thickness, mu: float = DEFAULT_FRICTION,
                 grasp_width: float | None = None, grasp_depth: float | None = None):
        self.grasp_position = np.asarray(grasp_in_object[:3], dtype=float)
        self.reach = ReachConstraint(scene)
        self.crust = CrustConstraint(scene, thickness)
        self.force = ForceConstraint(scene, mu, grasp_in_object=grasp_in_object, grasp_width=grasp_width,
                                     grasp_depth=grasp_depth)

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
