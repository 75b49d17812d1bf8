"""The crust problem as an OMPL problem (docs/design.md §13): our checks and our projection behind OMPL's
interfaces, so that any OMPL geometric planner can plan the object motion.

:class:`CrustProblem` holds what OMPL's callbacks ask, in plain Python (no OMPL needed to use it):

- :meth:`~CrustProblem.pose_valid`, our node check (:class:`~mjcplan.planning.constraints.ObjectMotionValidity`:
  reach, crust, the force QP with the grasp's limit), remembered per pose;
- :meth:`~CrustProblem.edge`, our edge check: the poses of the screw motion from one pose to the other at
  our edge resolutions (:meth:`PoseSpace.edge_poses <mjcplan.planning.space.PoseSpace.edge_poses>`), every one
  checked, coarse to fine, then kinetic friction along them in that order (``motion``; ``None`` for the
  paper's static planner), remembered per ordered pair;
- :meth:`~CrustProblem.refine`, our projection onto the crust (the sampler's ``refine``; the identity for the
  uniform sampler) and :meth:`~CrustProblem.sample_valid`, a pose drawn, projected and checked;
- :meth:`~CrustProblem.goal_distance`: 0 for the goal and for a pose within the goal tolerance whose edge
  to the goal is valid (where our RRT closes its path), the metric distance otherwise;
- :meth:`~CrustProblem.segments`: a path of poses joined by checked edges, as the RRT returns it.

:func:`ompl_setup` builds OMPL's objects on it (``ompl`` is imported there, never at module level):

- the state space is OMPL's SE(3) with bounds from the sampler's box and its rotation subspace weighted
  ``2 w``: OMPL's SO(3) distance is half the rotation angle, so OMPL's distance is ours, ``|Δp| + w · angle``.
  Its interpolation is OMPL's straight line and slerp (our ``steer="linear"``): the Python bindings of
  OMPL 2.0.1 define no trampoline for state spaces (ompl/ompl, ``py-bindings/base/StateSpace.cpp`` at
  1ae6ac0bf7e9), so an ``interpolate`` written in Python never reaches a planner. Edges are still ours:
  OMPL asks the motion validator, which checks the screw motion;
- the state validity checker is :meth:`~CrustProblem.state_valid`, the motion validator
  :meth:`~CrustProblem.motion_valid` (in the order OMPL asks: RRTConnect asks a goal tree's edge from the new
  state to the tree, the order it executes in);
- with ``project``: our projection as OMPL's valid-state sampler (the planners that draw valid states: PRM,
  PRMstar, BKPIECE1), and applied in place to each state the checker or the validator is asked about
  before it is checked, as our RRT refines a steered pose. That is how the planners that steer towards
  uniform samples (RRT, RRTConnect, KPIECE1, ...) use it: the bindings do not let Python replace their state
  sampler. A state in the crust is left as it is. Without ``project`` the planners use OMPL's own samplers,
  and the planners that store a state before they check it (LBKPIECE1) take only those
  (:func:`check_projection`);
- the goal is a :class:`ompl.base.GoalSampleableRegion` that samples the goal pose, with
  :meth:`~CrustProblem.goal_distance` and a threshold of 1e-9;
- an optimisation objective of path length whose threshold is infinite: the asymptotically optimal planners
  (RRTstar, PRMstar, BITstar, ...) stop at their first solution, as a time-to-solution benchmark needs.
"""

from __future__ import annotations

import functools
import time
from collections import Counter
from types import SimpleNamespace

import numpy as np
from scipy.spatial.transform import Rotation

from mjcplan.errors import ParameterError
from mjcplan.outcomes import RejectionKind
from mjcplan.planning.rrt import _coarse_to_fine  # the RRT's order of edge checks: a bad edge fails in its middle
from mjcplan.planning.space import PoseSpace
from mjcplan.poses import make_pose, rotation, rotation_angle

OMPL_PREFIX = "ompl:"
OWN_PLANNER = "rrt"
SMOOTHING = ("ours", "ompl")  # our shortcut smoothing, or OMPL's PathSimplifier
GOAL_THRESHOLD = 1e-9  # OMPL's goal threshold: goal_distance is 0 where our RRT would close the path
INSTALL_HINT = "pip install 'mjcplan[ompl]' (or pip install ompl)"


class PastDeadline(Exception):
    """Raised from OMPL's callbacks once the planner runs past :attr:`CrustProblem.hard_deadline`: a planner
    that does not stop at its termination condition (AORRTC simplifies each solution inside its solve with
    at least one full pass of OMPL's PathSimplifier, whatever the time left) is stopped so."""


