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
:class:`ManipulationPlan`. ``planner="ompl:NAME"`` plans the object motion with that OMPL geometric planner
on the same checks instead of our RRT (:mod:`~mjcplan.planning.ompl_planner`; ``sampler="project"`` gives it
our projection, ``"uniform"`` leaves it OMPL's samplers; ``smoothing="ours" | "ompl"``), everything else
as with ours; the plan's ``stats`` then name the planner and the smoothing. Limits (the paper's by default) bound each RRT's iterations and the whole
call's time: grasp filtering (annotation included), every grasp's RRT and motion share ``limits.max_time``.
It is checked inside grasp filtering and inside each RRT (every iteration, every step of a connect);
a grasp whose RRT finished before it still gets the stages after (settling, the executed force check,
the robot motion: about 0.2 s on the tatami tasks), so a plan can end that much after ``max_time``.
Every argument is checked first (:class:`~mjcplan.errors.ParameterError`, one line).

Grasps are checked lazily (:class:`~mjcplan.grasping.ranking.LazyCandidates`): the cheap tests and the score's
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
from dataclasses import dataclass, field, replace

import numpy as np

from mjcplan.contact.compliance import dynamic_thickness
from mjcplan.errors import ParameterError, short
from mjcplan.grasping.grasps import GraspCandidate, GraspFilteringTimeout
from mjcplan.grasping.ranking import LazyCandidates
from mjcplan.outcomes import PlanStage, RejectionKind, RRTStatus
from mjcplan.planning.constraints import DYNAMIC, ObjectMotionValidity
from mjcplan.planning.executed import executed_failure, executed_hand_forces, follow_the_hand, settle_path
from mjcplan.planning.ompl_problem import OWN_PLANNER
from mjcplan.planning.plan import GraspAttempt, ManipulationPlan, PlanFailure
from mjcplan.planning.request import GRIP_MARGIN, MARGIN_TIME, PlanningRequest
from mjcplan.planning.rrt import RRT, RRTLimits, RRTSettings
from mjcplan.planning.samplers import SAMPLERS, ProjectSampler
from mjcplan.planning.space import on_object
from mjcplan.scene import Scene

logger = logging.getLogger(__name__)


def _log_stage(number: int, candidate: GraspCandidate, stage: str, t0: float, limits: RRTLimits, outcome: str = "") -> None:
    """One line per grasp and stage (the loop of Fig. 2), with the time budget; a record marked
    ``mjcplan_stage`` is a progress step (the CLI's planning bar shows it)."""
    elapsed = time.perf_counter() - t0
    logger.info("grasp %d (#%d): %s%s (%.1f of %.0f s)", number + 1, candidate.grasp.index,
                stage, f" {outcome}" if outcome else "", elapsed, limits.max_time, extra={"mjcplan_stage": not outcome})


_GRASPS: "weakref.WeakKeyDictionary[Scene, dict[float, LazyCandidates]]" = weakref.WeakKeyDictionary()


def scene_candidates(scene: Scene, deadline: float | None = None, grip_margin: float = 1.0) -> LazyCandidates:
    """The scene's grasp candidates, best first, checked lazily and kept per loaded scene (a ``Scene``
    built with other poses is another key) and grip margin (ranked with the grip at that share of its
    force; the annotation is the full grip's); ``[k]``, ``[:n]`` and iteration check as far as they need.
    An annotation cut short by ``deadline`` raises :class:`~mjcplan.grasping.grasps.GraspFilteringTimeout` and is
    not kept; a ranking cut short goes on where it stopped at the next call."""
    kept = _GRASPS.setdefault(scene, {})
    lazy = kept.get(grip_margin)
    if lazy is None:
        if grip_margin == 1.0:
            lazy = LazyCandidates(scene, deadline=deadline)
        else:
            full = kept.get(1.0) or kept.setdefault(1.0, LazyCandidates(scene, deadline=deadline))
            lazy = LazyCandidates(scene, full.grasps, deadline, grip_margin)
            lazy.grasp_set = full.grasp_set
        kept[grip_margin] = lazy
    lazy.rank(deadline)
    return lazy


