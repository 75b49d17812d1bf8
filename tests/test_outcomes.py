"""The outcome types (mjcplan.outcomes) as the RRT and the crust report them: the RRT's status, the
start/goal cause, rejections counted by kind, smoothing that stops when it stops gaining; the crust status
as an enum that still reads as the contract's strings."""

import json

import numpy as np
import pytest

import mjcplan
from mjcplan.outcomes import CrustStatus, Rejection, RejectionKind, RRTStatus
from mjcplan.planning.rrt import RRT, RRTLimits, RRTSettings
from mjcplan.planning.space import PoseSpace

START = np.array([0.0, 0.5, 0, 1, 0, 0, 0])
GOAL = np.array([1.0, 0.5, 0, 1, 0, 0, 0])
SETTINGS = RRTSettings(max_translation_step=0.1, goal_translation_tolerance=0.15, rotation_weight=0.1)


class _Plane:
    """Poses in the x-y plane; a wall at 0.4 < x < 0.6 with a gap at |y| < 0.1 (rejected for REACH with
    the position as the value: every rejection's detail differs). A rejected start or goal is PENETRATING."""

    def __init__(self, wall=True, blocked=()):
        self.wall, self.blocked = wall, blocked

    def sample(self, rng):
        return np.array([rng.uniform(-0.2, 1.2), rng.uniform(-1, 1), 0, 1, 0, 0, 0])

    def refine(self, pose, rng):
        return pose

    def __call__(self, pose):
        for end in self.blocked:
            if np.allclose(pose, end):
                return False, Rejection(RejectionKind.PENETRATING, "in collision (3.0 mm deep)", 0.003), None
        x, y = pose[0], pose[1]
        if self.wall and 0.4 < x < 0.6 and abs(y) > 0.1:
            return False, Rejection(RejectionKind.REACH, f"TCP out of reach ({x:.4f}, {y:.4f})", float(x)), None
        return True, None, float(x)


def test_rejections_are_counted_by_kind_not_by_message():
    validity = _Plane()
    result = RRT(validity, validity, SETTINGS, RRTLimits(max_iterations=3000, smoothing_iterations=50)).plan(START, GOAL, seed=0)
    assert result.success and result.status == RRTStatus.SUCCESS and result.cause is None
    assert set(result.rejections) == {RejectionKind.REACH}  # one key, although every detail differs
    assert result.rejections[RejectionKind.REACH] > 5
    assert all(abs(p[1]) <= 0.1 + 1e-9 for p in result.path if 0.4 < p[0] < 0.6)  # through the gap


@pytest.mark.parametrize("which, status", [("start", RRTStatus.START_INVALID), ("goal", RRTStatus.GOAL_INVALID)])
def test_invalid_start_or_goal_says_which_and_why(which, status):
    validity = _Plane(blocked=(START,) if which == "start" else (GOAL,))
    result = RRT(validity, validity, SETTINGS, RRTLimits(max_iterations=100)).plan(START, GOAL, seed=0)
    assert not result.success and result.status == status
    assert result.cause.kind == RejectionKind.PENETRATING and result.cause.value == pytest.approx(0.003)
    assert result.reason == f"{which} pose is invalid: in collision (3.0 mm deep)"
    assert result.iterations == 0


def test_a_search_that_runs_out_says_iteration_limit_with_the_kinds():
    class Closed(_Plane):
        def __call__(self, pose):  # the wall without a gap
            if 0.4 < pose[0] < 0.6:
                return False, Rejection(RejectionKind.NO_CONTACT, f"not in contact ({pose[1]:.3f})", None), None
            return True, None, float(pose[0])

    validity = Closed()
    result = RRT(validity, validity, SETTINGS, RRTLimits(max_iterations=200)).plan(START, GOAL, seed=0)
    assert not result.success and result.status == RRTStatus.ITERATION_LIMIT and result.iterations == 200
    assert "iteration limit" in result.reason and "no contact x" in result.reason
    assert set(result.rejections) == {RejectionKind.NO_CONTACT}


def test_smoothing_stops_after_its_patience_and_the_paper_mode_runs_all():
    validity = _Plane()
    runs = {}
    for patience in (None, 5, 0):
        settings = RRTSettings(max_translation_step=0.1, goal_translation_tolerance=0.15, rotation_weight=0.1,
                               smoothing_patience=patience)
        runs[patience] = RRT(validity, validity, settings, RRTLimits(max_iterations=3000, smoothing_iterations=350)).plan(
            START, GOAL, seed=0)
    unsmoothed = RRT(validity, validity, SETTINGS, RRTLimits(max_iterations=3000, smoothing_iterations=0)).plan(START, GOAL, seed=0)
    assert runs[0].smoothing_attempts == 0
    np.testing.assert_array_equal(runs[0].path, unsmoothed.path)  # the same search: the same tree
    assert 0 < runs[5].smoothing_attempts < runs[None].smoothing_attempts
    # Patience draws the same shortcuts as the full run until it stops: never longer than unsmoothed.
    assert PoseSpace(rotation_weight=0.1).path_length(runs[5].path) <= PoseSpace(rotation_weight=0.1).path_length(unsmoothed.path) + 1e-12
    assert PoseSpace(rotation_weight=0.1).path_length(runs[None].path) <= PoseSpace(rotation_weight=0.1).path_length(runs[5].path) + 1e-12
    for run in runs.values():  # every returned pose was checked
        assert all(validity(p)[0] for p in run.path)


def test_crust_status_is_an_enum_that_reads_as_the_contract_strings(scenes):
    scene = scenes["tatami_flip"]
    state = mjcplan.classify(scene, scene.start_pose, 0.01)
    assert state.status is CrustStatus.CONTACT
    assert state.status == "contact" and f"{state.status}" == "contact" and json.dumps(state.status) == '"contact"'
    lifted = scene.start_pose.copy()
    lifted[2] += 0.05
    assert mjcplan.classify(scene, lifted, 0.01).status is CrustStatus.FREE


def test_public_classify_checks_what_the_fast_path_skips(scenes):
    scene = scenes["tatami_flip"]
    pose = scene.start_pose.copy()
    internal = mjcplan.contact.crust.crust_model(scene).classify_unchecked(pose, 0.01)
    public = mjcplan.classify(scene, pose, 0.01)
    assert public.status == internal.status and public.min_distance == internal.min_distance
    for bad, match in ((np.r_[pose[:3], 2.0, 0, 0, 0], "norm"), (np.r_[np.nan, pose[1:]], "NaN"),
                       (pose[:6], "7 numbers"), (pose.astype(np.float32) * 2, "norm")):
        with pytest.raises(mjcplan.PoseError, match=match):
            mjcplan.classify(scene, bad, 0.01)
    assert mjcplan.classify(scene, pose.tolist(), 0.01).status == "contact"  # a list takes the checked path


def test_a_peak_just_over_its_limit_does_not_read_as_the_limit():
    """50.08 of 50 N m is over, and says so: three decimals where two would print 1.00x."""
    from mjcplan.outcomes import times_limit

    assert times_limit(50.08 / 50.0) == "1.002x"
    assert times_limit(2.0) == "2.00x" and times_limit(1.16) == "1.16x"
