"""The replay's report, without physics: which clauses fail and how the verdict says it (a real replay is
tests/test_replay.py's). Thresholds come from the module, so the tests follow them."""

import dataclasses

import numpy as np
import pytest

from mjcplan.envs import measurements as replaying
from mjcplan.envs.measurements import ReplayReport, variant_name

LIMITS = np.array([50, 50, 30, 30, 30, 20, 20.0])


def report(**changes) -> ReplayReport:
    peak = LIMITS * 0.6
    base = ReplayReport(
        scene_name="toy", variant="with everything", torque_limits_mode="reported", grasp_model="friction", grip_force=30.0,
        peak_torque=peak, torque_limits=LIMITS, peak_torque_ratio=peak / LIMITS, peak_hand_force=20.0,
        peak_hand_force_predicted=19.0, payload_force=34.3, hand_force_error_rms=0.5, peak_hand_torque=0.2,
        peak_grasp_wrench=np.zeros(6), in_hand_slip=0.001, in_hand_rotation=0.01, grasp_offset=0.004,
        grasp_offset_rotation=0.003, hold_drift=0.0, hold_drift_rotation=0.0,
        release_distance=0.05, max_tracking_error=0.002, goal_position_error=0.005, goal_rotation_error=0.01,
        rest_position_error=0.006, rest_rotation_error=0.01, hand_force_after_release=0.0, compliance_peak=np.zeros(2), sim_time=4.0, wall_time=2.0,
        log_path=None)
    return dataclasses.replace(base, **changes)


def test_a_replay_within_every_clause_is_ok():
    good = report()
    assert good.ok and good.failures == () and good.within_limits and good.at_goal
    assert good.verdict.startswith("OK: torques within limits (peak 0.60 of joint1's)")
    assert good.realtime_factor == pytest.approx(2.0)


@pytest.mark.parametrize("changes, failure, words", [
    ({"peak_torque_ratio": np.r_[0.5, 0.5, 1.3, 0.5, 0.5, 0.5, 0.5]}, "torque", "over the torque limits: joint3 1.30x"),
    ({"in_hand_slip": replaying.SLIP_TOLERANCE * 2}, "slip", "(over"),
    ({"grasp_offset": replaying.GRASP_OFFSET_TOLERANCE * 1.5}, "grasp", "took hold 15.0 mm / 0.2 deg off the planned grasp (over"),
    ({"grasp_offset_rotation": replaying.GRASP_OFFSET_ROTATION_TOLERANCE * 2}, "grasp", "10.0 deg off the planned grasp (over"),
    ({"peak_hand_force": 34.3 * replaying.PAYLOAD_MARGIN + 1.0}, "payload", "over the payload's 34.3 N"),
    ({"goal_position_error": replaying.GOAL_POSITION_TOLERANCE * 2}, "hold", "NOT at the goal after hold"),
    ({"rest_rotation_error": replaying.GOAL_ROTATION_TOLERANCE * 2}, "rest", "NOT at the goal after release"),
    ({"hand_force_after_release": 8.0}, "rest", "at the goal after release (0.6 cm / 0.6 deg); NOT let go: the hand still presses on it with 8.0 N"),
])
def test_each_failing_clause_is_named(changes, failure, words):
    bad = report(**changes)
    assert bad.failures == (failure,) and not bad.ok
    assert bad.verdict.startswith("FAIL: ") and words in bad.verdict


def test_a_nan_measurement_fails_rather_than_passes():
    assert "slip" in report(in_hand_slip=float("nan")).failures
    assert "grasp" in report(grasp_offset=float("nan")).failures
    assert "payload" in report(peak_hand_force=float("nan")).failures


def test_enforced_limits_count_a_saturated_motor_as_over():
    saturated = report(torque_limits_mode="enforced", peak_torque_ratio=np.r_[0.5, 0.5, 0.9995, 0.5, 0.5, 0.5, 0.5])
    assert "torque" in saturated.failures and "motors saturated at their limits: joint3" in saturated.verdict
    assert report(peak_torque_ratio=np.r_[0.5, 0.5, 0.9995, 0.5, 0.5, 0.5, 0.5]).within_limits  # reported: under 1 is in


def test_variant_names():
    assert variant_name(()) == "with everything" and variant_name(("table", "shelf")) == "without table, shelf"
