"""The loop of the paper's Fig. 2: for each candidate grasp, best first, plan the object motion (RRT with
crust contact and force constraints), then the robot motion; a failure at either stage moves on to the
next grasp.

Between the two stages the object path is made executable: each pose is lowered onto its support
(:func:`settle_path`; the crust tolerates gaps a stiff arm would not close) and the hand wrench is
recomputed as it will be executed (:func:`executed_hand_forces`); the static
forces of the paper's QP are kept in ``plan.static_hand_forces``.

With ``friction="kinetic"`` (the default) the RRT's edges are checked with kinetic friction too
(:meth:`~mjcplan.planning.constraints.ObjectMotionValidity.motion`), and a settled step without a balance fails
the grasp; ``friction="static"`` is the paper's planner (static QP only), whose executed forces keep the
static force where the kinetic QP fails, counted in ``plan.stats["executed_infeasible"]``. After settling,
only supports within :data:`SUPPORT_GAP` (2 mm) carry load.

``plan(scene, thickness="dynamic" | metres, sampler="project" | "uniform", seed=0)`` returns a
:class:`ManipulationPlan`. Limits (the paper's by default) bound each RRT's iterations and the whole
call's time: grasp filtering (annotation included), every grasp's RRT and motion share ``limits.max_time``.
It is checked inside grasp filtering and inside each RRT (every iteration, every step of a connect);
a grasp whose RRT finished before it still gets the stages after (settling, the executed force check,
the robot motion: about 0.2 s on the tatami tasks), so a plan can end that much after ``max_time``.
Every argument is checked first (:class:`~mjcplan.errors.ParameterError`, one line).

Grasps are checked lazily (:class:`~mjcplan.grasping.grasps.LazyCandidates`): the cheap tests and the score's
lower bound for all, IK at start and goal only for the grasps the loop reaches, in the full filter's
order. The loop stops early only for what no grasp changes: the start or goal pose penetrates the
environment, or has nothing within the largest crust any grasp's TCP could give it
(:func:`grasp_independent`); a rejection for reach or force moves on to the next grasp.

A plan carries its grasp's :class:`~mjcplan.grasping.grasps.GraspCandidate` (``plan.candidate``), on request
(``baseline=True``) the sequential-IK trajectory without the torque limit (``plan.baseline_trajectory``,
the paper's comparison), and when it fails a :class:`PlanFailure`: the stage it stopped at, the grasps
tried, the rejections by kind over all of them, and one :class:`GraspAttempt` per grasp. A failed plan
keeps no grasp's path, forces or trajectory.
"""

from __future__ import annotations

import enum
import logging
import time
import weakref
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from mjcplan.contact.compliance import dynamic_thickness
from mjcplan.planning.constraints import DYNAMIC, CrustConstraint, ObjectMotionValidity
from mjcplan.contact.contacts import ContactSet
from mjcplan.contact.crust import COMPILED_MARGIN
from mjcplan.errors import ParameterError, check_int
from mjcplan.grasping.grasps import GraspCandidate, GraspFilteringTimeout, LazyCandidates
from mjcplan.outcomes import PlanStage, RejectionKind, RRTStatus
from mjcplan.planning.rrt import RRT, RRTLimits, RRTSettings
from mjcplan.planning.samplers import ProjectSampler, UniformSampler, paper_sampler, paper_settings
from mjcplan.scene import Scene

SAMPLERS = ("project", "uniform")
# "kinetic": every RRT edge's steps are checked with kinetic friction where contacts slide and a settled
# step without a balance fails the grasp; "static": the paper's QP only, and where the executed (kinetic)
# balance has no solution the static force is kept, counted in ``plan.stats["executed_infeasible"]``.
FRICTION_MODELS = ("kinetic", "static")
logger = logging.getLogger(__name__)


