"""The replay's report, without physics: which clauses fail and how the verdict says it (a real replay is
tests/envs/test_replaying.py's). Thresholds come from the module, so the tests follow them."""


import numpy as np
import pytest

from mjcplan.envs import measurements as replaying
from conftest import replay_report as report
from mjcplan.envs.measurements import variant_name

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


def test_a_hand_force_over_the_payload_but_within_the_margin_says_the_margin():
    """A passing verdict never reads "34.8 N within the payload's 34.3 N" without the margin that allows it."""
    over = report(peak_hand_force=34.8, payload_force=34.3)
    assert over.ok and "hand force 34.8 N within the payload's 34.3 N +5 % (36.0 N)" in over.verdict
    assert "N +5 %" not in report(peak_hand_force=30.0, payload_force=34.3).verdict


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
