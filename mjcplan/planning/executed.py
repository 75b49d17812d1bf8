"""From a crust path to what is executed (docs/design.md §6): each pose lowered onto its support
(:func:`settle_path`), only supports that touch carrying load (:func:`touching`), and the hand wrench
recomputed with kinetic friction where the object slides (:func:`executed_hand_forces`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjcplan.contact.contacts import ContactSet
from mjcplan.planning.constraints import ObjectMotionValidity
from mjcplan.planning.space import object_points
from mjcplan.poses import largest_displacement, screw_path, screw_travel
from mjcplan.scene import Scene

SETTLE_GAP = 5e-4  # m: how far above its support a settled pose is left


def settle_path(scene: Scene, path: np.ndarray, infos: list, validity: ObjectMotionValidity, max_step: float = 0.01,
                max_turn: float = np.radians(2.0)):
    """Lower each pose of a crust path onto its support: translate it along the nearest contact's normal
    until that gap is ``SETTLE_GAP``, and keep the move only if the pose stays valid (contact, force,
    reach) and the path's spacing bounds still hold.

    Planning in the crust tolerates a gap of up to the thickness, which the real robot's compliance
    closes. The replay's arm is stiff, so an object planned to hover 1.5 cm above the table would really
    hover, and the hand would carry all of its weight. Executing the settled path puts it on its support."""
    from mjcplan.poses import rotation_angle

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

    points = object_points(scene, validity.grasp_position)  # the spacing is the object's, not its frame's

    def spaced(a, b):
        return largest_displacement(points, a, b) <= max_step + 1e-12 and rotation_angle(a, b) <= max_turn + 1e-12

    # Where a settled pose and its neighbour break the spacing, put both back (the originals are spaced).
    changed = True
    while changed:
        changed = False
        for i in range(len(settled) - 1):
            if not spaced(settled[i], settled[i + 1]):
                for k in (i, i + 1):
                    if moved[k]:
                        settled[k], settled_infos[k], moved[k] = path[k], infos[k], False
                        changed = True
    return densify(scene, np.array(settled), settled_infos, validity, max_step, max_turn)


def densify(scene: Scene, path: np.ndarray, infos: list, validity: ObjectMotionValidity, max_step: float = 0.01,
            max_turn: float = np.radians(2.0)):
    """Cut each step of ``path`` finer where it is longer than the robot can follow (docs/design.md §8): a
    point of the object (:func:`~mjcplan.planning.space.object_points`, the TCP included) moving more than
    ``max_step``, the TCP more than the base's ``base_step`` (the base moves at most that per step; where
    the arm is stretched it must follow the hand), or a turn over ``max_turn``. The poses put in lie on the
    screw motion between the two, evenly, each checked by ``validity``; a step where one is not valid is
    kept as it was (the robot motion then says which of its limits the step breaks)."""
    from mjcplan.poses import rotation_angle

    points = object_points(scene, validity.grasp_position)
    tcp = points[-1:]
    base_step = min(max_step, scene.robot.base_step)
    poses, kept = [path[0]], [infos[0]]
    for k in range(1, len(path)):
        a, b = path[k - 1], path[k]
        angle = rotation_angle(a, b)
        if (largest_displacement(points, a, b) > max_step + 1e-12 or largest_displacement(tcp, a, b) > base_step + 1e-12
                or angle > max_turn + 1e-12):
            cuts = max(int(np.ceil(screw_travel(points, a, b) / max_step)), int(np.ceil(screw_travel(tcp, a, b) / base_step)),
                       int(np.ceil(angle / max_turn)))
            between = screw_path(a, b, np.arange(1, cuts) / cuts)
            checks = [validity(pose) for pose in between]
            if all(ok for ok, _, _ in checks):
                poses.extend(between)
                kept.extend(info for _, _, info in checks)
        poses.append(b)
        kept.append(infos[k])
    return np.array(poses), kept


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