def import_ompl():
    """``(ompl.base, ompl.geometric, ompl.util)``, or a one-line :class:`ParameterError` when OMPL is missing."""
    try:
        from ompl import base, geometric, util
    except ImportError as err:
        raise ParameterError(f"an OMPL planner needs OMPL's Python bindings, which do not import ({err}): "
                             f"{INSTALL_HINT}") from None
    return base, geometric, util


def geometric_planners() -> tuple[str, ...]:
    """The names of OMPL's geometric planners in the installed bindings (``ompl.geometric``'s planner classes)."""
    base, geometric, _ = import_ompl()
    return tuple(sorted(name for name in dir(geometric) if isinstance(getattr(geometric, name), type)
                        and issubclass(getattr(geometric, name), base.Planner)))


def check_planner(planner) -> str:
    """``"rrt"`` (ours) or ``"ompl:NAME"`` with NAME an OMPL geometric planner, else a one-line
    :class:`ParameterError` (also when OMPL is not installed)."""
    if planner == OWN_PLANNER:
        return planner
    if not isinstance(planner, str) or not planner.startswith(OMPL_PREFIX):
        raise ParameterError(f"unknown planner {planner!r}: use 'rrt' (ours) or 'ompl:NAME' with NAME an OMPL "
                             "geometric planner, e.g. 'ompl:RRTConnect'")
    names = geometric_planners()
    if planner[len(OMPL_PREFIX):] not in names:
        raise ParameterError(f"unknown OMPL planner {planner!r}: the installed OMPL has "
                             f"{', '.join(OMPL_PREFIX + n for n in names)}")
    return planner


def check_smoothing(smoothing, planner: str) -> str:
    """``"ours"`` or, for an OMPL planner, ``"ompl"`` (its PathSimplifier), else a one-line :class:`ParameterError`."""
    if smoothing not in SMOOTHING:
        raise ParameterError(f"unknown smoothing {smoothing!r}: use one of {', '.join(SMOOTHING)}")
    if smoothing == "ompl" and planner == OWN_PLANNER:
        raise ParameterError("smoothing='ompl' is OMPL's path simplifier: it needs an OMPL planner (planner='ompl:NAME')")
    return smoothing


# Planners that store a state (in a grid cell, a roadmap) before they check it: our projection would move it
# under them (LBKPIECE1 crashes), so they run with OMPL's samplers only.
LAZY_PLANNERS = ("LBKPIECE1",)


def check_projection(planner: str, sampler: str) -> None:
    """A one-line :class:`ParameterError` for our projection with a planner that checks lazily."""
    name = planner[len(OMPL_PREFIX):] if planner.startswith(OMPL_PREFIX) else ""
    if sampler == "project" and (name in LAZY_PLANNERS or name.startswith("Lazy")):
        raise ParameterError(f"{planner} checks its states lazily, after storing them, so our projection cannot move "
                             "them: use it with sampler='uniform' (OMPL's samplers)")


def planner_range(settings) -> float:
    """An OMPL planner's step (its ``range``, in the metric): the longest step that keeps within both of our
    step bounds whatever its direction, ``min(max_translation_step, w · max_rotation_step)``."""
    return float(min(settings.max_translation_step, settings.rotation_weight * settings.max_rotation_step))


