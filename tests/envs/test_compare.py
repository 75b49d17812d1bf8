"""The paper's with/without comparison as a library function: what it replays, and the verdict it gives
(reports made up without physics; the real comparison runs in tests/cli/test_plan_commands.py's demo)."""

import numpy as np

from conftest import replay_report
from mjcplan.envs.compare import SupportComparison, compare_supports


class Recorder:
    """A replay function that records each call and returns a made-up report."""

    def __init__(self, *reports):
        self.reports, self.calls = list(reports), []

    def __call__(self, scene, plan, **options):
        self.calls.append(options)
        return self.reports[len(self.calls) - 1]


def test_it_replays_the_asked_grasp_with_the_support_and_the_weld_without_it():
    replay = Recorder(replay_report(), replay_report(variant="without table", grasp_model="weld"))
    result = compare_supports("scene", "plan", "table", grasp="friction", grip_force=24.0, torque_limits="enforced",
                              logs=("with.mcap", "without.mcap"), metadata={"k": "v"}, replay=replay)
    supported, unsupported = replay.calls
    assert supported == {"remove": (), "log_path": "with.mcap", "grasp": "friction", "grip_force": 24.0,
                         "torque_limits": "enforced", "metadata": {"k": "v"}}
    assert unsupported == {"remove": ("table",), "log_path": "without.mcap", "grasp": "weld",
                           "torque_limits": "enforced", "metadata": {"k": "v"}}
    assert result.reports == (replay.reports[0], replay.reports[1]) and result.ok


def test_nothing_removed_is_one_replay():
    replay = Recorder(replay_report())
    result = compare_supports("scene", "plan", None, replay=replay)
    assert len(replay.calls) == 1 and result.unsupported is None and result.reports == (replay.reports[0],)
    assert result.verdict.startswith("PASS: (friction grasp) OK: ") and result.verdict.endswith("no comparison (--remove none)")


def test_the_verdict_is_the_supported_ones_and_names_the_joints_over_without_it():
    over = np.r_[0.5, 0.9, 1.21, 1.24, 0.77, 1.28, np.nan]  # a NaN peak (physics that blew up) is over, never within
    result = SupportComparison(replay_report(), replay_report(peak_torque_ratio=over, grasp_model="weld"), "table")
    assert result.ok and result.verdict.startswith("PASS: with the table (friction grasp) OK: ")
    assert result.verdict.endswith("without it (same motion, weld grasp) over the torque limits: "
                                   "joint3 1.21x, joint4 1.24x, joint6 1.28x, joint7 nanx; its own verdict FAIL: torques")
    failed = SupportComparison(replay_report(in_hand_slip=0.02), replay_report(grasp_model="weld"), "table")
    assert not failed.ok and failed.verdict.startswith("FAIL: ")
    assert failed.verdict.endswith("torques within limits; its own verdict OK")
    as_dict = failed.to_dict()
    assert as_dict["removed"] == "table" and [r["ok"] for r in as_dict["replays"]] == [False, True]


def test_the_comparison_states_its_own_verdict_when_its_torques_are_within_limits():
    # measured on a user's task: "torques within limits" without it, where that log's own verdict was FAIL
    weld = replay_report(grasp_model="weld", peak_hand_force=41.8, goal_position_error=0.276, rest_position_error=0.276)
    result = SupportComparison(replay_report(), weld, "table")
    assert result.ok and result.verdict.endswith("torques within limits; its own verdict FAIL: hand 41.8 N over the "
                                                 f"payload's {weld.payload_force:.1f} N, 27.6 cm / 1 deg off the goal, "
                                                 "not at rest at the goal after release")


def test_two_jobs_replay_without_the_support_in_a_second_process(monkeypatch):
    """jobs=2: the weld replay runs in a forked process through mjcplan.replay itself (here a stand-in that
    says which process ran it), the supported one here; the same reports come back, and an error there is
    raised here."""
    import os
    import sys

    import pytest

    from mjcplan.envs import compare

    if not sys.platform.startswith("linux"):
        pytest.skip("jobs=2 forks: Linux only")
    here = os.getpid()

    def background(scene, plan, **options):
        assert options == {"remove": ("table",), "log_path": "without.mcap", "grasp": "weld", "torque_limits": "reported",
                           "metadata": None}
        if plan == "broken":
            raise ValueError("no replay")
        return replay_report(variant=f"without table in {'another' if os.getpid() != here else 'this'} process")

    monkeypatch.setattr(compare, "physics_replay", background)
    supported = Recorder(replay_report(), replay_report())
    result = compare_supports("scene", "plan", "table", logs=("with.mcap", "without.mcap"), replay=supported, jobs=2)
    assert len(supported.calls) == 1 and supported.calls[0]["log_path"] == "with.mcap"
    assert result.reports[0] is supported.reports[0] and result.unsupported.variant == "without table in another process"
    with pytest.raises(ValueError, match="no replay"):
        compare_supports("scene", "broken", "table", logs=("with.mcap", "without.mcap"), replay=Recorder(replay_report()), jobs=2)

    def failing(scene, plan, **options):
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):  # the supported replay interrupted: the background one is ended too
        compare_supports("scene", "plan", "table", logs=("with.mcap", "without.mcap"), replay=failing, jobs=2)
