"""The object-motion RRT on a toy world with no physics: poses on the plane z = 0, turning about z only,
inside the unit square, with a wall at x in [0.45, 0.55] that has one gap at y in [0.4, 0.6]. The start
and goal sit low on either side, so the straight line between them hits the wall. On a 1-D line, the
order each checked edge is shown to the motion hook in."""

import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mjcplan.errors import ParameterError
from mjcplan.poses import make_pose, rotation_angle
from mjcplan.planning.rrt import RRT, RRTLimits, RRTSettings

WALL = (0.45, 0.55)
GAP = (0.4, 0.6)
START = make_pose([0.1, 0.1, 0.0], Rotation.from_rotvec([0, 0, 0.3]))
GOAL = make_pose([0.9, 0.1, 0.0], Rotation.from_rotvec([0, 0, -1.0]))
SETTINGS = RRTSettings(max_translation_step=0.05, goal_translation_tolerance=0.08, rotation_weight=0.1)
FAST = RRTLimits(max_iterations=3000, smoothing_iterations=50, max_time=20.0)


def planar(pose: np.ndarray) -> bool:
    """On the plane, turned about z only (qx = qy = 0)."""
    return abs(pose[2]) < 1e-9 and abs(pose[4]) < 1e-9 and abs(pose[5]) < 1e-9


def free(pose: np.ndarray) -> tuple[bool, str]:
    x, y = pose[0], pose[1]
    if not planar(pose):
        return False, "off the plane"
    if not (0.0 <= x <= 1.0 and 0.0 <= y <= 1.0):
        return False, "outside"
    if WALL[0] <= x <= WALL[1] and not GAP[0] <= y <= GAP[1]:
        return False, "wall"
    return True, ""


class PlaneSampler:
    def sample(self, rng):
        return make_pose([rng.uniform(0, 1), rng.uniform(0, 1), 0.0], Rotation.from_rotvec([0, 0, rng.uniform(-np.pi, np.pi)]))

    def refine(self, pose, rng):
        return pose


class Checker:
    """The validity function, remembering every pose it was asked about."""

    def __init__(self, delay: float = 0.0):
        self.seen: set[bytes] = set()
        self.delay = delay

    def __call__(self, pose):
        if self.delay:
            time.sleep(self.delay)
        self.seen.add(np.asarray(pose, dtype=float).tobytes())
        ok, reason = free(pose)
        return ok, reason, {"x": float(pose[0])}


def plan(seed=0, settings=SETTINGS, limits=FAST, start=START, goal=GOAL, checker=None):
    checker = checker or Checker()
    result = RRT(PlaneSampler(), checker, settings, limits).plan(start, goal, seed=seed)
    return result, checker


@pytest.mark.parametrize("settings", [
    SETTINGS,
    RRTSettings(**{**SETTINGS.__dict__, "steer": "linear"}),
    RRTSettings(**{**SETTINGS.__dict__, "bidirectional": False, "goal_bias": 0.2}),
], ids=["connect-screw", "connect-linear", "single-tree"])
def test_it_finds_a_path_through_the_gap_and_every_pose_on_it_was_checked_and_valid(settings):
    result, checker = plan(settings=settings)
    assert result.success, result.reason
    path = result.path
    np.testing.assert_array_equal(path[0], START)
    np.testing.assert_allclose(path[-1], GOAL, atol=1e-12)
    assert all(free(pose)[0] for pose in path)
    assert all(pose.tobytes() in checker.seen for pose in path)  # nothing returned unchecked
    assert [info["x"] for info in result.infos] == [float(p[0]) for p in path]  # each pose's own info
    # Consecutive poses within the edge resolutions: the wall cannot be jumped between two checks.
    assert np.linalg.norm(np.diff(path[:, :3], axis=0), axis=1).max() <= settings.edge_translation_resolution + 1e-12
    assert max(rotation_angle(a, b) for a, b in zip(path[:-1], path[1:])) <= settings.edge_rotation_resolution + 1e-12
    crossing = path[np.abs(path[:, 0] - 0.5) < 0.05]
    assert len(crossing) and (crossing[:, 1] >= GAP[0]).all() and (crossing[:, 1] <= GAP[1]).all()
    assert 0 < result.iterations <= FAST.max_iterations and result.nodes >= 2


def test_same_seed_same_path_other_seed_other_path():
    first, second, other = plan(seed=5)[0], plan(seed=5)[0], plan(seed=6)[0]
    assert first.success and other.success
    np.testing.assert_array_equal(first.path, second.path)
    assert first.iterations == second.iterations and first.rejections == second.rejections
    assert first.path.shape != other.path.shape or not np.array_equal(first.path, other.path)


