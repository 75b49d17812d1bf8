"""One grasp's object motion planned by an OMPL geometric planner on the crust problem
(:mod:`mjcplan.planning.ompl_problem`; docs/design.md §13), returned as the RRT's
:class:`~mjcplan.planning.rrt.RRTResult` so that the rest of the pipeline (settling, executed forces, robot
motion, replay) runs unchanged.

- The start and the goal are checked first, as the RRT does (``START_INVALID``, ``GOAL_INVALID`` with the
  rejection as the cause, which the grasp loop reads).
- OMPL's random seed generator is reseeded from the grasp's stream before anything of OMPL is made, so the
  same seed plans the same path (OMPL's objects draw their seeds from it in the order they are made);
  OMPL's own messages are kept to warnings and errors while it plans.
- The planner is OMPL's by name with its defaults, but for its ``range`` where it has one
  (:func:`~mjcplan.planning.ompl_problem.planner_range`); it stops at the first exact solution or at the time
  left (``limits.max_time`` and the plan's deadline). One that runs on past it (AORRTC's own simplification
  makes at least one full pass whatever the time) is stopped 1 s later from our callbacks, keeping what it
  found. ``limits.max_iterations`` counts our RRT's iterations,
  which OMPL's planners do not have: OMPL's are bounded by time. ``iterations`` reports the motions OMPL
  asked about, ``nodes`` its planner data's states.
- The path: OMPL's states joined by our checked edges (:meth:`CrustProblem.segments`), then smoothed within
  the time left by ``"ours"``, our shortcut smoothing (:meth:`RRT.smooth <mjcplan.planning.rrt.RRT.smooth>`,
  ``limits.smoothing_iterations``, the settings' patience) or ``"ompl"``, OMPL's ``PathSimplifier.simplify``
  (reduce vertices, shortcuts, B-spline smoothing, better goals; within the time left, our projection off:
  it only checks), whose result is checked again edge by edge in execution order: its partial shortcuts keep pieces of edges along OMPL's interpolation, not ours,
  so where that check fails the path before simplification is kept, with a warning. ``smoothing_attempts``
  counts our shortcut attempts (0 with OMPL's simplifier, which does not report its own).
"""

from __future__ import annotations

import contextlib
import logging
import time
from collections import Counter

import numpy as np

from mjcplan.outcomes import RRTStatus
from mjcplan.planning.ompl_problem import (
    OMPL_PREFIX,
    CrustProblem,
    PastDeadline,
    check_planner,
    check_smoothing,
    import_ompl,
    ompl_setup,
    planner_range,
    state_pose,
)
from mjcplan.planning.rrt import RRT, RRTLimits, RRTResult, RRTSettings

EMPTY = np.zeros((0, 7))
OVERRUN_GRACE = 1.0  # s past the time limit after which a planner that does not stop is stopped
logger = logging.getLogger(__name__)


@contextlib.contextmanager
def _ompl_messages(util, level):
    """OMPL's console messages at ``level`` (and above) inside the block, as they were after it."""
    before = util.getLogLevel()
    util.setLogLevel(level)
    try:
        yield
    finally:
        util.setLogLevel(before)


def _start_and_goal(problem: CrustProblem, start: np.ndarray, goal: np.ndarray) -> RRTResult | None:
    """The failed result when the start or the goal is invalid, as :meth:`RRT.plan` gives it; else None."""
    for label, pose, status in (("start", start, RRTStatus.START_INVALID), ("goal", goal, RRTStatus.GOAL_INVALID)):
        ok, reason, _ = problem.pose_valid(pose)
        if not ok:
            return RRTResult(False, f"{label} pose is invalid: {reason}", EMPTY, [], 0, 0, 0.0, 0.0,
                             Counter(problem.rejections), status, reason)
    return None


