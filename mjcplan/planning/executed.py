"""From a crust path to what is executed (docs/design.md §6): each pose lowered onto its support
(:func:`settle_path`), only supports that touch carrying load (:func:`touching`), and the hand wrench
recomputed with kinetic friction where the object slides (:func:`executed_hand_forces`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjcplan.planning.constraints import SETTLE_GAP, SUPPORT_GAP, ObjectMotionValidity, executed_pose, touching
from mjcplan.poses import largest_displacement, screw_path, screw_travel
from mjcplan.scene import Scene

__all__ = ["SETTLE_GAP", "SUPPORT_GAP", "ExecutedForces", "executed_failure", "executed_hand_forces", "settle_path",
           "touching"]

SETTLE_DEPTH = 3  # halvings of a step whose settled ends are farther apart than the path spacing


def settle_path(scene: Scene, path: np.ndarray, infos: list, validity: ObjectMotionValidity, max_step: float = 0.01,
                max_turn: float = np.radians(2.0)):
    """The executed path of a crust path: each pose replaced by its settled pose (the validity check lowered
    it onto its nearest support to ``SETTLE_GAP`` and balanced it on the supports that touch there,
    :meth:`~mjcplan.planning.constraints.CrustConstraint.settle`), with poses inserted where two settled
    neighbours break the path's spacing bounds.

    Planning in the crust tolerates a gap of up to the thickness, which the real robot's compliance
    closes. The replay's arm is stiff, so an object planned to hover 1.5 cm above the table would really
    hover, and the hand would carry all of its weight. Executing the settled path puts it on its support.
    Neighbours settle by different amounts where the nearest support changes (a ramp's foot, a table's
    edge): the pose halfway between the settled ones along the screw motion is checked and settled in
    turn, halving up to ``SETTLE_DEPTH`` times; where an inserted pose is invalid the step is left as it is.
    A path of the paper's check (``settle=False``, static friction) is lowered here instead, each pose
    where the lowered pose passes the check too."""
    from mjcplan.poses import rotation_angle

    centre = scene.object.com[None]  # the spacing measured at the centre of mass, not the frame (§7)

    def spaced(a, b):
        return largest_displacement(centre, a, b) <= max_step + 1e-12 and rotation_angle(a, b) <= max_turn + 1e-12

    def fill(a, b, depth):
        """Settled (pose, info) pairs strictly between crust poses ``a`` and ``b`` (each a (pose, info))."""
        ea, eb = executed_pose(*a), executed_pose(*b)
        if depth == 0 or spaced(ea, eb):
            return []
        middle = screw_path(ea, eb, np.array([0.5]))[0]  # between the settled poses: near the support
        ok, _, info = validity(middle)
        if not ok:
            return []
        m = (middle, info)
        return fill(a, m, depth - 1) + [m] + fill(m, b, depth - 1)

    def lowered(pose, info):
        """A pose of the paper's check (no settled pose): lowered onto its support where that passes too."""
        if info.settled is not None:
            return pose, info
        state = validity.crust.crust.classify_unchecked(pose, info.thickness)
        candidate, _ = validity.crust.settle(pose, state, info.thickness) if len(state.contacts) else (pose, None)
        ok, _, candidate_info = validity(candidate) if candidate is not pose else (False, None, None)
        return (candidate, candidate_info) if ok else (pose, info)

    pairs = [lowered(pose, info) for pose, info in zip(path, infos)]
    out = [pairs[0]]
    for a, b in zip(pairs[:-1], pairs[1:]):
        out += fill(a, b, SETTLE_DEPTH) + [b]
    return np.array([executed_pose(p, i) for p, i in out]), [i for _, i in out]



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
            poses.append(executed_pose(pose, info))  # the checked pose settled onto its support (§6)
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
    recomputed), and the motion is solved again, up to ``rounds`` times. A step that misses by a little with no
    limit holding the arm (``missed``: not the base, a joint's range or torque, the arm's full stretch) is cut
    the same way, the steps up to it to half of its TCP travel. Returns the trajectory, the path,
    its infos and its :class:`ExecutedForces` (the ones it was solved with)."""
    from mjcplan.robot.motion import optimise_robot_motion

    trajectory = optimise_robot_motion(scene, candidate, path, executed.hand_forces, executed.hand_torques)
    tcp = validity.grasp_position[None]
    outrun_cutter = StepCutter(validity, tcp, 0.5 * scene.robot.base_step, np.pi)
    for _ in range(rounds):
        failed = trajectory.missed if trajectory.base_outrun is None else trajectory.base_outrun
        if trajectory.success or failed is None:
            break
        cutter = outrun_cutter if trajectory.base_outrun is not None else (
            StepCutter(validity, tcp, 0.5 * largest_displacement(tcp, path[failed - 1], path[failed]), np.pi) if failed else None)
        if cutter is None:
            break
        finer, finer_infos = densify(path, infos, cutter, range(max(1, failed - 20), failed + 1))
        if len(finer) == len(path):
            break
        finer_executed = executed_hand_forces(finer, finer_infos, validity)
        if len(finer_executed.infeasible) > len(executed.infeasible):
            break
        path, infos, executed = finer, finer_infos, finer_executed
        trajectory = optimise_robot_motion(scene, candidate, path, executed.hand_forces, executed.hand_torques)
    return trajectory, path, infos, executed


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
    hovering: tuple = ()  # (step, gap in m, environment geom id) of the infeasible steps nothing touches


def executed_hand_forces(path: np.ndarray, infos: list, validity: ObjectMotionValidity,
                         gap: float = SUPPORT_GAP) -> ExecutedForces:
    """Hand force and torque along ``path`` with what physics will have: only the supports within ``gap``
    carry load, and each step ``path[i] -> path[i + 1]`` is :meth:`ForceConstraint.step`'s (kinetic
    friction where contacts slide, the single-support margin); the last pose is at rest (static QP). A
    step that needs only the static QP on the pose's own contacts keeps the force its check found."""
    forces = np.zeros((len(path), 3))
    torques = np.zeros((len(path), 3))
    infeasible, reasons, hovering = [], [], []
    sliding = dropped = 0
    for i, (pose, info) in enumerate(zip(path, infos)):
        contacts = touching(info.contacts, gap)
        dropped += len(info.contacts) - len(contacts)
        result = None
        if i + 1 < len(path):
            result, reason, slides = validity.force.step(pose, path[i + 1], contacts, info.tcp)
            sliding += bool(slides)
        if result is None and (contacts is info.contacts or (info.settled is not None and gap == SUPPORT_GAP)):
            # The pose's own static QP on its touching supports, solved when it was checked: reused.
            forces[i], torques[i] = info.hand_force, info.hand_torque
            continue
        if result is None:
            result, reason = validity.force.check(pose, contacts, info.tcp)
        if reason:
            infeasible.append(i)
            reasons.append(reason)
            forces[i], torques[i] = info.hand_force, info.hand_torque
            if len(contacts) == 0 and len(info.contacts):
                k = int(np.argmin(info.contacts.distances))
                hovering.append((i, float(info.contacts.distances[k]), int(info.contacts.geoms[k])))
        else:
            forces[i], torques[i] = result.hand_force, result.hand_torque
    return ExecutedForces(forces, torques, tuple(infeasible), tuple(reasons), sliding, dropped, tuple(hovering))


