"""The crust problem behind OMPL's interfaces (mjcplan.planning.ompl_problem) on the upright cabinet at a
1.5 cm crust: without OMPL, the problem's answers are our checks (node, edge with kinetic friction, goal,
path); with OMPL (skipped where it is not installed), OMPL's validity checker answers as our node check on
random poses, OMPL's distance is our metric, its motion validator is the RRT's edge check, the projection
moves an off-crust state onto the crust in place, and the valid-state sampler's states pass our node check.
Planner and smoothing names are checked in one line, also where OMPL does not import."""

import sys
import time
from collections import Counter

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mjcplan.contact.crust import CONTACT, classify
from mjcplan.errors import ParameterError
from mjcplan.planning.constraints import ObjectMotionValidity
from mjcplan.planning.ompl_problem import (
    CrustProblem,
    PastDeadline,
    check_planner,
    check_projection,
    check_smoothing,
    planner_range,
)
from mjcplan.planning.pipeline import scene_candidates
from mjcplan.planning.rrt import RRTSettings, _edge_valid
from mjcplan.planning.samplers import SAMPLERS
from mjcplan.planning.space import PoseSpace
from mjcplan.poses import make_pose, rotation, screw_interpolate

THICKNESS = 0.015


@pytest.fixture(scope="module")
def parts(scenes):
    scene = scenes["cabinet_upright"]
    grasp = scene_candidates(scene)[0].grasp
    validity = ObjectMotionValidity(scene, grasp.tcp_in_object, THICKNESS, grasp_width=grasp.width, grasp_depth=grasp.depth)
    sampler, settings = SAMPLERS["project"](scene, THICKNESS, grasp.tcp_in_object)
    return scene, validity, sampler, settings


def problem(parts, project=False) -> CrustProblem:
    scene, validity, sampler, settings = parts
    return CrustProblem(validity, validity.motion, sampler, settings, scene.goal_pose, np.random.default_rng(0), project)


