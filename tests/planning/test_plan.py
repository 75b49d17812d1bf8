"""What the planner returns: one GraspAttempt per grasp tried (JSON and back), the plan's summary, the
failure's one-line summary."""

import json

import numpy as np

import mjcplan
from mjcplan.outcomes import PlanStage, RejectionKind, RRTStatus
from mjcplan.planning.plan import GraspAttempt, PlanFailure


def test_an_attempt_goes_to_json_and_back_unchanged():
    attempt = GraspAttempt(12, PlanStage.EXECUTED_FORCES, RRTStatus.SUCCESS, RejectionKind.KINETIC, "3 of 90 steps",
                           ((RejectionKind.FORCE, 40), ("a reason without a kind", 2)), 812, 77, 1.25)
    again = GraspAttempt.from_dict(json.loads(json.dumps(attempt.to_dict())))
    assert again == attempt and isinstance(again.rejections[0][0], RejectionKind)
    ended = GraspAttempt(None, PlanStage.TIME, RRTStatus.TIME_LIMIT, None, "time limit")
    assert GraspAttempt.from_dict(ended.to_dict()) == ended


def test_a_version_2_outcome_reads_as_an_attempt():
    old = {"grasp": 80, "stage": "object motion", "iterations": 31, "nodes": 12, "time": 0.4, "reason": "", "status": "success"}
    attempt = GraspAttempt.from_dict(old)
    assert (attempt.grasp, attempt.stage, attempt.status, attempt.kind, attempt.iterations, attempt.nodes) == \
        (80, PlanStage.OBJECT_MOTION, RRTStatus.SUCCESS, None, 31, 12)


def test_a_plan_records_each_attempt_and_summarises_as_json(scenes):
    plan = mjcplan.plan(scenes["cabinet_upright"], seed=0, optimise_motion=False)
    assert plan.success and plan.attempts and plan.attempts[-1].success and plan.attempts[-1].reason == ""
    assert all(not a.success for a in plan.attempts[:-1])
    assert plan.attempts[-1].grasp == plan.grasp.index and plan.attempts[-1].nodes > 0
    assert plan.stats["grasps_tried"] == len(plan.attempts) and plan.stats["iterations"] == plan.attempts[-1].iterations
    summary = json.loads(json.dumps(plan.to_dict()))
    assert summary["success"] and summary["grasp"]["index"] == plan.grasp.index
    assert summary["path_steps"] == len(plan.object_path) and np.allclose(summary["grasp"]["tcp_in_object"], plan.grasp.tcp_in_object)
    assert "failure" not in summary and "predicted_peak_torque_ratio" not in summary  # no motion optimised


def test_a_failed_plans_attempts_are_its_failures(scenes):
    # the flip, whose direct start-goal edge fails (the cabinet's holds, tried first, whatever the limit)
    plan = mjcplan.plan(scenes["tatami_flip"], seed=0, limits=mjcplan.RRTLimits(max_iterations=1), max_grasps=2,
                        optimise_motion=False)
    assert not plan.success and plan.attempts == plan.failure.per_grasp and len(plan.attempts) == 2
    summary = plan.to_dict()
    assert summary["failure"]["stage"] == str(plan.failure.stage) and summary["failure"]["grasps_tried"] == 2


def test_the_failure_summary_says_a_later_stage_failed_not_its_rrts_success():
    """A grasp whose RRT succeeded and whose robot motion (or executed forces) then failed reads "failed",
    never "robot motion: success"."""
    attempts = (GraspAttempt(3, PlanStage.ROBOT_MOTION, RRTStatus.SUCCESS, None, "TCP 5.2 mm off the hand pose"),
                GraspAttempt(7, PlanStage.EXECUTED_FORCES, RRTStatus.SUCCESS, RejectionKind.KINETIC, "1 of 190 steps"),
                GraspAttempt(9, PlanStage.OBJECT_MOTION, RRTStatus.ITERATION_LIMIT, None, "no path"))
    summary = PlanFailure(PlanStage.ROBOT_MOTION, 3, {}, attempts).summary()
    assert summary.startswith("3 grasp(s) tried (")
    assert "robot motion: failed x1" in summary and "executed forces: kinetic friction x1" in summary
    assert "object motion: iteration limit x1" in summary and "success" not in summary


def test_the_grasp_count_is_one_number_everywhere(scenes):
    """A plan stopped by its time limit counts the grasps it tried, not the time limit's entry: the CLI's log
    line (stats) and the failure's summary say the same number."""
    plan = mjcplan.plan(scenes["tatami_flip"], seed=0, limits=mjcplan.RRTLimits(max_time=0.02), optimise_motion=False)
    assert not plan.success and plan.attempts and plan.attempts[-1].grasp is None
    assert plan.stats["grasps_tried"] == plan.failure.grasps_tried == sum(a.grasp is not None for a in plan.attempts)