def _ranges(steps) -> str:
    """``[3, 4, 5, 9]`` as ``"3-5, 9"``."""
    runs = []
    for step in steps:
        if runs and step == runs[-1][1] + 1:
            runs[-1][1] = step
        else:
            runs.append([step, step])
    return ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs)


def executed_failure(scene: Scene, executed: ExecutedForces, steps: int) -> str:
    """The one-line reason a settled path fails its executed forces: where nothing touches, how far above
    which support the path runs and what to change; otherwise the first step's QP."""
    count = f"{len(executed.infeasible)} of {steps} settled steps have no force balance with kinetic friction"
    if executed.hovering:
        import mujoco

        where = [step for step, _, _ in executed.hovering]
        _, gap, geom = max(executed.hovering, key=lambda h: h[1])
        name = mujoco.mj_id2name(scene.model, mujoco.mjtObj.mjOBJ_GEOM, geom) or f"geom {geom}"
        return (f"{count}: nothing touches on steps {_ranges(where)}: the path runs {gap * 1000:.0f} mm above {name} "
                f"(a support carries load within {SUPPORT_GAP * 1000:g} mm) and the hand cannot hold the object alone; "
                f"try a thinner crust (--thickness 0.005), which keeps the path within 5 mm of its supports")
    return f"{count} and the touching supports (first, step {executed.infeasible[0]}: {executed.reasons[0]})"

