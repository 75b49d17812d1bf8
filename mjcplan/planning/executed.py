"""From a crust path to what is executed (docs/design.md §6): each pose lowered onto its support
(:func:`settle_path`), only supports that touch carrying load (:func:`touching`), and the hand wrench
recomputed with kinetic friction where the object slides (:func:`executed_hand_forces`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjcplan.contact.contacts import ContactSet
from mjcplan.planning.constraints import ObjectMotionValidity
from mjcplan.poses import largest_displacement, screw_path, screw_travel
from mjcplan.scene import Scene

SETTLE_GAP = 5e-4  # m: how far above its support a settled pose is left


def settle_path(scene: Scene, path: np.ndarray, infos: list, validity: ObjectMotionValidity, max_step: float = 0.01,
                max_turn: float = np.radians(2.0)):
    """Lower each pose of a crust path onto its support: translate it along the nearest contact's normal
    until that gap is ``SETTLE_GAP``, and keep the move only if the pose stays valid (contact, force,
    reach) and the step to each neighbour can be cut within the path's spacing bounds (:func:`densify`).

    Planning in the crust tolerates a gap of up to the thickness, which the real robot's compliance
    closes. The replay's arm is stiff, so an object planned to hover 1.5 cm above the table would really
    hover, and the hand would carry all of its weight. Executing the settled path puts it on its support."""
    settled, settled_infos, moved = [], [], []
    for pose, info in zip(path, infos):
        best, best_info = pose, info
        if len(info.contacts):
            k = int(np.argmin(info.contacts.distances))
            gap = info.contacts.distances[k]
            if gap > SETTLE_GAP:
                # First along the nearest contact's normal; if that is not valid, straight down, by
                # bisection on how far (the object drops under gravity until something holds it).
                for direction, tries in ((info.contacts.normals[k], 1), (np.array([0.0, 0.0, 1.0]), 8)):
                    shift = gap - SETTLE_GAP
                    for _ in range(tries):
                        candidate = pose.copy()
                        candidate[:3] -= shift * direction
                        ok, _, new_info = validity(candidate)
                        if ok:
                            best, best_info = candidate, new_info
                            break
                        shift *= 0.5
                    if best is not pose:
                        break
        settled.append(best)
        settled_infos.append(best_info)
        moved.append(best is not pose)

    # Where a settled step breaks the spacing bounds it is cut finer (densify); only where that is not possible
    # (a pose in between not valid) are the settled pose and its neighbour put back (the originals are spaced).
    cutter = StepCutter(validity, scene.object.com[None], max_step, max_turn)
    changed = True
    while changed:
        changed = False
        for i in range(len(settled) - 1):
            if cutter.cut(settled[i], settled[i + 1]) is None:
                for k in (i, i + 1):
                    if moved[k]:
                        settled[k], settled_infos[k], moved[k] = path[k], infos[k], False
                        changed = True
    return densify(np.array(settled), settled_infos, cutter)


class StepCutter:
    """The poses that cut one step finer, each checked, remembered per step: no one of ``points`` (object
    frame, (k, 3): the centre of mass for the path's spacing, the TCP for the base, docs/design.md §7-§8)
    moving more than ``max_step`` and the turn at most ``max_turn``."""

    def __init__(self, validity: ObjectMotionValidity, points: np.ndarray, max_step: float, max_turn: float):
        self.validity, self.points = validity, np.asarray(points, dtype=float)
        self.max_step, self.max_turn = max_step, max_turn
        self.known: dict = {}

    def cut(self, a: np.ndarray, b: np.ndarray) -> list | None:
        """The (pose, info) pairs strictly between ``a`` and ``b`` on the screw motion, evenly, that bring
        every step within the bounds (none when the step is within them already), or None when one of them
        is not valid."""
        from mjcplan.poses import rotation_angle

        key = (a.tobytes(), b.tobytes())
        if key not in self.known:
            angle, between = rotation_angle(a, b), []
            if largest_displacement(self.points, a, b) > self.max_step + 1e-12 or angle > self.max_turn + 1e-12:
                cuts = max(int(np.ceil(screw_travel(self.points, a, b) / self.max_step)), int(np.ceil(angle / self.max_turn)))
                for pose in screw_path(a, b, np.arange(1, cuts) / cuts):
                    ok, _, info = self.validity(pose)
                    if not ok:
                        between = None
                        break
                    between.append((pose, info))
            self.known[key] = between
        return self.known[key]


def densify(path: np.ndarray, infos: list, cutter: StepCutter, steps=None):
    """Cut each step ``path[k - 1] -> path[k]`` (for ``k`` in ``steps``, default all) finer where it is longer
    than ``cutter``'s bounds; the poses put in lie on the screw motion between the two, evenly, each checked.
    A step where one is not valid is kept as it was."""
    steps = range(1, len(path)) if steps is None else set(steps)
    poses, kept = [path[0]], [infos[0]]
    for k in range(1, len(path)):
        for pose, info in (cutter.cut(path[k - 1], path[k]) if k in steps else None) or ():
            poses.append(pose)
            kept.append(info)
        poses.append(path[k])
        kept.append(infos[k])
    return np.array(poses), kept


def follow_the_hand(scene: Scene, candidate, path: np.ndarray, infos: list, validity: ObjectMotionValidity, executed,
                    rounds: int = 3):
    """The robot motion along ``path`` (:func:`~mjcplan.robot.motion.optimise_robot_motion`), cut finer
    where the hand outruns the base, never failed for it (docs/design.md §8): where a step misses the hand
    pose with the base at its ``base_step``, the steps up to it over the 20 before, in which the TCP moves
    more than half the base's step, are cut to half of it (each new pose checked, the executed forces
    recomputed), and the motion is solved again, up to ``rounds`` times. Returns the trajectory, the path,
    its infos and its :class:`ExecutedForces` (the ones it was solved with)."""
    from mjcplan.robot.motion import optimise_robot_motion

    trajectory = optimise_robot_motion(scene, candidate, path, executed.hand_forces, executed.hand_torques)
    cutter = StepCutter(validity, validity.grasp_position[None], 0.5 * scene.robot.base_step, np.pi)
    for _ in range(rounds):
        if trajectory.success or trajectory.base_outrun is None:
            break
        finer, finer_infos = densify(path, infos, cutter, range(max(1, trajectory.base_outrun - 20), trajectory.base_outrun + 1))
        if len(finer) == len(path):
            break
        finer_executed = executed_hand_forces(finer, finer_infos, validity)
        if len(finer_executed.infeasible) > len(executed.infeasible):
            break
        path, infos, executed = finer, finer_infos, finer_executed
        trajectory = optimise_robot_motion(scene, candidate, path, executed.hand_forces, executed.hand_torques)
    return trajectory, path, infos, executed


SUPPORT_GAP = 2e-3  # m: after settling, a support farther than this touches nothing and carries no force


def touching(contacts: ContactSet, gap: float = SUPPORT_GAP) -> ContactSet:
    """The contacts within ``gap`` of the object: the supports that carry load in what is executed."""
    keep = contacts.distances <= gap
    if np.all(keep):
        return contacts
    return ContactSet(contacts.points[keep], contacts.normals[keep], contacts.distances[keep], contacts.geoms[keep])


@dataclass(frozen=True)
class ExecutedForces:
    """The hand wrench along a settled path, as it will be executed. ``infeasible`` lists the steps whose
    QP (kinetic where contacts slide, only the touching supports) has no solution within the payload and
    the grasp: nothing falls back to the static force."""

    hand_forces: np.ndarray  # (N, 3)
    hand_torques: np.ndarray  # (N, 3)
    infeasible: tuple  # step indices
    reasons: tuple  # one per infeasible step
    sliding: int  # steps with a sliding contact
    dropped_supports: int  # contacts beyond SUPPORT_GAP, over the whole path


def executed_hand_forces(path: np.ndarray, infos: list, validity: ObjectMotionValidity,
                         gap: float = SUPPORT_GAP) -> ExecutedForces:
    """Hand force and torque along ``path`` with what physics will have: only the supports within ``gap``
    carry load, and each step ``path[i] -> path[i + 1]`` is :meth:`ForceConstraint.step`'s (kinetic
    friction where contacts slide, the single-support margin); the last pose is at rest (static QP). A
    step that needs only the static QP on the pose's own contacts keeps the force its check found."""
    forces = np.zeros((len(path), 3))
    torques = np.zeros((len(path), 3))
    infeasible, reasons = [], []
    sliding = dropped = 0
    for i, (pose, info) in enumerate(zip(path, infos)):
        contacts = touching(info.contacts, gap)
        dropped += len(info.contacts) - len(contacts)
        result = None
        if i + 1 < len(path):
            result, reason, slides = validity.force.step(pose, path[i + 1], contacts, info.tcp)
            sliding += bool(slides)
        if result is None and contacts is info.contacts:
            # The pose's own static QP, solved when it was checked (same pose, contacts and TCP): reused.
            forces[i], torques[i] = info.hand_force, info.hand_torque
            continue
        if result is None:
            result, reason = validity.force.check(pose, contacts, info.tcp)
        if reason:
            infeasible.append(i)
            reasons.append(reason)
            forces[i], torques[i] = info.hand_force, info.hand_torque
        else:
            forces[i], torques[i] = result.hand_force, result.hand_torque
    return ExecutedForces(forces, torques, tuple(infeasible), tuple(reasons), sliding, dropped)