def grasp_rng(seed: int, rank: int) -> np.random.Generator:
    """The random stream of the ``rank``-th grasp tried: ``default_rng(seed)`` for the first (a plan that
    succeeds on its best grasp draws exactly what one RRT with ``seed`` draws, as Table I's trials do),
    ``default_rng([seed, rank])`` after it. Each grasp has its own stream, so how many numbers one grasp's RRT
    and smoothing drew does not change what the next grasp's RRT sees."""
    return np.random.default_rng(seed if rank == 0 else [seed, rank])


def plan_object_motion(scene: Scene, candidate: GraspCandidate, request: PlanningRequest, rng: np.random.Generator,
                       deadline: float, progress=None):
    """One RRT for one grasp, its path settled onto the supports; returns the RRT result and the validity
    checker (whose kinetic edge checks the executed forces reuse)."""
    grasp_pose = candidate.grasp.tcp_in_object
    validity = ObjectMotionValidity(scene, grasp_pose, request.thickness, grasp_width=candidate.grasp.width,
                                    grasp_depth=candidate.grasp.depth, settle=request.friction == "kinetic",
                                    grip_margin=request.grip_margin)
    chooser, default_settings = SAMPLERS[request.sampler](scene, request.thickness, grasp_pose)
    if request.friction == "kinetic" and isinstance(chooser, ProjectSampler):
        chooser = chooser.on_supports()  # onto the supports the settled poses rest on (docs/design.md §7)
    settings = on_object(request.settings or default_settings, scene)  # measured on the object, docs/design.md §7
    motion = validity.motion if request.friction == "kinetic" else None
    if request.planner == OWN_PLANNER:
        rrt = RRT(chooser, validity, settings, request.limits, progress, motion=motion)
        result = rrt.plan(scene.start_pose, scene.goal_pose, seed=rng, deadline=deadline)
    else:
        from mjcplan.planning.ompl_planner import solve_with_ompl  # imports OMPL: only when asked for

        result = solve_with_ompl(request.planner, validity, motion, chooser, settings,
                                 request.limits, scene.start_pose, scene.goal_pose, rng, deadline,
                                 project=request.sampler == "project", smoothing=request.smoothing)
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


