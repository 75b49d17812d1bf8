"""plan(planner="ompl:NAME") on the upright cabinet at the dynamic thickness (skipped where OMPL is not
installed, but for the one-line errors): an OMPL plan passes the same path checks as ours (every pose in
contact, every step balanced with kinetic friction within the payload and the grip) with either smoothing,
the rest of the pipeline runs on it (robot motion), the same seed gives the same path, an invalid goal is
reported as our RRT reports it, and an unknown planner or a missing OMPL is one line before any work."""

import sys
import time

import numpy as np
import pytest
from conftest import goal_moved
from test_path_limits import path_violations  # our plans' path checks, the same function

import mjcplan
from mjcplan.errors import ParameterError
from mjcplan.outcomes import RejectionKind, RRTStatus

LIMITS = mjcplan.RRTLimits(max_time=60.0)
PLANNER = "ompl:KPIECE1"  # plans the cabinet in about 0.2 s with our projection


@pytest.fixture(scope="module")
def scene(scenes):
    return scenes["cabinet_upright"]


@pytest.mark.parametrize("smoothing", ["ours", "ompl"])
def test_an_ompl_plan_passes_the_same_path_checks_as_ours(scene, smoothing):
    pytest.importorskip("ompl")
    plan = mjcplan.plan(scene, seed=0, limits=LIMITS, planner=PLANNER, smoothing=smoothing, optimise_motion=smoothing == "ours")
    assert plan.success, plan.reason
    assert plan.stats["planner"] == PLANNER and plan.stats["smoothing"] == smoothing
    assert plan.stats["executed_infeasible"] == 0
    violations, forces = path_violations(scene, plan)
    assert violations == []
    np.testing.assert_allclose(forces, plan.hand_forces, atol=1e-4)
    assert np.array_equal(plan.object_path[0], scene.start_pose)
    if smoothing == "ours":  # the rest of the pipeline on the OMPL path: the torque-limited robot motion
        assert plan.robot_trajectory is not None and plan.robot_trajectory.success, plan.robot_trajectory.reason


def test_the_same_seed_plans_the_same_path(scene):
    pytest.importorskip("ompl")
    a, b, c = (mjcplan.plan(scene, seed=seed, limits=LIMITS, planner=PLANNER, optimise_motion=False) for seed in (1, 2, 1))
    assert a.success and b.success and c.success
    assert np.array_equal(a.object_path, c.object_path)  # OMPL reseeded from the grasp's stream
    assert a.stats["iterations"] == c.stats["iterations"] and a.stats["nodes"] == c.stats["nodes"]


def test_an_invalid_goal_is_reported_as_our_rrt_reports_it(scene):
    pytest.importorskip("ompl")
    floating = goal_moved(scene, dz=0.3)
    ours = mjcplan.plan(floating, limits=LIMITS, optimise_motion=False)
    theirs = mjcplan.plan(floating, limits=LIMITS, optimise_motion=False, planner="ompl:RRTConnect")
    assert not theirs.success and theirs.reason == ours.reason
    attempt = theirs.attempts[0]
    assert attempt.status == RRTStatus.GOAL_INVALID and attempt.kind == RejectionKind.NO_CONTACT
    assert len(theirs.attempts) == len(ours.attempts)  # no grasp changes it: the loop stops as with ours


def test_a_planner_past_its_time_limit_is_stopped_from_our_callbacks(scene):
    """A planner that ignores its termination condition (AORRTC's own simplification makes a full pass of
    OMPL's simplifier whatever the time left: on the cabinet minutes past a 5 s limit) is stopped from the
    first callback after the grace; here the time limit has passed before the planner starts."""
    pytest.importorskip("ompl")
    from mjcplan.planning.ompl_planner import OVERRUN_GRACE, _solve
    from mjcplan.planning.ompl_problem import CrustProblem, ompl_setup
    from mjcplan.planning.pipeline import scene_candidates
    from mjcplan.planning.samplers import SAMPLERS

    grasp = scene_candidates(scene)[0].grasp
    validity = mjcplan.planning.constraints.ObjectMotionValidity(scene, grasp.tcp_in_object, "dynamic", grasp_width=grasp.width,
                                                                  grasp_depth=grasp.depth)
    sampler, settings = SAMPLERS["project"](scene, "dynamic", grasp.tcp_in_object)
    problem = CrustProblem(validity, validity.motion, sampler, settings, scene.goal_pose, np.random.default_rng(0))
    setup = ompl_setup(problem, scene.start_pose)
    algorithm = setup.geometric.RRTConnect(setup.si)
    algorithm.setProblemDefinition(setup.pdef)
    algorithm.setup()
    t0 = time.perf_counter()
    assert _solve(algorithm, problem, setup.base, time.perf_counter() - 2 * OVERRUN_GRACE).startswith("Stopped")
    assert time.perf_counter() - t0 < 0.5 and problem.hard_deadline is None
    assert not setup.pdef.hasExactSolution()


def test_an_unknown_planner_or_a_missing_ompl_is_one_line_before_any_work(scene, monkeypatch):
    for planner, words in (("astar", "unknown planner 'astar'"), ("ompl:Dijkstra", "Dijkstra|OMPL's Python bindings")):
        t0 = time.perf_counter()
        with pytest.raises(ParameterError, match=words) as err:
            mjcplan.plan(scene, planner=planner)
        assert "\n" not in str(err.value) and time.perf_counter() - t0 < 0.5
    with pytest.raises(ParameterError, match="needs an OMPL planner"):
        mjcplan.plan(scene, smoothing="ompl")
    with pytest.raises(ParameterError, match="lazily"):
        mjcplan.plan(scene, planner="ompl:LBKPIECE1")  # it stores states before it checks them: no projection
    monkeypatch.setitem(sys.modules, "ompl", None)
    with pytest.raises(ParameterError, match=r"pip install 'mjcplan\[ompl\]'"):
        mjcplan.plan(scene, planner="ompl:RRTConnect")