class CrustProblem:
    """Our checks and projection for one grasp, with what OMPL's callbacks need (see the module docstring).

    ``validity`` is the grasp's :class:`~mjcplan.planning.constraints.ObjectMotionValidity`, ``motion`` its
    kinetic edge hook or None, ``sampler`` the registered sampler (its box bounds the state space; its
    ``refine`` is the projection when ``project``), ``settings`` the :class:`~mjcplan.planning.rrt.RRTSettings`
    (metric, edge resolutions, goal tolerance), ``rng`` the grasp's random stream."""

    def __init__(self, validity, motion, sampler, settings, goal: np.ndarray, rng: np.random.Generator,
                 project: bool = True):
        self.validity, self.motion, self.sampler, self.settings = validity, motion, sampler, settings
        self.space = PoseSpace.from_settings(settings)
        self.goal = np.asarray(goal, dtype=float)
        self.rng = rng
        self.project = project
        self.rejections: Counter = Counter()
        self.motion_checks = 0  # motions OMPL asked about (the closest to an RRT's iterations)
        self.hard_deadline: float | None = None  # time.perf_counter() past which OMPL's callbacks raise PastDeadline
        self._poses: dict[bytes, tuple] = {}
        self._edges: dict[bytes, list | None] = {}

    def pose_valid(self, pose: np.ndarray) -> tuple:
        """Our node check ``(ok, rejection, info)``, computed once per pose."""
        key = pose.tobytes()
        answer = self._poses.get(key)
        if answer is None:
            answer = self._poses[key] = self.validity(pose)
            if not answer[0]:
                self.rejections[getattr(answer[1], "kind", answer[1])] += 1
        return answer

    def refine(self, pose: np.ndarray) -> np.ndarray | None:
        """The projection onto the crust (``pose`` itself without ``project``); None where it finds none."""
        if not self.project:
            return pose
        refined = self.sampler.refine(pose, self.rng)
        if refined is None:
            self.rejections[RejectionKind.PROJECTION] += 1
        return refined

    def edge(self, a: np.ndarray, b: np.ndarray) -> list | None:
        """The checked ``(pose, info)`` list of the edge ``a`` -> ``b`` (``a`` excluded) executed in that
        order, or None when a pose or a step of it fails; computed once per ordered pair."""
        key = a.tobytes() + b.tobytes()
        if key in self._edges:
            return self._edges[key]
        self._edges[key] = None
        ok, reason, a_info = self.pose_valid(a)
        if not ok:
            return None
        poses = self.space.edge_poses(a, b)
        infos = [None] * len(poses)
        for i in _coarse_to_fine(len(poses)):
            ok, reason, infos[i] = self.pose_valid(poses[i])
            if not ok:
                return None
        if self.motion is not None:
            ok, reason = self.motion([a] + poses, [a_info] + infos)
            if not ok:
                self.rejections[getattr(reason, "kind", reason)] += 1
                return None
        self._edges[key] = edge = list(zip(poses, infos))
        return edge

    def sample_valid(self, near: np.ndarray | None = None, distance: float = 0.0, attempts: int = 100):
        """A valid pose: drawn from the sampler's box (or within ``distance`` of ``near`` in the metric), moved
        onto the crust and checked, at most ``attempts`` times; None when none was."""
        for _ in range(attempts):
            pose = self.sampler.sample(self.rng) if near is None else self._near(near, distance)
            pose = self.refine(pose)
            if pose is not None and self.pose_valid(pose)[0]:
                return pose
        return None

    def _near(self, near: np.ndarray, distance: float) -> np.ndarray:
        """A pose at most ``distance`` from ``near``: half of it in translation, half in rotation."""
        offset = self.rng.normal(size=3)
        offset *= 0.5 * distance * self.rng.random() ** (1 / 3) / max(np.linalg.norm(offset), 1e-12)
        axis = self.rng.normal(size=3)
        angle = 0.5 * distance / self.settings.rotation_weight * self.rng.random()
        turn = Rotation.from_rotvec(angle * axis / max(np.linalg.norm(axis), 1e-12))
        return make_pose(near[:3] + offset, turn * rotation(near))

    def goal_distance(self, pose: np.ndarray) -> float:
        """0 for the goal and for a pose within the goal tolerance whose edge to the goal is valid, else the
        metric distance to the goal."""
        distance = float(self.space.distance(pose[None], self.goal)[0])
        if distance <= GOAL_THRESHOLD:
            return 0.0
        s = self.settings
        if (np.linalg.norm(pose[:3] - self.goal[:3]) < s.goal_translation_tolerance
                and rotation_angle(pose, self.goal) < s.goal_rotation_tolerance and self.edge(pose, self.goal) is not None):
            return 0.0
        return distance

    def segments(self, poses: list) -> list | None:
        """A path (its waypoints in execution order, the first the start) as the RRT's segments: the start's
        ``[(pose, info)]``, then each checked edge; the goal is joined where the path ends near it. None
        when an edge fails our check in this order (a planner whose roadmap is undirected may give one)."""
        poses = [np.asarray(p, dtype=float) for p in poses]
        if not np.array_equal(poses[-1], self.goal):
            poses.append(self.goal)
        ok, _, info = self.pose_valid(poses[0])
        if not ok:
            return None
        segments = [[(poses[0], info)]]
        for a, b in zip(poses[:-1], poses[1:]):
            if np.array_equal(a, b):
                continue
            edge = self.edge(a, b)
            if edge is None:
                return None
            segments.append(edge)
        return segments

    # --- what OMPL's callbacks call (the states are OMPL's SE(3) states) -----------------------------------

    def check_clock(self) -> None:
        """Raise :class:`PastDeadline` past :attr:`hard_deadline`."""
        if self.hard_deadline is not None and time.perf_counter() > self.hard_deadline:
            raise PastDeadline

    def state_valid(self, state) -> bool:
        """OMPL's validity checker: the state projected in place (with ``project``), then our node check."""
        self.check_clock()
        pose = self.refine_state(state)
        return pose is not None and bool(self.pose_valid(pose)[0])

    def motion_valid(self, state_a, state_b) -> bool:
        """OMPL's motion validator: ``state_b`` projected in place, then our edge ``state_a`` -> ``state_b``."""
        self.check_clock()
        self.motion_checks += 1
        b = self.refine_state(state_b)
        return b is not None and self.edge(state_pose(state_a), b) is not None

    def refine_state(self, state) -> np.ndarray | None:
        pose = state_pose(state)
        refined = self.refine(pose)
        if refined is not None and refined is not pose and not np.array_equal(refined, pose):
            set_state(state, refined)
        return refined