def test_smoothing_shortens_the_path():
    def length(result):
        return float(np.linalg.norm(np.diff(result.path[:, :3], axis=0), axis=1).sum())

    raw = plan(seed=1, limits=RRTLimits(max_iterations=3000, smoothing_iterations=0, max_time=20.0))[0]
    smooth = plan(seed=1, limits=RRTLimits(max_iterations=3000, smoothing_iterations=300, max_time=20.0))[0]
    assert raw.success and smooth.success
    assert length(smooth) < length(raw)
    assert all(free(pose)[0] for pose in smooth.path)
    # Through the gap, the shortest path is about 0.8 + the detour up to y = 0.4 and down again.
    assert length(smooth) < 1.6


def test_try_direct_takes_a_valid_direct_edge_and_leaves_the_search_as_it_was_where_it_fails():
    direct = RRTSettings(**{**SETTINGS.__dict__, "try_direct": True})
    same_side = make_pose([0.3, 0.8, 0.0], Rotation.from_rotvec([0, 0, 1.0]))  # START -> here misses the wall
    result = plan(settings=direct, goal=same_side)[0]
    assert result.success and result.iterations == 0 and result.nodes == 2
    np.testing.assert_array_equal(result.path[-1], same_side)
    assert all(free(pose)[0] for pose in result.path)
    with_try, without = plan(seed=3, settings=direct)[0], plan(seed=3)[0]  # through the wall: the edge fails
    np.testing.assert_array_equal(with_try.path, without.path)  # no random number drawn by the try
    assert with_try.iterations == without.iterations and with_try.rejections["wall"] == without.rejections["wall"] + 1


def test_smooth_shortcuts_a_path_found_elsewhere():
    checker = Checker()
    rrt = RRT(PlaneSampler(), checker, SETTINGS, FAST)
    a, b, c = (make_pose([x, y, 0.0], Rotation.identity()) for x, y in ((0.1, 0.1), (0.3, 0.35), (0.4, 0.1)))
    segments = [[(a, checker(a)[2])]]
    for p, q in ((a, b), (b, c)):
        segments.append([(pose, checker(pose)[2]) for pose in rrt.space.edge_poses(p, q)])
    smoothed, attempts = rrt.smooth(segments, np.random.default_rng(0), 5.0)
    assert attempts >= 1 and len(smoothed) == 2  # the corner b cut: a straight to c
    np.testing.assert_array_equal(smoothed[-1][-1][0], c)


@pytest.mark.parametrize("which", ["start", "goal"])
def test_a_start_or_goal_inside_the_wall_fails_cleanly(which):
    inside = make_pose([0.5, 0.1, 0.0], Rotation.identity())
    result, checker = plan(**{which: inside})
    assert not result.success
    assert result.reason.startswith(f"{which} pose is invalid: wall")
    assert result.path.shape == (0, 7) and result.iterations == 0 and result.nodes == 0


def test_a_closed_wall_stops_at_the_iteration_limit():
    closed = RRTLimits(max_iterations=200, smoothing_iterations=0, max_time=20.0)

    class NoGap(Checker):
        def __call__(self, pose):
            ok, reason, info = super().__call__(pose)
            if ok and WALL[0] <= pose[0] <= WALL[1]:
                return False, "wall", info
            return ok, reason, info

    result, _ = plan(limits=closed, checker=NoGap())
    assert not result.success
    assert result.reason.startswith("no path (iteration limit: 200 iterations")
    assert "wall" in result.reason  # the most common rejections are named
    assert result.iterations == 200 and result.rejections["wall"] > 0  # keyed by the reason (a kind when it has one)


def test_the_time_limit_is_kept():
    slow = Checker(delay=0.002)
    limits = RRTLimits(max_iterations=10**6, smoothing_iterations=0, max_time=0.3)
    t0 = time.perf_counter()
    result, _ = plan(limits=limits, checker=slow, settings=RRTSettings(**{**SETTINGS.__dict__, "max_translation_step": 0.005}))
    elapsed = time.perf_counter() - t0
    assert not result.success and "time limit" in result.reason
    # One extension (connect steps of one edge each) may finish after the deadline: bound it generously.
    assert elapsed < 0.3 + 1.0


FULL = RRTSettings(**{**SETTINGS.__dict__, "bidirectional": False, "goal_bias": 0.0, "extend": "full",
                      "max_translation_step": 0.04})
ONE = RRTLimits(max_iterations=1, smoothing_iterations=0, max_time=20.0)


class FixedSampler(PlaneSampler):
    """Always the same sample: one iteration is one extension towards it."""

    def __init__(self, pose):
        self.pose = pose

    def sample(self, rng):
        return self.pose.copy()


def one_extension(start, goal, sample, settings=FULL):
    checker = Checker()
    return RRT(FixedSampler(sample), checker, settings, ONE).plan(start, goal, seed=0), checker