def solve_with_ompl(planner: str, validity, motion, sampler, settings: RRTSettings, limits: RRTLimits,
                    start: np.ndarray, goal: np.ndarray, rng: np.random.Generator, deadline: float | None = None,
                    project: bool = True, smoothing: str = "ours") -> RRTResult:
    """Plan ``start`` -> ``goal`` with the OMPL planner ``planner`` (``"ompl:NAME"``) on our checks (see the
    module docstring). ``validity``, ``motion``, ``sampler`` and ``settings`` are what the RRT would get;
    ``project`` applies the sampler's projection; ``deadline`` is the seconds left to the plan."""
    check_smoothing(smoothing, check_planner(planner))
    t0 = time.perf_counter()
    seconds = limits.max_time if deadline is None else min(limits.max_time, deadline)
    end = t0 + seconds
    problem = CrustProblem(validity, motion, sampler, settings, goal, rng, project)
    failed = _start_and_goal(problem, start, goal)
    if failed is not None:
        return failed
    ompl_seed = int(rng.integers(1, 2**31 - 1))
    base, geometric, util = import_ompl()
    with _ompl_messages(util, util.LogLevel.LOG_NONE):  # a reseed after the first says it "will not be deterministic"
        util.RNG.setSeed(ompl_seed)  # it is: the seeds of every RNG made after it follow from it
    with _ompl_messages(util, util.LogLevel.LOG_WARN):
        setup = ompl_setup(problem, start)
        algorithm = getattr(geometric, planner[len(OMPL_PREFIX):])(setup.si)
        if hasattr(algorithm, "setRange"):
            algorithm.setRange(planner_range(settings))
        algorithm.setProblemDefinition(setup.pdef)
        algorithm.setup()
        status = _solve(algorithm, problem, base, end)
        data = base.PlannerData(setup.si)
        algorithm.getPlannerData(data)
        nodes = int(data.numVertices())
        solved = setup.pdef.hasExactSolution()
        path = setup.pdef.getSolutionPath() if solved else None
        segments = problem.segments([state_pose(s) for s in path.getStates()]) if solved else None
        time_search = time.perf_counter() - t0
        if segments is None:
            return _no_path(problem, planner, status, solved, nodes, time_search, end)
        t1 = time.perf_counter()
        segments, attempts = _smooth(smoothing, segments, path, setup, problem, limits, rng, end)
        time_smoothing = time.perf_counter() - t1
    poses = [pose for segment in segments for pose, _ in segment]
    infos = [info for segment in segments for _, info in segment]
    return RRTResult(True, "", np.array(poses), infos, problem.motion_checks, nodes, time_search, time_smoothing,
                     Counter(problem.rejections), smoothing_attempts=attempts)


def _solve(algorithm, problem: CrustProblem, base, end: float) -> str:
    """Run the planner until ``end`` (OMPL's timed termination condition); one that runs on more than
    :data:`OVERRUN_GRACE` past it is stopped from our callbacks (:class:`PastDeadline`), keeping any solution
    it found. Returns OMPL's status as text."""
    problem.hard_deadline = end + OVERRUN_GRACE
    try:
        return algorithm.solve(base.timedPlannerTerminationCondition(max(0.0, end - time.perf_counter()))).asString()
    except PastDeadline:
        return f"Stopped {OVERRUN_GRACE:g} s past the time limit"
    finally:
        problem.hard_deadline = None


def _no_path(problem: CrustProblem, planner: str, status: str, solved: bool, nodes: int, time_search: float,
             end: float) -> RRTResult:
    """The failed result: the time ran out, the planner ended without an exact solution, or its path has an
    edge our check rejects in execution order."""
    top = ", ".join(f"{kind} x{n}" for kind, n in problem.rejections.most_common(3))
    outcome = RRTStatus.TIME_LIMIT if time.perf_counter() >= end else RRTStatus.ITERATION_LIMIT
    what = ("its path has an edge our check rejects in execution order" if solved
            else f"{status.lower()} after {time_search:.1f} s")
    reason = (f"no path ({outcome}: {planner} {what}, {problem.motion_checks} motions checked, {nodes} states; "
              f"most rejected: {top or 'none'})")
    return RRTResult(False, reason, EMPTY, [], problem.motion_checks, nodes, time_search, 0.0, Counter(problem.rejections),
                     outcome)


def _smooth(smoothing: str, segments: list, path, setup, problem: CrustProblem, limits: RRTLimits, rng, end: float):
    """``(segments, attempts)`` after our shortcut smoothing or OMPL's simplifier (see the module docstring)."""
    if smoothing == "ours":
        ours = RRT(problem.sampler, problem.validity, problem.settings, limits, motion=problem.motion)
        return ours.smooth(segments, rng, max(0.0, end - time.perf_counter()))
    simplifier = setup.geometric.PathSimplifier(setup.si, setup.goal)
    project, problem.project = problem.project, False  # the simplifier's states are checked, not moved
    problem.hard_deadline = end + OVERRUN_GRACE
    try:  # not at least once: a full pass of every method can take longer than the time left
        simplifier.simplify(path, setup.base.timedPlannerTerminationCondition(max(0.0, end - time.perf_counter())), False)
    except PastDeadline:
        return segments, 0
    finally:
        problem.project, problem.hard_deadline = project, None
    simplified = problem.segments([state_pose(s) for s in path.getStates()])
    if simplified is None:
        logger.warning("OMPL's simplified path has an edge our check rejects in execution order: the path before "
                       "simplification is kept")
        return segments, 0
    return simplified, 0