def _log_stage(number: int, candidate: GraspCandidate, stage: str, t0: float, limits: RRTLimits, outcome: str = "") -> None:
    """One line per grasp and stage (the loop of Fig. 2), with the time budget; a record marked
    ``mjcplan_stage`` is a progress step (the CLI's planning bar shows it)."""
    elapsed = time.perf_counter() - t0
    logger.info("grasp %d (#%d): %s%s (%.1f of %.0f s)", number + 1, candidate.grasp.index,
                stage, f" {outcome}" if outcome else "", elapsed, limits.max_time, extra={"mjcplan_stage": not outcome})


@dataclass(frozen=True)
class GraspAttempt:
    """How one grasp's attempt ended: the ``stage`` it stopped at, the RRT's ``status``, the rejection
    ``kind`` that decided it (the start's or goal's, or a step's; ``None`` for a search that ran out),
    the readable ``reason``, and the RRT's rejections by kind."""

    grasp: int | None
    stage: PlanStage
    status: RRTStatus | None = None
    kind: RejectionKind | None = None
    reason: str = ""
    rejections: tuple = ()  # ((kind, count), ...), most common first


@dataclass(frozen=True)
class PlanFailure:
    """Why a plan failed (issue #20): where it stopped, how many grasps were tried, every rejection by
    kind over all of them (``causes``, most common first) and each grasp's :class:`GraspAttempt`."""

    stage: PlanStage
    grasps_tried: int
    causes: dict
    per_grasp: tuple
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


@dataclass
class ManipulationPlan:
    """The planner's output (the paper's green box): object path, grasp, forces, robot trajectory."""

    success: bool
    reason: str
    scene_name: str
    thickness_mode: str
    sampler: str
    seed: int
    grasp: object = None  # Grasp
    candidate: object = None  # the GraspCandidate of the grasp (IK at start and goal, score)
    object_path: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    hand_forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    hand_torques: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    static_hand_forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # the paper's static QP
    thicknesses: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contact_counts: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    robot_trajectory: object = None  # RobotTrajectory, once motion is optimised
    baseline_trajectory: object = None  # sequential IK without the torque limit (the paper's comparison)
    stats: dict = field(default_factory=dict)
    grasp_outcomes: list = field(default_factory=list)  # one dict per grasp tried
    failure: object = None  # PlanFailure when not successful