def _attempt(scene: Scene, candidate: GraspCandidate, number: int, request: PlanningRequest, loop: _Loop, progress,
             result: ManipulationPlan, all_grasps: list) -> _Next:
    """One grasp through the stages; fills ``result`` on success. Returns what the loop does next."""
    limits = request.limits
    remaining = limits.max_time - (time.perf_counter() - loop.t0)
    _log_stage(number, candidate, "object motion", loop.t0, limits)
    rrt, validity = plan_object_motion(scene, candidate, request, grasp_rng(request.seed, number), remaining, progress)
    loop.time_rrt += rrt.time_search + rrt.time_smoothing
    loop.iterations += rrt.iterations
    loop.causes.update(rrt.rejections)
    attempt = GraspAttempt(candidate.grasp.index, PlanStage.OBJECT_MOTION, rrt.status, None, rrt.reason,
                           tuple(rrt.rejections.most_common()), rrt.iterations, rrt.nodes, rrt.time_search + rrt.time_smoothing)
    if not rrt.success:
        _log_stage(number, candidate, "object motion", loop.t0, limits, f"failed: {rrt.reason}")
        loop.attempts.append(replace(attempt, kind=getattr(rrt.cause, "kind", None)))
        pose = scene.start_pose if rrt.status == RRTStatus.START_INVALID else scene.goal_pose
        invalid_end = rrt.status in (RRTStatus.START_INVALID, RRTStatus.GOAL_INVALID)
        return _Next.STOP if invalid_end and grasp_independent(scene, rrt.cause, request.thickness, all_grasps, pose) else _Next.GRASP
    path, infos = rrt.path, rrt.infos
    executed = executed_hand_forces(path, infos, validity)
    stats = {f"motion_{k}": v for k, v in validity.motion_stats.items()}
    stats.update(executed_steps=len(path), executed_sliding=executed.sliding,
                 executed_infeasible=len(executed.infeasible), supports_beyond_gap=executed.dropped_supports)
    result.stats.update(stats)
    if executed.infeasible and request.friction == "static":
        logger.warning("%s: %d of %d steps keep the static hand force: no kinetic balance (first, step %d: %s)",
                       scene.name, len(executed.infeasible), len(path), executed.infeasible[0], executed.reasons[0])
    elif executed.infeasible:
        reason = executed_failure(scene, executed, len(path))
        _log_stage(number, candidate, "object motion", loop.t0, limits, f"failed: {reason}")
        loop.attempts.append(replace(attempt, stage=PlanStage.EXECUTED_FORCES, kind=RejectionKind.KINETIC, reason=reason))
        return _Next.GRASP
    trajectory = baseline_trajectory = None
    if request.optimise_motion:
        from mjcplan.robot.motion import optimise_robot_motion  # the stage below; imported late, it needs the path

        _log_stage(number, candidate, "robot motion", loop.t0, limits)
        t_motion = time.perf_counter()
        trajectory, path, infos, executed = follow_the_hand(scene, candidate, path, infos, validity, executed)
        result.stats["executed_steps"] = len(path)  # more where the hand outran the base
        loop.time_motion += time.perf_counter() - t_motion
        if not trajectory.success:
            _log_stage(number, candidate, "robot motion", loop.t0, limits, f"failed: {trajectory.reason}")
            loop.attempts.append(replace(attempt, stage=PlanStage.ROBOT_MOTION, reason=trajectory.reason))
            return _Next.GRASP
        if request.baseline:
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
    if request.planner != OWN_PLANNER:
        result.stats.update(planner=request.planner, smoothing=request.smoothing)
    loop.attempts.append(replace(attempt, reason="", success=True))
    result.success = True
    return _Next.DONE


def plan(scene: Scene, thickness="dynamic", sampler: str = "project", seed: int = 0,
         limits: RRTLimits = RRTLimits(), settings: RRTSettings | None = None, grasps: list | None = None,
         optimise_motion: bool = True, max_grasps: int | None = None, progress=None,
         friction: str = "kinetic", baseline: bool = False, planner: str = OWN_PLANNER,
         smoothing: str = "ours", grip_margin: float = GRIP_MARGIN, margin_time: float = MARGIN_TIME) -> ManipulationPlan:
    """Plan the object motion and the robot motion for ``scene``; see the module docstring and
    :class:`~mjcplan.planning.request.PlanningRequest` for the choices. ``grasps``: candidates to walk
    instead of the scene's; ``progress``: called with (iteration, nodes) by each RRT (ours: OMPL's planners
    report nothing while they plan)."""
    if not isinstance(scene, Scene):
        raise ParameterError(f"plan() takes a Scene, not {type(scene).__name__} {short(scene)}: load it with "
                             "mjcplan.load_scene(name_or_path) first")
    if grasps is not None and (not isinstance(grasps, (list, tuple)) or not all(isinstance(g, GraspCandidate) for g in grasps)):
        raise ParameterError(f"grasps must be a list of GraspCandidate (mjcplan.candidate_grasps(scene)) or None, got {short(grasps)}")
    if progress is not None and not callable(progress):
        raise ParameterError(f"progress must be a callable (iteration, nodes) or None, got {short(progress)}")
    request = PlanningRequest(thickness, sampler, friction, limits, settings, seed, max_grasps, optimise_motion, baseline,
                              planner, smoothing, grip_margin, margin_time)
    return plan_request(scene, request, grasps, progress)


