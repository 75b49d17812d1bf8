"""The validity check of the object-motion RRT, composed of small constraints (paper Sec. IV.B).

For an object pose and a grasp, the TCP is ``pose ∘ grasp``. In order, cheapest first:

- :class:`ReachConstraint`: the TCP is within the arm's reach from the shoulder, with the base where
  :func:`~mjcplan.contact.compliance.base_position_for_tcp` puts it;
- :class:`CrustConstraint`: the object is in ``contact`` for the crust thickness, fixed or, in the
  dynamic mode, the base compliance's at that TCP (zero out of reach);
- :class:`ForceConstraint`: the force QP finds a hand force within the payload and, given the grasp's
  width, a hand wrench the two pads can transmit (:class:`~mjcplan.contact.grasp_wrench.GraspWrenchModel`; the TCP's
  rotation is ``pose ∘ grasp``'s); without a width the hand is the paper's point force.

:class:`ObjectMotionValidity` runs them and returns ``(ok, rejection, NodeInfo)`` as the RRT expects: a
failed check gives a :class:`~mjcplan.outcomes.Rejection` whose ``kind`` says which constraint failed
(``REACH``, ``NO_CONTACT``, ``PENETRATING``, ``PAYLOAD``, ``GRASP_LIMIT``, ``FORCE``; ``KINETIC`` for an
edge's step), ``None`` when the pose is valid.

**Motion** (:meth:`ObjectMotionValidity.motion`, the RRT's edge hook): the pose checks above are the
paper's static QP, in which a support's force may lie anywhere in its cone. Along an edge the object
moves, and a contact whose material point slides (more than :data:`~mjcplan.contact.contacts.SLIP_PER_STEP` along the surface
between two consecutive poses, in the order the robot executes them) has kinetic friction: one force
``λ (n − μ ŝ)`` against the slip ŝ (:mod:`mjcplan.contact.statics`). An edge is valid only if every step's
kinetic QP is feasible within the payload and the grasp: nothing falls back to the static force. Where a
single contact carries the object alone (a corner on an edge), that step is checked with friction
``μ − SINGLE_SUPPORT_MARGIN``: such a balance lives on the edge of its cone and a little less friction in
physics would tip it. Counts of what was checked are in :attr:`ObjectMotionValidity.motion_stats`.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import mujoco
import numpy as np

from mjcplan.contact.compliance import base_position_for_tcp, dynamic_thickness, shoulder_position, tcp_displacement
from mjcplan.contact.contacts import ContactSet, slip_directions
from mjcplan.contact.crust import COLLISION, CONTACT, crust_model
from mjcplan.contact.grasp_wrench import GraspWrenchModel
from mjcplan.contact.statics import DEFAULT_FRICTION, LIMIT_GRASP, LIMIT_PAYLOAD, solve_hand_force
from mjcplan.errors import ParameterError
from mjcplan.outcomes import Rejection, RejectionKind
from mjcplan.scene import Scene

DYNAMIC = "dynamic"
SINGLE_SUPPORT_MARGIN = 0.1  # friction taken off where one contact carries the object alone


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

    def check(self, tcp: np.ndarray) -> tuple[Rejection | None, float]:
        """(the rejection or None, the base position used)."""
        base_x = base_position_for_tcp(self.scene, tcp)
        distance = float(np.linalg.norm(tcp - shoulder_position(self.scene, base_x)))
        if distance > self.scene.robot.tcp_reach:
            return Rejection(RejectionKind.REACH, f"TCP out of reach ({distance:.2f} m from the shoulder > "
                             f"{self.scene.robot.tcp_reach:.2f} m)", distance), base_x
        return None, base_x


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

    def check(self, pose: np.ndarray, thickness: float) -> tuple:
        """(the crust state, the rejection or None); a rejection's value is the depth (``PENETRATING``) or
        the gap (``NO_CONTACT``, inf when nothing is within the crust), in m."""
        state = self.crust.classify_unchecked(pose, thickness)
        if state.status == CONTACT:
            return state, None
        if state.status == COLLISION:
            depth = -state.min_distance
            return state, Rejection(RejectionKind.PENETRATING, f"in collision ({depth * 1000:.1f} mm deep)", depth)
        gap = "nothing within the crust" if not np.isfinite(state.min_distance) else f"{state.min_distance * 1000:.1f} mm away"
        return state, Rejection(RejectionKind.NO_CONTACT, f"not in contact ({gap}, crust {thickness * 1000:.1f} mm)",
                                state.min_distance)


class ForceConstraint:
    """The least hand force that balances the object is within the payload, and the grip transmits it.

    ``grasp_in_object`` (7,) is the TCP in the object frame; with ``grasp_width`` (and ``grasp_depth``,
    the material's reach behind the TCP) the hand's wrench is the scene's gripper's
    (:class:`~mjcplan.contact.grasp_wrench.GraspWrenchModel`), otherwise a point force at the TCP."""

    def __init__(self, scene: Scene, mu: float = DEFAULT_FRICTION, *, grasp_in_object: np.ndarray | None = None,
                 grasp_width: float | None = None, grasp_depth: float | None = None, grip_margin: float = 1.0):
        self.scene = scene
        self.mu = mu
        self.com_local = scene.object.com
        self.grasp = None
        if grasp_width is not None:
            if grasp_in_object is None:
                raise ParameterError("a grasp width needs grasp_in_object, the TCP pose in the object frame")
            self.grasp_quat = np.asarray(grasp_in_object[3:7], dtype=float)
            self.grasp = GraspWrenchModel.from_scene(scene, grasp_width, grasp_depth, grasp_in_object=grasp_in_object)
            self.grasp = self.grasp.at_margin(grip_margin)

    def check(self, pose: np.ndarray, contacts: ContactSet, tcp: np.ndarray, sliding_directions=None,
              mu: float | None = None):
        """(the QP's result, reason or ""); ``sliding_directions`` (n, 3) gives the sliding contacts
        kinetic friction, ``mu`` overrides the friction coefficient."""
        com = tcp_position(pose, self.com_local)
        rot = None if self.grasp is None else tcp_rotation(pose, self.grasp_quat)
        result = solve_hand_force(self.scene.object.mass, com, contacts, tcp, self.scene.robot.max_hand_force,
                                  mu=self.mu if mu is None else mu, grasp=self.grasp, tcp_rotation=rot,
                                  sliding_directions=sliding_directions)
        return result, ("" if result.feasible else f"force: {result.reason}")

    def step(self, pose: np.ndarray, next_pose: np.ndarray, contacts: ContactSet, tcp: np.ndarray):
        """The force QP for the step ``pose`` -> ``next_pose``: kinetic friction at the contacts that
        slide, ``μ − SINGLE_SUPPORT_MARGIN`` where one contact carries the object alone. Returns (result
        or None when the step needs nothing beyond the static check, reason or "", sliding)."""
        directions = slip_directions(pose, next_pose, contacts)
        single = len(contacts) == 1
        if directions is None and not single:
            return None, "", False
        mu = max(0.0, self.mu - SINGLE_SUPPORT_MARGIN) if single else self.mu
        result, reason = self.check(pose, contacts, tcp, sliding_directions=directions, mu=mu)
        if reason:
            what = "kinetic friction" if directions is not None else f"one support at mu {mu:g}"
            reason = f"{what}: {result.reason}"
        return result, reason, directions is not None


def force_rejection(result, reason: str, kind: RejectionKind | None = None) -> Rejection:
    """A failed force QP's :class:`Rejection`: ``PAYLOAD`` over the payload, ``GRASP_LIMIT`` beyond what the
    pads transmit, ``FORCE`` without any balance (unless ``kind`` says, e.g. ``KINETIC``); the value is the
    hand force (N) where the QP found one."""
    if kind is None:
        kind = {LIMIT_GRASP: RejectionKind.GRASP_LIMIT, LIMIT_PAYLOAD: RejectionKind.PAYLOAD}.get(result.limit, RejectionKind.FORCE)
    value = float(result.hand_force_norm) if np.isfinite(result.hand_force_norm) else None
    return Rejection(kind, reason, value)


class ObjectMotionValidity:
    """Reach, crust contact and force for one grasp: the RRT's validity callable. Pass the grasp's
    ``grasp_width`` (and ``grasp_depth``) to limit the hand to what the grip transmits, at ``grip_margin``
    times the grip force."""

    def __init__(self, scene: Scene, grasp_in_object: np.ndarray, thickness, mu: float = DEFAULT_FRICTION,
                 grasp_width: float | None = None, grasp_depth: float | None = None, grip_margin: float = 1.0):
        self.grasp_position = np.asarray(grasp_in_object[:3], dtype=float)
        self.reach = ReachConstraint(scene)
        self.crust = CrustConstraint(scene, thickness)
        self.force = ForceConstraint(scene, mu, grasp_in_object=grasp_in_object, grasp_width=grasp_width,
                                     grasp_depth=grasp_depth, grip_margin=grip_margin)
        self.motion_stats: Counter = Counter()

    def motion(self, poses: list, infos: list):
        """The RRT's edge hook: ``poses`` in the order they are executed, each already valid with its
        ``infos``; every step ``poses[j] -> poses[j + 1]`` must pass :meth:`ForceConstraint.step`.
        Returns (ok, a ``KINETIC`` rejection or None)."""
        stats = self.motion_stats
        for j in range(len(poses) - 1):
            info = infos[j]
            result, reason, sliding = self.force.step(poses[j], poses[j + 1], info.contacts, info.tcp)
            stats["steps"] += 1
            if result is None:
                continue
            stats["sliding" if sliding else "single_support"] += 1
            if reason:
                stats["rejected"] += 1
                return False, force_rejection(result, reason, RejectionKind.KINETIC)
        return True, None

    def __call__(self, pose: np.ndarray):
        tcp = tcp_position(pose, self.grasp_position)
        rejection, base_x = self.reach.check(tcp)
        if rejection is not None:
            return False, rejection, None
        thickness = self.crust.thickness_in_reach(tcp, base_x)
        if thickness <= 0.0:
            return False, Rejection(RejectionKind.REACH, "TCP out of reach (zero crust thickness)", 0.0), None
        state, rejection = self.crust.check(pose, thickness)
        if rejection is not None:
            return False, rejection, None
        result, reason = self.force.check(pose, state.contacts, tcp)
        if reason:
            return False, force_rejection(result, reason), None
        return True, None, NodeInfo(tcp, thickness, state.contacts, result.hand_force, result.hand_torque)
