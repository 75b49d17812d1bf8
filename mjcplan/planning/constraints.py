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
from mjcplan.contact.crust import COLLISION, CONTACT, PENETRATION_TOLERANCE, crust_model
from mjcplan.contact.grasp_wrench import GraspWrenchModel
from mjcplan.contact.statics import DEFAULT_FRICTION, LIMIT_GRASP, LIMIT_PAYLOAD, solve_hand_force
from mjcplan.errors import ParameterError
from mjcplan.outcomes import Rejection, RejectionKind
from mjcplan.scene import Scene

DYNAMIC = "dynamic"
SINGLE_SUPPORT_MARGIN = 0.1  # friction taken off where one contact carries the object alone
SETTLE_GAP = 5e-4  # m: how far above its nearest support a settled pose is left
SUPPORT_GAP = 2e-3  # m: a support farther than this from the settled pose touches nothing and carries no force
SETTLE_TRIES = 4  # back-offs of a settling move that would make another feature penetrate
LEAN_TRIES = 2  # the nearest non-touching contacts tried as a second support
LEAN_MIN_RATE = 0.3  # a second support is leant on only where a move keeping the first closes its gap this fast


def touching(contacts: ContactSet, gap: float = SUPPORT_GAP) -> ContactSet:
    """The contacts within ``gap`` of the object: the supports that carry load in what is executed."""
    keep = contacts.distances <= gap
    if np.all(keep):
        return contacts
    return ContactSet(contacts.points[keep], contacts.normals[keep], contacts.distances[keep], contacts.geoms[keep])


@dataclass(frozen=True, eq=False)
class NodeInfo:
    """What the planner learnt about a pose: stored with every node and every path pose."""

    tcp: np.ndarray
    thickness: float
    contacts: ContactSet
    hand_force: np.ndarray
    hand_torque: np.ndarray
    settled: np.ndarray | None = None  # the pose lowered onto its nearest support, which is executed (None: itself)


def executed_pose(pose: np.ndarray, info: NodeInfo) -> np.ndarray:
    """What is executed for a checked ``pose``: its settled pose (docs/design.md §6)."""
    return pose if info.settled is None else info.settled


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


_DOWN = np.array([0.0, 0.0, 1.0])  # a settling move is ``-shift * direction``: straight down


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

    def settle(self, pose: np.ndarray, state, thickness: float) -> tuple:
        """The pose a stiff arm executes for a crust pose: moved against its nearest contact's normal until
        that gap is ``SETTLE_GAP``, backed off where that would make another feature penetrate, else
        straight down (docs/design.md §6). Returns (settled pose, its crust state at ``thickness``)."""
        contacts = state.contacts
        k = int(np.argmin(contacts.distances))
        gap = float(contacts.distances[k])
        if gap <= SETTLE_GAP:
            return pose, state
        for direction in (contacts.normals[k], _DOWN):
            moved = self._move(pose, direction, gap - SETTLE_GAP, thickness)
            if moved is not None:
                return moved
        return pose, state

    def lean(self, pose: np.ndarray, state, thickness: float) -> tuple | None:
        """A settled pose moved onto a second support as well, for a balance that needs two (a plank on the
        floor and a table's edge): translated along the nearest non-touching contact's normal with the
        component along the touching support's normal removed, so that one stays where it is, by at most
        the thickness. Returns (pose, crust state) or None where no such move is possible."""
        contacts = state.contacts
        held = contacts.distances <= SUPPORT_GAP
        if not held.any() or held.all():
            return None
        normal = contacts.normals[int(np.argmin(np.where(held, contacts.distances, np.inf)))]
        free = np.where(held, np.inf, contacts.distances)
        for k in np.argsort(free)[: min(LEAN_TRIES, int((~held).sum()))]:
            direction = contacts.normals[k] - (contacts.normals[k] @ normal) * normal
            rate = float(np.linalg.norm(direction))
            shift = (float(contacts.distances[k]) - SETTLE_GAP) / max(rate, 1e-12)
            if rate >= LEAN_MIN_RATE and shift <= thickness:
                moved = self._move(pose, direction / rate, shift, thickness)
                if moved is not None:
                    return moved
        return None

    def _move(self, pose: np.ndarray, direction: np.ndarray, shift: float, thickness: float) -> tuple | None:
        """``pose`` translated by ``-shift * direction``, backed off (up to ``SETTLE_TRIES`` times) by the depth
        wherever that penetrates; (pose, crust state) or None."""
        for _ in range(SETTLE_TRIES):
            candidate = pose.copy()
            candidate[:3] -= shift * direction
            state = self.crust.classify_unchecked(candidate, thickness)
            if state.min_distance >= -PENETRATION_TOLERANCE:
                return candidate, state
            shift -= SETTLE_GAP - state.min_distance  # back off by the penetration, with the gap left
            if shift <= 0.0:
                return None
        return None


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
    times the grip force. The force is the settled pose's on the supports touching it (docs/design.md §6);
    ``settle=False`` is the paper's check, every crust contact of the pose itself a support
    (``friction="static"``)."""

    def __init__(self, scene: Scene, grasp_in_object: np.ndarray, thickness, mu: float = DEFAULT_FRICTION,
                 grasp_width: float | None = None, grasp_depth: float | None = None, settle: bool = True,
                 grip_margin: float = 1.0):
        self.grasp_position = np.asarray(grasp_in_object[:3], dtype=float)
        self.settle = settle  # False: the paper's check, the force on every crust contact of the pose itself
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
            a, b = executed_pose(poses[j], info), executed_pose(poses[j + 1], infos[j + 1])
            result, reason, sliding = self.force.step(a, b, touching(info.contacts), info.tcp)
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
        if not self.settle:
            result, reason = self.force.check(pose, state.contacts, tcp)
            if reason:
                return False, force_rejection(result, reason), None
            return True, None, NodeInfo(tcp, thickness, state.contacts, result.hand_force, result.hand_torque)
        # The force is the settled pose's, on the supports that touch it: what a stiff arm executes.
        settled, state = self.crust.settle(pose, state, thickness)
        if settled is not pose:
            tcp = tcp_position(settled, self.grasp_position)
        result, reason = self.force.check(settled, touching(state.contacts), tcp)
        leant = self.crust.lean(settled, state, thickness) if reason else None
        if leant is not None:  # one support is not enough: lean on a second the crust holds, if that balances
            lean_tcp = tcp_position(leant[0], self.grasp_position)
            lean_result, lean_reason = self.force.check(leant[0], touching(leant[1].contacts), lean_tcp)
            if not lean_reason:
                (settled, state), tcp, result, reason = leant, lean_tcp, lean_result, ""
        if reason:
            return False, force_rejection(result, reason), None
        return True, None, NodeInfo(tcp, thickness, state.contacts, result.hand_force, result.hand_torque, settled)