def plan_request(scene: Scene, request: PlanningRequest, grasps: list | None = None, progress=None) -> ManipulationPlan:
    """:func:`plan` for a request already made: first with the grip margin (``request.grip_margin`` of the
    grip force, for at most ``request.margin_time``), then, where that finds no plan, at the full grip in
    the time left. ``plan.stats["grip_margin"]`` is the share the plan was made with; a plan at the full
    grip after a failed margin search says why in ``stats["margin_search"]``."""
    t0 = time.perf_counter()
    if request.grip_margin >= 1.0:
        result = _plan_at(scene, request, grasps, progress)
        result.stats["grip_margin"] = 1.0
        return result
    budget = replace(request.limits, max_time=min(request.margin_time, request.limits.max_time))
    result = _plan_at(scene, replace(request, limits=budget), grasps, progress)
    left = request.limits.max_time - (time.perf_counter() - t0)
    if result.success or left <= 0:
        result.stats["grip_margin"] = request.grip_margin
        return result
    logger.info("%s: no plan with the grip margin %.2f within %.1f s (%s): planning at the full grip", scene.name,
                request.grip_margin, budget.max_time, result.reason)
    fallback = _plan_at(scene, replace(request, grip_margin=1.0, limits=replace(request.limits, max_time=left)), grasps, progress)
    fallback.stats.update(grip_margin=1.0, margin_search=result.reason, time_margin_search=result.stats.get("time_total"),
                          time_total=time.perf_counter() - t0)
    return fallback


def _plan_at(scene: Scene, request: PlanningRequest, grasps: list | None, progress) -> ManipulationPlan:
    """One pass of the grasp loop at the request's grip margin."""
    loop = _Loop(time.perf_counter())
    deadline = loop.t0 + request.limits.max_time
    result = ManipulationPlan(False, "", scene.name, request.thickness_mode, request.sampler, request.seed)
    try:  # the one deadline covers grasp filtering too
        candidates = scene_candidates(scene, deadline, request.grip_margin) if grasps is None else list(grasps)
    except GraspFilteringTimeout as timeout:
        return _failed(result, loop, PlanStage.GRASPS, str(timeout))
    loop.time_grasps = time.perf_counter() - loop.t0
    all_grasps = candidates.grasps if isinstance(candidates, LazyCandidates) else [c.grasp for c in candidates]
    number = 0
    while request.max_grasps is None or number < request.max_grasps:
        if time.perf_counter() >= deadline:
            loop.attempts.append(GraspAttempt(None, PlanStage.TIME, RRTStatus.TIME_LIMIT, None, "time limit"))
            break
        try:
            candidate = _next_candidate(candidates, number, deadline, loop)
        except GraspFilteringTimeout as timeout:
            loop.attempts.append(GraspAttempt(None, PlanStage.GRASPS, RRTStatus.TIME_LIMIT, None, str(timeout)))
            break
        if candidate is None:
            break
        end = _attempt(scene, candidate, number, request, loop, progress, result, all_grasps)
        number += 1
        if end is not _Next.GRASP:
            break
    if not result.success:
        detail = "" if loop.attempts else _no_grasp_detail(scene, candidates)
        return _failed(result, loop, PlanStage.GRASPS if not loop.attempts else loop.attempts[-1].stage, detail)
    return _finish(result, loop)


def _finish(result: ManipulationPlan, loop: _Loop) -> ManipulationPlan:
    result.attempts = tuple(loop.attempts)
    result.stats.update(time_grasps=loop.time_grasps, time_rrt=loop.time_rrt, time_motion=loop.time_motion,
                        time_total=time.perf_counter() - loop.t0, iterations_total=loop.iterations,
                        grasps_tried=sum(a.grasp is not None for a in loop.attempts))  # not the time-limit entry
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
                             stats=keep)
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