def test_full_extension_reaches_a_far_sample_in_steps_and_a_single_step_does_not():
    start, far = make_pose([0.05, 0.8, 0.0], Rotation.identity()), make_pose([0.40, 0.8, 0.0], Rotation.identity())
    goal = make_pose([0.9, 0.1, 0.0], Rotation.identity())
    result, checker = one_extension(start, goal, far)
    assert not result.success and result.iterations == 1
    assert result.nodes == 1 + 9  # 0.35 m in 4 cm steps (8 full, 1 short), the sample the last node
    assert far.tobytes() in checker.seen
    stepped, _ = one_extension(start, goal, far, RRTSettings(**{**FULL.__dict__, "extend": "step"}))
    assert stepped.nodes == 2


def test_full_extension_stops_at_the_first_invalid_pose():
    start = make_pose([0.1, 0.1, 0.0], Rotation.identity())
    beyond = make_pose([0.9, 0.1, 0.0], Rotation.identity())  # behind the wall (no gap at y = 0.1)
    goal = make_pose([0.2, 0.9, 0.0], Rotation.identity())  # far from the branch, on this side of the wall
    result, checker = one_extension(start, goal, beyond)
    assert result.nodes == 1 + 8  # x = 0.14 ... 0.42; x = 0.46 is in the wall
    assert result.rejections["wall"] == 1
    assert max(np.frombuffer(pose)[0] for pose in checker.seen) < 0.47  # nothing checked past it


@pytest.mark.parametrize("tolerance, reached", [(0.08, True), (0.03, False)])
def test_full_extension_joins_the_goal_from_a_branch_within_the_goal_tolerance(tolerance, reached):
    """A branch towards a random sample passes 5 cm from the goal: the goal is joined (by a checked edge)
    when that is within the goal tolerance, and the search goes on otherwise."""
    start, goal = make_pose([0.05, 0.75, 0.0], Rotation.identity()), make_pose([0.25, 0.70, 0.0], Rotation.identity())
    sample = make_pose([0.41, 0.75, 0.0], Rotation.identity())
    settings = RRTSettings(**{**FULL.__dict__, "goal_translation_tolerance": tolerance})
    result, checker = one_extension(start, goal, sample, settings)
    assert result.success is reached and result.iterations == 1
    if reached:
        np.testing.assert_allclose(result.path[-1], goal, atol=1e-12)
        assert all(pose.tobytes() in checker.seen for pose in result.path[1:])
        assert np.linalg.norm(np.diff(result.path[:, :3], axis=0), axis=1).max() <= FULL.edge_translation_resolution + 1e-12
        assert result.path[:, 0].max() < 0.26  # it stopped extending once the goal was joined


def test_full_extension_is_single_tree_only():
    with pytest.raises(ParameterError, match="single tree"):
        RRTSettings(extend="full")
    with pytest.raises(ParameterError, match="'step' or 'full'"):
        RRTSettings(extend="half", bidirectional=False)


class _Line:
    """A 1-D toy: poses move along x; the motion hook records the order it is shown each edge in."""

    def __init__(self):
        self.orders = []

    def sample(self, rng):
        pose = np.array([rng.uniform(0, 1), 0, 0, 1, 0, 0, 0.0])
        return pose

    def refine(self, pose, rng):
        return pose

    def validity(self, pose):
        return True, "", float(pose[0])

    def motion(self, poses, infos):
        self.orders.append([p[0] for p in poses])
        assert [p[0] for p in poses] == list(infos)  # infos travel with their poses
        return True, ""


def test_rrt_shows_each_edge_in_execution_order():
    toy = _Line()
    settings = RRTSettings(max_translation_step=0.2, goal_translation_tolerance=0.25, rotation_weight=0.1)
    rrt = RRT(toy, toy.validity, settings, RRTLimits(max_iterations=200, smoothing_iterations=0), motion=toy.motion)
    start, goal = np.array([0, 0, 0, 1, 0, 0, 0.0]), np.array([1, 0, 0, 1, 0, 0, 0.0])
    result = rrt.plan(start, goal, seed=0)
    assert result.success and toy.orders
    # The path runs start -> goal; each checked edge, shown in execution order, is a stretch of it
    # walked in the same sense.
    xs = result.path[:, 0]
    assert np.all(np.diff(xs) > 0)
    for order in toy.orders:
        assert np.all(np.diff(order) != 0)
    final = [o for o in toy.orders if set(np.round(o, 9)) <= set(np.round(np.r_[0.0, xs], 9)) and len(o) > 1]
    assert final and all(np.all(np.diff(o) > 0) for o in final)


@pytest.mark.parametrize("field, value", [("goal_bias", 1.5), ("goal_bias", -0.1), ("connect", 0), ("connect", 2.5),
                                          ("max_translation_step", 0.0), ("max_rotation_step", float("nan")),
                                          ("edge_translation_resolution", -1.0), ("rotation_weight", "0.3"),
                                          ("goal_rotation_tolerance", float("inf")), ("smoothing_patience", -1),
                                          ("steer", "spline")])
def test_settings_out_of_range_are_refused_naming_the_field(field, value):
    with pytest.raises(ParameterError, match=f"RRTSettings.{field}"):
        RRTSettings(**{field: value})
