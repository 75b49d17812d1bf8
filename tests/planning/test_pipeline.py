"""plan()'s arguments and small pieces (plans themselves are tests/planning/test_planning.py's): refused
arguments before any work, the board no finger gets under; and its seams: the chosen candidate and the
baseline on the plan, the structured failure, the loop's typed stop (only for what no grasp changes)."""

import time

import numpy as np
import pytest

import mjcplan
from conftest import BOARD, goal_moved
from mjcplan.contact.compliance import dynamic_thickness
from mjcplan.errors import ParameterError
from mjcplan.outcomes import PlanStage, Rejection, RejectionKind, RRTStatus
from mjcplan.planning.executed import executed_hand_forces
from mjcplan.planning.plan import PlanFailure
from mjcplan.planning.pipeline import grasp_independent, scene_candidates
from mjcplan.planning.rrt import RRTLimits


@pytest.fixture(scope="module")
def scene():
    return mjcplan.load_scene("cabinet_upright")


@pytest.mark.parametrize("kwargs, words", [
    ({"sampler": "gaussian"}, "unknown sampler 'gaussian'"),
    ({"friction": "viscous"}, "unknown friction model 'viscous'"),
    ({"thickness": 3.0}, "is it in cm"),
])
def test_bad_arguments_are_refused_before_any_work(scene, kwargs, words):
    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match=words):
        mjcplan.plan(scene, **kwargs)
    assert time.perf_counter() - t0 < 0.5  # refused up front: no grasp filtering, no RRT


def test_no_candidate_grasp_is_a_failed_plan_with_its_reason(scene):
    result = mjcplan.plan(scene, grasps=[])
    assert not result.success and result.reason.startswith("no grasp is reachable without collision at both start and goal")
    assert "mjcplan check" in result.reason  # says where to look next
    assert result.object_path.shape == (0, 7) and result.scene_name == "cabinet_upright"
    assert result.failure.stage == mjcplan.PlanStage.GRASPS and result.failure.grasps_tried == 0


def test_a_board_no_finger_gets_under_fails_naming_the_floor():
    """The structured breakdown reaches the reason: the rejections by cause and geom."""
    board = mjcplan.load_scene(str(BOARD))
    result = mjcplan.plan(board, limits=mjcplan.RRTLimits(max_time=60))
    assert not result.success and result.failure.stage == mjcplan.PlanStage.GRASPS
    assert "gripper collision with floor at start" in result.reason


LIMITS = RRTLimits(max_time=60.0)


@pytest.fixture(scope="module")
def upright(scenes):
    scene = scenes["cabinet_upright"]
    return scene, mjcplan.plan(scene, seed=0, limits=LIMITS, baseline=True)


def test_plan_carries_its_candidate_and_the_baseline(upright):
    scene, plan = upright
    assert plan.success, plan.reason
    assert plan.candidate.grasp is plan.grasp
    assert plan.candidate is scene_candidates(scene)[plan.stats["grasp_rank"]]
    assert plan.candidate.start.status == plan.candidate.goal.status == "feasible"  # with its IK solutions
    baseline = plan.baseline_trajectory
    assert baseline is not None and len(baseline.qpos) == len(plan.object_path) == len(plan.robot_trajectory.qpos)
    # The baseline is the same path through sequential IK without the torque limit.
    assert plan.robot_trajectory.torque_limited and not baseline.torque_limited
    from mjcplan.robot.motion import optimise_robot_motion

    again = optimise_robot_motion(scene, plan.candidate, plan.object_path, plan.hand_forces, plan.hand_torques,
                                  torque_limit=False)
    np.testing.assert_array_equal(baseline.qpos, again.qpos)
    assert plan.failure is None and plan.stats["time_baseline"] > 0


def test_baseline_only_on_request(scenes, upright):
    scene, first = upright
    plan = mjcplan.plan(scene, seed=0, limits=LIMITS)
    assert plan.success and plan.baseline_trajectory is None
    np.testing.assert_array_equal(plan.object_path, first.object_path)  # the baseline changes nothing else


def test_grasp_independent_causes(scenes):
    scene = scenes["tatami_flip"]
    grasps = [c.grasp for c in scene_candidates(scene)[:5]]
    pose = scene.goal_pose
    largest = max(dynamic_thickness(scene, g.tcp_pose(pose)[:3]) for g in grasps)
    assert 0.01 < largest < 0.05
    gap = lambda value: Rejection(RejectionKind.NO_CONTACT, "not in contact", value)  # noqa: E731
    assert grasp_independent(scene, Rejection(RejectionKind.PENETRATING, "in collision", 0.002), "dynamic", grasps, pose)
    assert grasp_independent(scene, gap(1.1 * largest), "dynamic", grasps, pose)
    assert not grasp_independent(scene, gap(0.9 * largest), "dynamic", grasps, pose)  # another grasp's crust is thicker
    assert grasp_independent(scene, gap(0.02), 0.015, grasps, pose)  # a fixed crust is every grasp's
    assert grasp_independent(scene, gap(np.inf), "dynamic", grasps, pose)
    for kind in (RejectionKind.REACH, RejectionKind.PAYLOAD, RejectionKind.GRASP_LIMIT, RejectionKind.FORCE):
        assert not grasp_independent(scene, Rejection(kind, "x", 1.0), "dynamic", grasps, pose)