def state_pose(state) -> np.ndarray:
    """An OMPL SE(3) state as our pose ``[x, y, z, qw, qx, qy, qz]``."""
    rotation = state.rotation()
    return np.array([state.getX(), state.getY(), state.getZ(), rotation.w, rotation.x, rotation.y, rotation.z])


def set_state(state, pose: np.ndarray) -> None:
    """Write our pose into an OMPL SE(3) state."""
    state.setXYZ(float(pose[0]), float(pose[1]), float(pose[2]))
    rotation = state.rotation()
    rotation.w, rotation.x, rotation.y, rotation.z = (float(v) for v in pose[3:7])


@functools.lru_cache(maxsize=1)
def _classes() -> SimpleNamespace:
    """OMPL's classes with our callbacks (defined once OMPL is imported)."""
    base, geometric, util = import_ompl()

    class MotionValidator(base.MotionValidator):
        def __init__(self, si, problem: CrustProblem):
            super().__init__(si)
            self.problem = problem

        def checkMotion(self, s1, s2):  # noqa: N802 (OMPL's name)
            return self.problem.motion_valid(s1, s2)

    class ValidStateSampler(base.ValidStateSampler):
        def __init__(self, si, problem: CrustProblem):
            super().__init__(si)
            self.problem = problem
            self.setName("crust projection")

        def sample(self, state):
            self.problem.check_clock()
            return self._write(state, self.problem.sample_valid(attempts=self.getNrAttempts()))

        def sampleNear(self, state, near, distance):  # noqa: N802 (OMPL's name)
            self.problem.check_clock()
            pose = self.problem.sample_valid(state_pose(near), distance, attempts=self.getNrAttempts())
            return self._write(state, pose)

        @staticmethod
        def _write(state, pose) -> bool:
            if pose is None:
                return False
            set_state(state, pose)
            return True

    class Goal(base.GoalSampleableRegion):
        def __init__(self, si, problem: CrustProblem):
            super().__init__(si)
            self.problem = problem
            self.setThreshold(GOAL_THRESHOLD)

        def sampleGoal(self, state):  # noqa: N802 (OMPL's name)
            set_state(state, self.problem.goal)

        def maxSampleCount(self):  # noqa: N802 (OMPL's name)
            return 1

        def distanceGoal(self, state):  # noqa: N802 (OMPL's name)
            self.problem.check_clock()
            return self.problem.goal_distance(state_pose(state))

    return SimpleNamespace(base=base, geometric=geometric, util=util, MotionValidator=MotionValidator,
                           ValidStateSampler=ValidStateSampler, Goal=Goal)


def ompl_setup(problem: CrustProblem, start: np.ndarray) -> SimpleNamespace:
    """OMPL's space information and problem definition for ``problem`` from ``start`` (see the module
    docstring): ``.si``, ``.pdef``, ``.goal``, ``.space`` and the OMPL modules ``.base``, ``.geometric``, ``.util``."""
    ompl = _classes()
    base = ompl.base
    space = base.SE3StateSpace()
    bounds = base.RealVectorBounds(3)
    low = np.minimum(problem.sampler.low, np.minimum(start[:3], problem.goal[:3]))
    high = np.maximum(problem.sampler.high, np.maximum(start[:3], problem.goal[:3]))
    for i in range(3):
        bounds.setLow(i, float(low[i]))
        bounds.setHigh(i, float(high[i]))
    space.setBounds(bounds)
    space.setSubspaceWeight(1, 2.0 * problem.settings.rotation_weight)  # OMPL's SO(3) distance: half the angle
    si = base.SpaceInformation(space)
    si.setStateValidityChecker(problem.state_valid)
    si.setMotionValidator(ompl.MotionValidator(si, problem))
    if problem.project:
        sampler_class = ompl.ValidStateSampler
        si.setValidStateSamplerAllocator(lambda information: sampler_class(information, problem))
    si.setup()
    start_state = si.allocState()
    set_state(start_state, start)
    pdef = base.ProblemDefinition(si)
    pdef.addStartState(start_state)
    goal = ompl.Goal(si, problem)
    pdef.setGoal(goal)
    objective = base.PathLengthOptimizationObjective(si)
    objective.setCostThreshold(base.Cost(float("inf")))  # any solution is good enough: stop at the first
    pdef.setOptimizationObjective(objective)
    return SimpleNamespace(si=si, pdef=pdef, goal=goal, space=space, base=base, geometric=ompl.geometric,
                           util=ompl.util)