def check_thickness_mode(thickness) -> str | float:
    if isinstance(thickness, str):
        if thickness != DYNAMIC:
            raise ParameterError(f"thickness must be 'dynamic' or a number of metres, got {thickness!r}")
        return DYNAMIC
    try:
        value = float(thickness)
    except (TypeError, ValueError):
        raise ParameterError(f"thickness must be 'dynamic' or a number of metres, got {thickness!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise ParameterError(f"crust thickness must be > 0 m (or 'dynamic'), got {thickness!r}")
    if value > COMPILED_MARGIN:
        raise ParameterError(f"crust thickness {value} m is above the supported {COMPILED_MARGIN} m: is it in cm?")
    return value


_GRASPS: "weakref.WeakKeyDictionary[Scene, LazyCandidates]" = weakref.WeakKeyDictionary()


def scene_candidates(scene: Scene, deadline: float | None = None) -> LazyCandidates:
    """The scene's grasp candidates, best first, checked lazily and kept per loaded scene (a ``Scene``
    built with other poses is another key); ``[k]``, ``[:n]`` and iteration check as far as they need.
    An annotation cut short by ``deadline`` raises :class:`~mjcplan.grasping.grasps.GraspFilteringTimeout` and is
    not kept; a ranking cut short goes on where it stopped at the next call."""
    lazy = _GRASPS.get(scene)
    if lazy is None:
        lazy = _GRASPS[scene] = LazyCandidates(scene, deadline=deadline)
    lazy.rank(deadline)
    return lazy


def _check_plan_arguments(scene, seed, limits, max_grasps):
    """plan()'s arguments, before any work: (seed as an int; a Generator gives one draw of it)."""
    if not isinstance(scene, Scene):
        raise ParameterError(f"plan() takes a Scene, not {type(scene).__name__} {scene!r}: load it with "
                             "mjcplan.load_scene(name_or_path) first")
    if isinstance(seed, np.random.Generator):  # GUIDE: a seed or a Generator; the plan records an int
        seed = int(seed.integers(2**63))
    seed = check_int(seed, "seed", minimum=0)
    if not isinstance(limits, RRTLimits):
        raise ParameterError(f"limits must be an RRTLimits(max_iterations, smoothing_iterations, max_time), not {limits!r}")
    if max_grasps is not None:
        check_int(max_grasps, "max_grasps", minimum=1)
    return seed


def rotation_weight(scene: Scene) -> float:
    """Metric weight (m/rad): half the object's largest CoM-to-surface distance."""
    return 0.5 * float(np.max(np.linalg.norm(scene.object.mesh.vertices - scene.object.com, axis=1)))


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

    def spaced(a, b):
        return np.linalg.norm(a[:3] - b[:3]) <= max_step + 1e-12 and rotation_angle(a, b) <= max_turn + 1e-12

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
    return np.array(settled), settled_infos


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


def grasp_rng(seed: int, rank: int) -> np.random.Generator:
    """The random stream of the ``rank``-th grasp tried: ``default_rng(seed)`` for the first (a plan that
    succeeds on its best grasp draws exactly what one RRT with ``seed`` draws, as Table I's trials do),
    ``default_rng([seed, rank])`` after it. Each grasp has its own stream, so how many numbers one grasp's RRT
    and smoothing drew does not change what the next grasp's RRT sees."""
    return np.random.default_rng(seed if rank == 0 else [seed, rank])


def plan_object_motion(scene: Scene, candidate: GraspCandidate, thickness, sampler: str, rng: np.random.Generator,
                       limits: RRTLimits, settings: RRTSettings | None, deadline: float, progress=None,
                       friction: str = "kinetic"):
    """One RRT for one grasp; returns the RRT result."""
    grasp_pose = candidate.grasp.tcp_in_object
    validity = ObjectMotionValidity(scene, grasp_pose, thickness, grasp_width=candidate.grasp.width,
                                    grasp_depth=candidate.grasp.depth)
    if sampler == "project":
        bounds = UniformSampler.around(scene.start_pose, scene.goal_pose)
        chooser = ProjectSampler(bounds.low, bounds.high, CrustConstraint(scene, thickness), grasp_pose[:3])
        settings = settings or RRTSettings(rotation_weight=rotation_weight(scene), steer="screw")
    else:  # the paper's planner (samplers.PAPER_SAMPLER, PAPER_RRT): straight-line steering
        chooser = paper_sampler(scene.start_pose, scene.goal_pose)
        settings = settings or paper_settings(rotation_weight(scene))
    rrt = RRT(chooser, validity, settings, limits, progress, motion=validity.motion if friction == "kinetic" else None)
    result = rrt.plan(scene.start_pose, scene.goal_pose, seed=rng, deadline=deadline)
    if result.success:
        result.path, result.infos = settle_path(scene, result.path, result.infos, validity)
    return result, validity


def grasp_independent(scene: Scene, cause, thickness, grasps, pose: np.ndarray) -> bool:
    """Whether a start or goal rejection ``cause`` would be every grasp's: the pose penetrates the
    environment, or its gap (``cause.value``, m) is beyond the crust, for a fixed thickness, or beyond
    the largest dynamic thickness any of ``grasps`` (Grasp objects) puts its TCP at."""
    kind = getattr(cause, "kind", None)
    if kind == RejectionKind.PENETRATING:
        return True
    if kind != RejectionKind.NO_CONTACT or cause.value is None:
        return False
    if thickness != DYNAMIC:
        return True
    largest = max((dynamic_thickness(scene, g.tcp_position(pose)) for g in grasps), default=0.0)
    return cause.value > largest


@dataclass
class _Loop:
    """What the grasp loop accumulates."""

    t0: float
    time_grasps: float = 0.0
    time_rrt: float = 0.0
    time_motion: float = 0.0
    iterations: int = 0
    attempts: list = field(default_factory=list)  # GraspAttempt
    causes: Counter = field(default_factory=Counter)


class _Next(enum.Enum):
    """After one grasp's attempt: try the next grasp, stop (no grasp changes the cause), or done (planned)."""

    GRASP = "next grasp"
    STOP = "stop"
    DONE = "done"


def _next_candidate(candidates, number: int, deadline: float, loop: _Loop):
    """The ``number``-th candidate (None past the last); the lazy list checks it now, timed as grasps."""
    t = time.perf_counter()
    try:
        if isinstance(candidates, LazyCandidates):
            return candidates.get(number, deadline)
        return candidates[number] if number < len(candidates) else None
    except IndexError:
        return None
    finally:
        loop.time_grasps += time.perf_counter() - t


def _record(result: ManipulationPlan, loop: _Loop, outcome: dict, attempt: GraspAttempt) -> None:
    result.grasp_outcomes.append(outcome)
    loop.attempts.append(attempt)


def _attempt(scene, candidate, number, thickness, sampler, rng, limits, settings, loop, progress, friction,
             optimise_motion, baseline, result, all_grasps) -> _Next:
    """One grasp through the stages; fills ``result`` on success. Returns what the loop does next."""
    remaining = limits.max_time - (time.perf_counter() - loop.t0)
    _log_stage(number, candidate, "object motion", loop.t0, limits)
    rrt, validity = plan_object_motion(scene, candidate, thickness, sampler, rng, limits, settings, remaining,
                                       progress, friction)
    loop.time_rrt += rrt.time_search + rrt.time_smoothing
    loop.iterations += rrt.iterations
    loop.causes.update(rrt.rejections)
    index = candidate.grasp.index
    outcome = {"grasp": index, "stage": str(PlanStage.OBJECT_MOTION), "iterations": rrt.iterations, "nodes": rrt.nodes,
               "time": rrt.time_search + rrt.time_smoothing, "reason": rrt.reason, "status": str(rrt.status)}
    rejections = tuple(rrt.rejections.most_common())
    if not rrt.success:
        _log_stage(number, candidate, "object motion", loop.t0, limits, f"failed: {rrt.reason}")
        kind = getattr(rrt.cause, "kind", None)
        _record(result, loop, outcome, GraspAttempt(index, PlanStage.OBJECT_MOTION, rrt.status, kind, rrt.reason, rejections))
        pose = scene.start_pose if rrt.status == RRTStatus.START_INVALID else scene.goal_pose
        invalid_end = rrt.status in (RRTStatus.START_INVALID, RRTStatus.GOAL_INVALID)
        return _Next.STOP if invalid_end and grasp_independent(scene, rrt.cause, thickness, all_grasps, pose) else _Next.GRASP
    path, infos = rrt.path, rrt.infos
    executed = executed_hand_forces(path, infos, validity)
    stats = {f"motion_{k}": v for k, v in validity.motion_stats.items()}
    stats.update(executed_steps=len(path), executed_sliding=executed.sliding,
                 executed_infeasible=len(executed.infeasible), supports_beyond_gap=executed.dropped_supports)
    result.stats.update(stats)
    if executed.infeasible and friction == "static":
        logger.warning("%s: %d of %d steps keep the static hand force: no kinetic balance (first, step %d: %s)",
                       scene.name, len(executed.infeasible), len(path), executed.infeasible[0], executed.reasons[0])
    elif executed.infeasible:
        outcome.update(stage=str(PlanStage.EXECUTED_FORCES), reason=f"{len(executed.infeasible)} of {len(path)} settled "
                       f"steps have no force balance with kinetic friction and the touching supports (first, step "
                       f"{executed.infeasible[0]}: {executed.reasons[0]})")
        _log_stage(number, candidate, "object motion", loop.t0, limits, f"failed: {outcome['reason']}")
        _record(result, loop, outcome, GraspAttempt(index, PlanStage.EXECUTED_FORCES, rrt.status, RejectionKind.KINETIC,
                                                    outcome["reason"], rejections))
        return _Next.GRASP
    trajectory = baseline_trajectory = None
    if optimise_motion:
        from mjcplan.robot.motion import optimise_robot_motion  # the stage below; imported late, it needs the path

        _log_stage(number, candidate, "robot motion", loop.t0, limits)
        t_motion = time.perf_counter()
        trajectory = optimise_robot_motion(scene, candidate, path, executed.hand_forces, executed.hand_torques)
        loop.time_motion += time.perf_counter() - t_motion
        if not trajectory.success:
            _log_stage(number, candidate, "robot motion", loop.t0, limits, f"failed: {trajectory.reason}")
            outcome.update(stage=str(PlanStage.ROBOT_MOTION), reason=trajectory.reason)
            _record(result, loop, outcome, GraspAttempt(index, PlanStage.ROBOT_MOTION, rrt.status, None,
                                                        trajectory.reason, rejections))
            return _Next.GRASP
        if baseline:
            t_baseline = time.perf_counter()
            baseline_trajectory = optimise_robot_motion(scene, candidate, path, executed.hand_forces,
                                                        executed.hand_torques, torque_limit=False)
            result.stats["time_baseline"] = time.perf_counter() - t_baseline
    result.object_path, result.grasp, result.candidate = path, candidate.grasp, candidate
    result.static_hand_forces = np.array([info.hand_force for info in infos])
    result.hand_forces, result.hand_torques = executed.hand_forces, executed.hand_torques
    result.thicknesses = np.array([info.thickness for info in infos])
    result.contact_counts = np.array([len(info.contacts) for info in infos])
    result.robot_trajectory, result.baseline_trajectory = trajectory, baseline_trajectory
    result.stats.update(iterations=rrt.iterations, nodes=rrt.nodes, time_search=rrt.time_search,
                        time_smoothing=rrt.time_smoothing, smoothing_attempts=rrt.smoothing_attempts, grasp_rank=number)
    outcome["reason"] = ""
    result.grasp_outcomes.append(outcome)
    result.success = True
    return _Next.DONE


def plan(scene: Scene, thickness="dynamic", sampler: str = "project", seed: int = 0,
         limits: RRTLimits = RRTLimits(), settings: RRTSettings | None = None, grasps: list | None = None,
         optimise_motion: bool = True, max_grasps: int | None = None, progress=None,
         friction: str = "kinetic", baseline: bool = False) -> ManipulationPlan:
    """Plan the object motion and the robot motion for ``scene``; see the module docstring. ``grasps``:
    candidates to walk instead of the scene's; ``baseline``: also the sequential-IK trajectory."""
    seed = _check_plan_arguments(scene, seed, limits, max_grasps)
    thickness = check_thickness_mode(thickness)
    if sampler not in SAMPLERS:
        raise ParameterError(f"unknown sampler {sampler!r}: use one of {', '.join(SAMPLERS)}")
    if friction not in FRICTION_MODELS:
        raise ParameterError(f"unknown friction model {friction!r}: use one of {', '.join(FRICTION_MODELS)}")
    loop = _Loop(time.perf_counter())
    deadline = loop.t0 + limits.max_time
    mode = DYNAMIC if thickness == DYNAMIC else f"{thickness:g}"
    result = ManipulationPlan(False, "", scene.name, mode, sampler, int(seed))
    try:  # the one deadline covers grasp filtering too
        candidates = scene_candidates(scene, deadline=deadline) if grasps is None else list(grasps)
    except GraspFilteringTimeout as timeout:
        return _failed(result, loop, PlanStage.GRASPS, str(timeout))
    loop.time_grasps = time.perf_counter() - loop.t0
    all_grasps = candidates.grasps if isinstance(candidates, LazyCandidates) else [c.grasp for c in candidates]
    number = 0
    while max_grasps is None or number < max_grasps:
        if time.perf_counter() >= deadline:
            _record(result, loop, {"grasp": None, "stage": str(PlanStage.TIME), "reason": "time limit"},
                    GraspAttempt(None, PlanStage.TIME, RRTStatus.TIME_LIMIT, None, "time limit"))
            break
        try:
            candidate = _next_candidate(candidates, number, deadline, loop)
        except GraspFilteringTimeout as timeout:
            _record(result, loop, {"grasp": None, "stage": str(PlanStage.GRASPS), "reason": str(timeout)},
                    GraspAttempt(None, PlanStage.GRASPS, RRTStatus.TIME_LIMIT, None, str(timeout)))
            break
        if candidate is None:
            break
        end = _attempt(scene, candidate, number, thickness, sampler, grasp_rng(seed, number), limits, settings, loop, progress, friction,
                       optimise_motion, baseline, result, all_grasps)
        number += 1
        if end is not _Next.GRASP:
            break
    if not result.success:
        detail = "" if loop.attempts else _no_grasp_detail(scene, candidates)
        return _failed(result, loop, PlanStage.GRASPS if not loop.attempts else loop.attempts[-1].stage, detail)
    return _finish(result, loop)


def _finish(result: ManipulationPlan, loop: _Loop) -> ManipulationPlan:
    result.stats.update(time_grasps=loop.time_grasps, time_rrt=loop.time_rrt, time_motion=loop.time_motion,
                        time_total=time.perf_counter() - loop.t0, iterations_total=loop.iterations,
                        grasps_tried=len(result.grasp_outcomes))
    return result


def _no_grasp_detail(scene: Scene, candidates) -> str:
    """Why no grasp is left, from the filter's rejections: the commonest causes by pose and geom, and where
    to look next."""
    rejected = getattr(candidates, "rejected", [])
    causes = Counter(f"{check.cause or check.status}{' with ' + '/'.join(check.geoms) if check.geoms else ''} at {where}"
                     for _, where, check in rejected)
    head = "; ".join(f"{cause} x{n}" for cause, n in causes.most_common(3))
    return ("no grasp is reachable without collision at both start and goal"
            + (f" ({head})" if head else "") + f": `mjcplan check {scene.path}` shows the nearest misses and what to change")


def _failed(result: ManipulationPlan, loop: _Loop, stage: PlanStage, detail: str = "") -> ManipulationPlan:
    """A failed plan: no grasp's fields kept, the :class:`PlanFailure` and a readable reason from it."""
    keep = {k: v for k, v in result.stats.items() if not k.startswith(("motion_", "executed_", "supports_"))}
    fresh = ManipulationPlan(False, "", result.scene_name, result.thickness_mode, result.sampler, result.seed,
                             stats=keep, grasp_outcomes=result.grasp_outcomes)
    tried = [a for a in loop.attempts if a.grasp is not None]
    fresh.failure = PlanFailure(stage, len(tried), dict(loop.causes.most_common()), tuple(loop.attempts), detail)
    reasons = [a.reason for a in tried if a.reason]
    if not reasons:
        fresh.reason = detail or (loop.attempts[-1].reason if loop.attempts else "time limit")
    elif len(set(reasons)) == 1 and len(tried) == len(loop.attempts):
        fresh.reason = reasons[0]
    else:
        fresh.reason = f"no grasp of {len(tried)} tried succeeded: {fresh.failure.summary()}; first: {reasons[0]}"
    return _finish(fresh, loop)