def test_floating_goal_stops_the_loop_with_a_structured_failure(scenes):
    scene = scenes["tatami_flip"]
    floating = goal_moved(scene, dz=0.2)
    plan = mjcplan.plan(floating, thickness="dynamic", grasps=scene_candidates(scene)[:3], limits=LIMITS, optimise_motion=False)
    assert not plan.success
    failure = plan.failure
    assert isinstance(failure, PlanFailure) and failure.stage == PlanStage.OBJECT_MOTION
    assert failure.grasps_tried == 1  # 20 cm above anything: no grasp's crust reaches, the loop stops
    attempt = failure.per_grasp[0]
    assert attempt.status == RRTStatus.GOAL_INVALID and attempt.kind == RejectionKind.NO_CONTACT
    assert failure.causes == {RejectionKind.NO_CONTACT: 1}
    assert "goal pose is invalid: not in contact" in plan.reason
    summary = failure.summary()
    assert "\n" not in summary and "1 grasp(s) tried" in summary and "no contact" in summary


def test_unreachable_goal_tries_every_grasp(scenes):
    scene = scenes["cabinet_upright"]
    far = goal_moved(scene, dy=1.5)
    plan = mjcplan.plan(far, thickness=0.03, grasps=scene_candidates(scene)[:3], limits=LIMITS, optimise_motion=False)
    assert not plan.success and plan.failure.grasps_tried == 3  # reach depends on the grasp: no early stop
    assert {a.kind for a in plan.failure.per_grasp} == {RejectionKind.REACH}
    assert plan.failure.causes == {RejectionKind.REACH: 3}
    assert plan.reason.startswith("goal pose is invalid: TCP out of reach")
    assert plan.failure.summary().startswith("3 grasp(s) tried (object motion: reach x3)")


def test_a_failed_plan_keeps_no_grasp_fields(scenes, monkeypatch):
    """The best grasp passes the RRT, but its settled path's last step is made to have no kinetic balance
    (the validity check balances the settled poses the RRT's edges are made of, so a natural failure here
    is rare; it used to be the unload's first goal, whose settled path hovered)."""
    import dataclasses

    from mjcplan.planning import pipeline

    def last_step_fails(path, infos, validity):
        executed = executed_hand_forces(path, infos, validity)
        return dataclasses.replace(executed, infeasible=(len(path) - 2,), reasons=("kinetic friction: over the payload",))

    monkeypatch.setattr(pipeline, "executed_hand_forces", last_step_fails)
    plan = mjcplan.plan(scenes["cabinet_upright"], seed=0, limits=LIMITS, max_grasps=1)
    assert not plan.success and "over the payload" in plan.reason
    assert plan.failure.stage == PlanStage.EXECUTED_FORCES and plan.failure.per_grasp[0].kind == RejectionKind.KINETIC
    assert plan.grasp is None and plan.candidate is None and plan.robot_trajectory is None
    for field in ("object_path", "hand_forces", "hand_torques", "static_hand_forces", "thicknesses", "contact_counts"):
        assert len(getattr(plan, field)) == 0, field
    assert not any(k.startswith(("executed_", "motion_")) for k in plan.stats)
    # the cabinet's direct edge holds, tried first: the search rejected nothing, so no causes to count
    assert plan.attempts[0].nodes == 2 and all(isinstance(k, RejectionKind) for k in plan.failure.causes)
    assert plan.attempts[0].stage == PlanStage.EXECUTED_FORCES and plan.attempts == plan.failure.per_grasp


def test_a_grip_margin_that_finds_nothing_falls_back_to_the_full_grips_plan(upright):
    """cabinet_upright has no plan with the pads at 60 % of the grip within a second: the search runs again at
    the full grip, with the same seed, and gives exactly the plan the default gives, saying why."""
    scene, first = upright
    plan = mjcplan.plan(scene, seed=0, limits=LIMITS, grip_margin=0.6, margin_time=1.0, optimise_motion=False)
    assert plan.success and plan.stats["grip_margin"] == 1.0 and plan.stats["margin_search"]
    assert plan.to_dict()["margin_search"] == plan.stats["margin_search"]
    np.testing.assert_array_equal(plan.object_path, first.object_path)
    assert first.stats["grip_margin"] == 1.0 and "margin_search" not in first.stats


def test_a_grip_margin_ranks_the_grasps_with_the_weaker_grip():
    """crate_push's best grasp at the full grip holds the rim near its end, its pads near the tilt limit
    (replayed under model error it turns 3-5 deg in the pads); with the margin that grasp goes back and the
    plan takes one nearer the middle, at 0.6 of the grip."""
    scene = mjcplan.load_scene("crate_push")
    full = mjcplan.plan(scene, seed=0, optimise_motion=False)
    margin = mjcplan.plan(scene, seed=0, grip_margin=0.6, optimise_motion=False)
    assert full.success and margin.success and margin.stats["grip_margin"] == 0.6
    assert full.grasp.index != margin.grasp.index
    assert np.abs(margin.hand_torques).max() < 0.75 * np.abs(full.hand_torques).max()