def random_poses(scene, n: int, seed: int) -> list:
    """Poses along the start-goal screw, moved by up to 2 cm and turned by up to 3°: some in the crust, some not."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        pose = screw_interpolate(scene.start_pose, scene.goal_pose, rng.random())
        turn = Rotation.from_rotvec(np.radians(3.0) * rng.uniform(-1, 1, 3) / np.sqrt(3))
        out.append(make_pose(pose[:3] + rng.uniform(-0.02, 0.02, 3), turn * rotation(pose)))
    return out


def test_the_problem_answers_with_our_node_and_edge_checks(parts):
    scene, validity, _, settings = parts
    crust = problem(parts)
    poses = random_poses(scene, 40, seed=1)
    answers = [crust.pose_valid(p)[0] for p in poses]
    assert answers == [validity(p)[0] for p in poses]
    assert 5 < sum(answers) < 35  # both kinds were asked
    assert crust.rejections and sum(crust.rejections.values()) == answers.count(False)  # by kind, once per pose
    # Edges: the RRT's own check (every pose, then kinetic friction in this order) decides the same.
    space = PoseSpace.from_settings(settings)
    valid = [p for p, ok in zip(poses, answers) if ok]
    pairs = [(scene.start_pose, scene.goal_pose)] + list(zip(valid[:-1], valid[1:]))[:8]
    for a, b in pairs:
        expected = _edge_valid(a, b, validity, space, Counter(), motion=validity.motion, a_info=validity(a)[2])
        edge = crust.edge(a, b)
        assert (edge is None) == (expected is None)
        assert edge is crust.edge(a, b)  # remembered per ordered pair
        if edge is not None:
            np.testing.assert_array_equal([p for p, _ in edge], [p for p, _ in expected])
    assert crust.edge(scene.start_pose, scene.goal_pose) is not None  # the cabinet's direct screw holds


def test_goal_distance_is_zero_where_our_rrt_would_close_the_path(parts):
    scene, _, _, settings = parts
    crust = problem(parts)
    assert crust.goal_distance(scene.goal_pose) == 0.0
    near = PoseSpace.from_settings(settings).edge_poses(scene.start_pose, scene.goal_pose)[-2]  # on the valid edge
    assert crust.goal_distance(near) == 0.0
    far = scene.start_pose
    assert crust.goal_distance(far) == pytest.approx(PoseSpace.from_settings(settings).distance(far[None], scene.goal_pose)[0])
    lifted = near.copy()
    lifted[2] += 0.03  # within the goal tolerance (5 cm, 10°), but off the crust: its edge to the goal fails
    assert crust.goal_distance(lifted) > 0.0


def test_segments_join_a_path_with_checked_edges_and_end_at_the_goal(parts):
    scene, _, _, _ = parts
    crust = problem(parts)
    segments = crust.segments([scene.start_pose])  # the goal is joined where the path ends before it
    assert len(segments) == 2 and np.array_equal(segments[0][0][0], scene.start_pose)
    assert np.array_equal(segments[-1][-1][0], scene.goal_pose)
    assert all(info is not None for segment in segments for _, info in segment)
    lifted = scene.start_pose.copy()
    lifted[2] += 0.1
    assert crust.segments([scene.start_pose, lifted, scene.goal_pose]) is None


def test_the_projection_moves_a_pose_onto_the_crust_and_samples_are_valid(parts):
    scene, validity, _, _ = parts
    lifted = scene.start_pose.copy()
    lifted[2] += 0.03
    assert problem(parts).refine(lifted) is lifted  # without project: as it is
    crust = problem(parts, project=True)
    moved = crust.refine(lifted)
    assert classify(scene, moved, THICKNESS).status == CONTACT
    for pose in [crust.sample_valid() for _ in range(3)] + [crust.sample_valid(scene.start_pose, 0.05)]:
        assert pose is not None and validity(pose)[0]


def test_planner_and_smoothing_names_are_checked_in_one_line(monkeypatch):
    assert check_planner("rrt") == "rrt"
    for bad in ("astar", None, "RRTConnect"):
        with pytest.raises(ParameterError, match="unknown planner .* use 'rrt' .*'ompl:NAME'"):
            check_planner(bad)
    with pytest.raises(ParameterError, match="unknown smoothing 'spline'"):
        check_smoothing("spline", "rrt")
    with pytest.raises(ParameterError, match="needs an OMPL planner"):
        check_smoothing("ompl", "rrt")
    with pytest.raises(ParameterError, match="lazily.*sampler='uniform'"):
        check_projection("ompl:LBKPIECE1", "project")
    check_projection("ompl:LBKPIECE1", "uniform")
    check_projection("ompl:KPIECE1", "project")
    monkeypatch.setitem(sys.modules, "ompl", None)  # as if OMPL were not installed
    with pytest.raises(ParameterError, match=r"OMPL's Python bindings.*pip install 'mjcplan\[ompl\]'") as err:
        check_planner("ompl:RRTConnect")
    assert "\n" not in str(err.value)


def test_past_the_hard_deadline_the_callbacks_stop_the_planner(parts):
    crust = problem(parts)
    crust.check_clock()  # no deadline: nothing
    crust.hard_deadline = time.perf_counter() - 1.0
    with pytest.raises(PastDeadline):
        crust.check_clock()
    with pytest.raises(PastDeadline):
        crust.motion_valid(None, None)  # before it reads a state


def test_the_planner_step_keeps_within_both_of_our_step_bounds():
    settings = RRTSettings(rotation_weight=0.5)
    step = planner_range(settings)
    assert step == pytest.approx(min(0.03, 0.5 * np.radians(6.0)))
    assert step <= settings.max_translation_step and step / settings.rotation_weight <= settings.max_rotation_step


# --- OMPL's side (skipped where OMPL is not installed) ------------------------------------------------------


@pytest.fixture(scope="module")
def ompl_parts(parts):
    pytest.importorskip("ompl")
    return parts


def states(setup, poses):
    from mjcplan.planning.ompl_problem import set_state

    out = []
    for pose in poses:
        state = setup.si.allocState()
        set_state(state, pose)
        out.append(state)
    return out


def test_ompl_validity_checker_answers_as_our_node_check_on_random_poses(ompl_parts):
    from mjcplan.planning.ompl_problem import ompl_setup, state_pose

    scene, validity, _, _ = ompl_parts
    setup = ompl_setup(problem(ompl_parts), scene.start_pose)
    poses = random_poses(scene, 60, seed=2)
    answers = [setup.si.isValid(s) for s in states(setup, poses)]
    assert answers == [validity(p)[0] for p in poses]
    assert 5 < sum(answers) < 55
    assert all(np.array_equal(state_pose(s), p) for s, p in zip(states(setup, poses), poses))  # states round-trip


def test_ompl_distance_is_our_metric_and_its_motion_validator_our_edge_check(ompl_parts):
    from mjcplan.planning.ompl_problem import ompl_setup

    scene, validity, _, settings = ompl_parts
    setup = ompl_setup(problem(ompl_parts), scene.start_pose)
    space = PoseSpace.from_settings(settings)
    poses = random_poses(scene, 12, seed=3) + [scene.start_pose, scene.goal_pose]
    ompl_states = states(setup, poses)
    for i in range(len(poses) - 1):
        expected = space.distance(poses[i][None], poses[i + 1])[0]
        assert setup.si.distance(ompl_states[i], ompl_states[i + 1]) == pytest.approx(expected, abs=1e-6)
    valid = [(p, s) for p, s in zip(poses, ompl_states) if validity(p)[0]]
    for (a, sa), (b, sb) in list(zip(valid[:-1], valid[1:])) + [(valid[-2], valid[-1])]:
        expected = _edge_valid(a, b, validity, space, Counter(), motion=validity.motion, a_info=validity(a)[2])
        assert setup.si.checkMotion(sa, sb) == (expected is not None)


def test_ompl_sees_our_projection_in_place_and_our_valid_state_sampler(ompl_parts):
    from mjcplan.planning.ompl_problem import ompl_setup, state_pose

    scene, validity, sampler, _ = ompl_parts
    setup = ompl_setup(problem(ompl_parts, project=True), scene.start_pose)
    lifted = scene.start_pose.copy()
    lifted[2] += 0.03
    assert not validity(lifted)[0]
    (state,) = states(setup, [lifted])
    assert setup.si.isValid(state)  # moved onto the crust, in the state OMPL holds
    np.testing.assert_array_equal(state_pose(state), sampler.refine(lifted, np.random.default_rng(0)))
    valid_sampler = setup.si.allocValidStateSampler()
    (drawn,) = states(setup, [scene.start_pose])
    for _ in range(3):
        assert valid_sampler.sample(drawn)
        assert validity(state_pose(drawn))[0]
