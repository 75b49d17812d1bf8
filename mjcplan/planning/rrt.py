"""RRT over object poses (SE(3)), knowing nothing of contact or force (OMPL's split: the planner asks a
sampler and a validity checker).

- ``sampler.sample(rng)`` draws a random pose; ``sampler.refine(pose, rng)`` may move a steered pose
  before it is checked (the crust projection) or return ``None`` to drop it;
- ``validity(pose)`` returns ``(ok, reason, info)``; ``info`` is stored with the node; ``reason`` is
  anything printable, and when it has a ``kind`` (a :class:`~mjcplan.outcomes.Rejection`) the result's
  ``rejections`` counter is keyed by that kind (else by the reason itself);
- ``motion(poses, infos)``, optional, returns ``(ok, reason)`` for a whole edge whose poses each passed
  ``validity``: ``poses`` (with their ``infos``) in the order the path will execute them, the edge's
  start included. A tree grown from the goal executes its edges backwards, so they are passed reversed
  (a check of consecutive pairs, such as kinetic friction against the motion, needs the direction);
- poses are compared, steered and joined by edges in the object-pose space (:class:`~mjcplan.planning.space.PoseSpace`,
  built from these settings): an edge is valid when every pose on it is;
- by default two trees grow, from the start and from the goal (RRT-Connect, Kuffner and LaValle 2000):
  one steps towards a sample, the other greedily (``connect`` steps at most) towards the new node, and
  they swap; with ``bidirectional=False`` a single tree grows from the start and, with probability
  ``goal_bias``, greedily towards the goal. A node within the goal tolerance that can see its target
  through a valid edge closes the path;
- ``extend="full"`` (single tree only) is the extension of the authors' framework (WRS,
  ``motion/probabilistic/rrt.py``): the nearest node is extended towards every target, a random sample
  as the goal, step by step until the target itself is a node or a step is invalid (each step's pose and
  its edge checked as above, so the branch keeps every check up to its first invalid step); after every
  new node within the goal tolerance of the goal, the edge to the goal is tried and, if valid, closes the
  path. ``extend="step"`` (the default) gives a random sample one step;
- with ``try_direct`` the edge from start to goal is tried first and, when valid, is the path (no tree);
- shortcut smoothing: up to ``smoothing_iterations`` random pairs on the path are joined by a direct edge
  when that edge is valid (the same checks); it stops early after ``smoothing_patience`` attempts in a row
  that shortened nothing (``None``: all ``smoothing_iterations``, the paper's). A path of n waypoints has
  n(n-1)/2 pairs and each accepted shortcut removes waypoints, so once a run of attempts fails, the rest
  rarely finds more: the length given up is in ``benchmarks/results/components.md``;
- the result's ``path`` is every checked pose along the final edges, so every pose returned was checked
  and consecutive poses differ by at most the edge resolutions.

Limits default to the paper's: 10000 iterations, 350 smoothing iterations, 100 s. Seeded and reproducible.
The result's ``status`` (:class:`~mjcplan.outcomes.RRTStatus`) says how the run ended; ``cause`` is the
start's or goal's rejection when one of them is invalid.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

import numpy as np

from mjcplan.errors import ParameterError
from mjcplan.outcomes import RejectionKind, RRTStatus
from mjcplan.planning.space import PoseSpace
from mjcplan.planning.tree import SearchTree
from mjcplan.poses import rotation_angle


@dataclass(frozen=True)
class RRTLimits:
    max_iterations: int = 10000
    smoothing_iterations: int = 350
    max_time: float = 100.0  # s, finite: a limit that bounds nothing is refused

    def __post_init__(self):
        from mjcplan.errors import check_int, check_number

        check_int(self.max_iterations, "RRTLimits.max_iterations", minimum=1)
        check_int(self.smoothing_iterations, "RRTLimits.smoothing_iterations", minimum=0)
        check_number(self.max_time, "RRTLimits.max_time", minimum=0, inclusive=False,
                     what="a finite number of seconds > 0")


@dataclass(frozen=True)
class RRTSettings:
    goal_bias: float = 0.1
    connect: int = 50  # greedy steps towards a goal sample
    max_translation_step: float = 0.03  # m
    max_rotation_step: float = np.radians(6.0)  # rad
    # 10 % under the path's spacing bounds (1 cm, 2 deg): the slack lets the pipeline lower each pose
    # onto its support by a slightly different amount without breaking the bounds.
    edge_translation_resolution: float = 0.009  # m
    edge_rotation_resolution: float = np.radians(1.8)  # rad
    goal_translation_tolerance: float = 0.05  # m: how close a node must be before the goal edge is tried
    goal_rotation_tolerance: float = np.radians(10.0)
    rotation_weight: float = 0.3  # m per rad in the metric
    bidirectional: bool = True  # RRT-Connect; False: a single tree from the start with goal bias
    steer: str = "screw"  # "screw" | "linear" (see the module docstring)
    # "step": a random sample gets one step, a goal sample up to ``connect`` steps; "full" (single tree only,
    # the authors' WRS RRT): every sample is extended towards all the way, and any new node near the goal
    # tries the goal edge (see the module docstring).
    extend: str = "step"
    smoothing_patience: int | None = 30  # shortcut attempts in a row without a gain before smoothing stops
    # Try the edge start -> goal before any tree grows (a roadmap planner such as OMPL's PRM does, joining
    # start and goal to their neighbours); the project sampler's settings (ours) turn it on, the paper's not.
    try_direct: bool = False

    def __post_init__(self):
        from mjcplan.errors import check_int, check_number, short

        check_number(self.goal_bias, "RRTSettings.goal_bias", 0.0)
        if self.goal_bias > 1.0:
            raise ParameterError(f"RRTSettings.goal_bias is a probability in [0, 1], got {self.goal_bias!r}")
        check_int(self.connect, "RRTSettings.connect", minimum=1)
        for name in ("max_translation_step", "max_rotation_step", "edge_translation_resolution", "edge_rotation_resolution"):
            check_number(getattr(self, name), f"RRTSettings.{name}", 0.0, inclusive=False)
        for name in ("goal_translation_tolerance", "goal_rotation_tolerance", "rotation_weight"):
            check_number(getattr(self, name), f"RRTSettings.{name}", 0.0)
        if self.smoothing_patience is not None:
            check_int(self.smoothing_patience, "RRTSettings.smoothing_patience", minimum=0)
        for name, choices in (("steer", ("screw", "linear")), ("extend", ("step", "full"))):
            if not isinstance(getattr(self, name), str) or getattr(self, name) not in choices:
                raise ParameterError(f"RRTSettings.{name} must be {' or '.join(map(repr, choices))}, got {short(getattr(self, name))}")
        if self.extend == "full" and self.bidirectional:
            raise ParameterError("RRTSettings.extend='full' grows a single tree: set bidirectional=False")


class Sampler(Protocol):
    def sample(self, rng: np.random.Generator) -> np.ndarray: ...

    def refine(self, pose: np.ndarray, rng: np.random.Generator) -> np.ndarray | None: ...


Validity = Callable[[np.ndarray], "tuple[bool, str, Any]"]
Motion = Callable[[list, list], "tuple[bool, str]"]


@dataclass
class RRTResult:
    success: bool
    reason: str
    path: np.ndarray  # (N, 7) every checked pose along the final edges
    infos: list  # validity info of each path pose
    iterations: int
    nodes: int
    time_search: float
    time_smoothing: float
    rejections: Counter = field(default_factory=Counter)  # by rejection kind (or reason)
    status: RRTStatus = RRTStatus.SUCCESS
    cause: Any = None  # the start's or goal's rejection (START_INVALID, GOAL_INVALID)
    smoothing_attempts: int = 0  # shortcut attempts made (at most smoothing_iterations)


def _key(reason):
    """The rejection counter's key: the reason's kind when it has one."""
    return getattr(reason, "kind", reason)


class _Deadline:
    def __init__(self, seconds: float):
        self.end = time.perf_counter() + seconds

    def passed(self) -> bool:
        return time.perf_counter() > self.end


def _coarse_to_fine(n: int) -> list[int]:
    """Indices 0..n-1, the middle first, then the quarters, ...: a bad edge is usually bad in its middle,
    so checking in this order rejects it after few checks."""
    order, seen = [], set()
    step = 1 << max(0, (n - 1).bit_length())
    while step >= 1:
        for i in range(step - 1, n, step):
            if i not in seen:
                seen.add(i)
                order.append(i)
        step //= 2
    return order


def _edge_valid(a, b, validity, space: PoseSpace, rejections, end_info=None, motion=None, a_info=None,
                reverse=False) -> list | None:
    """The (pose, info) list of a valid edge a -> b (a excluded), or None. ``end_info``: b is already
    known valid with this info (it is not checked again). With ``motion`` the whole edge, ``a`` (with
    ``a_info``) first, is checked too, in execution order: reversed when ``reverse``."""
    poses = space.edge_poses(a, b)
    infos = [None] * len(poses)
    order = _coarse_to_fine(len(poses))
    if end_info is not None:
        infos[-1] = end_info
        order = [i for i in order if i != len(poses) - 1]
    for i in order:
        ok, reason, info = validity(poses[i])
        if not ok:
            rejections[_key(reason)] += 1
            return None
        infos[i] = info
    if motion is not None:
        sequence, sequence_infos = [a] + poses, [a_info] + infos
        if reverse:
            sequence, sequence_infos = sequence[::-1], sequence_infos[::-1]
        ok, reason = motion(sequence, sequence_infos)
        if not ok:
            rejections[_key(reason)] += 1
            return None
    return list(zip(poses, infos))


class RRT:
    """See the module docstring."""

    def __init__(self, sampler: Sampler, validity: Validity, settings: RRTSettings = RRTSettings(),
                 limits: RRTLimits = RRTLimits(), progress: Callable[[int, int], None] | None = None,
                 motion: Motion | None = None):
        self.sampler = sampler
        self.validity = validity
        self.motion = motion
        self.settings = settings
        self.space = PoseSpace.from_settings(settings)  # metric, steering, edges
        self.limits = limits
        self.progress = progress

    def _extend(self, tree: SearchTree, target: np.ndarray, rng, rejections, steps: int, clock=None):
        """Grow ``tree`` towards ``target`` by up to ``steps`` steps; return the last node added (or -1)
        and whether it reached ``target`` (within the goal tolerance, with a valid last edge). A connect
        (many steps, each an edge of kinetic force checks: 0.2 s on the unload) stops at ``clock``'s
        deadline, so that the search's limit is not overrun by one iteration's connect."""
        s = self.settings
        near = int(np.argmin(self.space.distance(tree.nodes[: tree.count], target)))
        last = -1
        for step in range(steps):
            if step and clock is not None and clock.passed():
                break
            current = tree.nodes[near]
            if (np.linalg.norm(current[:3] - target[:3]) < s.goal_translation_tolerance
                    and rotation_angle(current, target) < s.goal_rotation_tolerance):
                edge = _edge_valid(current, target, self.validity, self.space, rejections, motion=self.motion,
                                   a_info=tree.edges[near][-1][1], reverse=not tree.forward)
                if edge is not None:
                    return tree.add(target.copy(), near, edge), True
            proposal = self.sampler.refine(self.space.steer(current, target), rng)
            if proposal is None:
                rejections[RejectionKind.PROJECTION] += 1
                break
            ok, reason, info = self.validity(proposal)
            if not ok:
                rejections[_key(reason)] += 1
                break
            edge = _edge_valid(current, proposal, self.validity, self.space, rejections, end_info=info, motion=self.motion,
                               a_info=tree.edges[near][-1][1], reverse=not tree.forward)
            if edge is None:
                break
            near = last = tree.add(proposal, near, edge)
        return last, False

    def _near(self, pose: np.ndarray, target: np.ndarray) -> bool:
        s = self.settings
        return bool(np.linalg.norm(pose[:3] - target[:3]) < s.goal_translation_tolerance
                    and rotation_angle(pose, target) < s.goal_rotation_tolerance)

    def _extend_full(self, tree: SearchTree, target: np.ndarray, goal: np.ndarray, rng, rejections, clock=None):
        """Grow ``tree`` from its node nearest ``target`` towards it step by step until ``target`` is a node
        or a step (its pose or its edge) is invalid; after each new node within the goal tolerance, try the
        edge to ``goal``. Return the last node added (or -1) and whether ``goal`` is now a node. Stops at
        ``clock``'s deadline between steps, as :meth:`_extend` does."""
        near = int(np.argmin(self.space.distance(tree.nodes[: tree.count], target)))
        last = -1
        while last < 0 or clock is None or not clock.passed():
            current = tree.nodes[near]
            steered = self.space.steer(current, target)
            arrives = np.array_equal(steered, target)
            proposal = self.sampler.refine(steered, rng)
            if proposal is None:
                rejections[RejectionKind.PROJECTION] += 1
                break
            if np.array_equal(proposal, current):
                break  # refine undid the step: no progress
            ok, reason, info = self.validity(proposal)
            if not ok:
                rejections[_key(reason)] += 1
                break
            edge = _edge_valid(current, proposal, self.validity, self.space, rejections, end_info=info, motion=self.motion,
                               a_info=tree.edges[near][-1][1])
            if edge is None:
                break
            near = last = tree.add(proposal, near, edge)
            if np.array_equal(proposal, goal):
                return last, True
            if self._near(proposal, goal):
                goal_edge = _edge_valid(proposal, goal, self.validity, self.space, rejections, motion=self.motion, a_info=info)
                if goal_edge is not None:
                    return tree.add(goal.copy(), near, goal_edge), True
            if arrives:
                break
        return last, False

    def _search(self, start, start_info, goal, rng, clock, rejections):
        tree = SearchTree(start, start_info)
        full = self.settings.extend == "full"
        iteration = 0
        for iteration in range(1, self.limits.max_iterations + 1):
            if clock.passed():
                break
            if self.progress and iteration % 100 == 0:
                self.progress(iteration, tree.count)
            towards_goal = rng.random() < self.settings.goal_bias
            target = goal if towards_goal else self.sampler.sample(rng)
            if full:
                node, reached = self._extend_full(tree, target, goal, rng, rejections, clock)
                if reached:
                    return True, tree.segments_from_root(node), iteration, tree.count
                continue
            node, reached = self._extend(tree, target, rng, rejections, self.settings.connect if towards_goal else 1, clock)
            if reached and towards_goal:
                return True, tree.segments_from_root(node), iteration, tree.count
        return False, [], iteration, tree.count

    def _search_connect(self, start, start_info, goal, goal_info, rng, clock, rejections):
        """RRT-Connect (Kuffner and LaValle 2000): grow one tree towards a sample, the other greedily
        towards the new node, swap."""
        trees = [SearchTree(start, start_info), SearchTree(goal, goal_info, forward=False)]
        iteration = 0
        for iteration in range(1, self.limits.max_iterations + 1):
            if clock.passed():
                break
            if self.progress and iteration % 100 == 0:
                self.progress(iteration, trees[0].count + trees[1].count)
            a, b = trees[iteration % 2], trees[(iteration + 1) % 2]
            target = b.nodes[0] if rng.random() < self.settings.goal_bias else self.sampler.sample(rng)
            node, _ = self._extend(a, target, rng, rejections, 1)
            if node < 0:
                continue
            meet, reached = self._extend(b, a.nodes[node].copy(), rng, rejections, self.settings.connect, clock)
            if reached:
                # The meeting pose ends the start tree's branch; the goal tree's branch is walked back from
                # the pose after it.
                start_node, goal_node = (node, meet) if a is trees[0] else (meet, node)
                segments = trees[0].segments_from_root(start_node) + trees[1].segments_to_root(goal_node)
                return True, segments, iteration, trees[0].count + trees[1].count
        return False, [], iteration, trees[0].count + trees[1].count

    def plan(self, start: np.ndarray, goal: np.ndarray, seed: int | np.random.Generator = 0,
             deadline: float | None = None) -> RRTResult:
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        s, limits = self.settings, self.limits
        clock = _Deadline(limits.max_time if deadline is None else min(limits.max_time, deadline))
        t0 = time.perf_counter()
        rejections: Counter = Counter()
        empty = np.zeros((0, 7))
        infos = {}
        for label, pose, status in (("start", start, RRTStatus.START_INVALID), ("goal", goal, RRTStatus.GOAL_INVALID)):
            ok, reason, infos[label] = self.validity(pose)
            if not ok:
                rejections[_key(reason)] += 1
                return RRTResult(False, f"{label} pose is invalid: {reason}", empty, [], 0, 0, 0.0, 0.0, rejections,
                                 status, reason)
        start_info, goal_info = infos["start"], infos["goal"]

        direct = None
        if s.try_direct:  # draws no random number: where the edge fails, the search is the one without it
            direct = _edge_valid(start, goal, self.validity, self.space, rejections, end_info=goal_info,
                                 motion=self.motion, a_info=start_info)
        if direct is not None:
            found, segments, iteration, count = True, [[(start.copy(), start_info)], direct], 0, 2
        elif s.bidirectional:
            found, segments, iteration, count = self._search_connect(start, start_info, goal, goal_info, rng, clock, rejections)
        else:
            found, segments, iteration, count = self._search(start, start_info, goal, rng, clock, rejections)
        time_search = time.perf_counter() - t0
        if not found:
            status = RRTStatus.TIME_LIMIT if clock.passed() else RRTStatus.ITERATION_LIMIT
            top = ", ".join(f"{r} x{n}" for r, n in rejections.most_common(3))
            return RRTResult(False, f"no path ({status}: {iteration} iterations, {count} nodes; most rejected: {top})",
                             empty, [], iteration, count, time_search, 0.0, rejections, status)
        t1 = time.perf_counter()
        segments, attempts = self._smooth(segments, rng, clock)
        time_smoothing = time.perf_counter() - t1
        path, infos = [], []
        for segment in segments:
            for pose, info in segment:
                path.append(pose)
                infos.append(info)
        return RRTResult(True, "", np.array(path), infos, iteration, count, time_search, time_smoothing, rejections,
                         smoothing_attempts=attempts)

    def smooth(self, segments: list, rng: np.random.Generator, seconds: float) -> tuple[list, int]:
        """Shortcut smoothing (see the module docstring) of a path found elsewhere (an OMPL planner's), given
        as segments the way :meth:`plan` builds them, within ``seconds``; returns the segments and the
        attempts made."""
        return self._smooth(segments, rng, _Deadline(seconds))

    def _smooth(self, segments: list, rng, clock) -> tuple[list, int]:
        """Shortcut smoothing (see the module docstring); returns the segments and the attempts made.
        ``segments[0]`` is the start itself; ``segments[k][-1]`` is waypoint k."""
        patience = self.settings.smoothing_patience
        waypoints = [segment[-1][0].copy() for segment in segments]
        attempts = idle = 0
        for attempts in range(1, self.limits.smoothing_iterations + 1):
            if len(waypoints) < 3 or clock.passed() or (patience is not None and idle >= patience):
                attempts -= 1
                break
            idle += 1
            i, j = sorted(rng.choice(len(waypoints), size=2, replace=False))
            if j - i < 2:
                continue
            shortcut = _edge_valid(waypoints[i], waypoints[j], self.validity, self.space, Counter(), motion=self.motion,
                                   a_info=segments[i][-1][1])
            if shortcut is None:
                continue
            idle = 0
            waypoints = waypoints[: i + 1] + waypoints[j:]
            segments = segments[: i + 1] + [shortcut] + segments[j + 1 :]
        return segments, attempts
