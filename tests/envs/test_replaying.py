"""Physical replay on the supported task (conftest.SUPPORTED_TASK): with the table, without it, the MCAP log, interrupted runs."""

import json

import numpy as np
import pytest
from conftest import assert_same_report
from mcap.reader import make_reader

import mjcplan
from mjcplan.files.schemas import TOPICS
from mjcplan.files.logfile import read_log
from mjcplan.envs.replaying import replay


@pytest.fixture(scope="module")
def planned(supported_plan):
    return supported_plan


@pytest.fixture(scope="module")
def with_table_weld(planned, tmp_path_factory):
    """The supported task replayed with the weld idealisation (the friction grasp is tested in test_grasp_physics.py
    and, on the four tasks, in test_tasks_physics.py)."""
    scene, plan = planned
    path = tmp_path_factory.mktemp("logs") / "planned.mcap"
    return replay(scene, plan, torque_limits="reported", grasp="weld", log_path=path)


def test_with_table_and_weld_it_stays_within_limits_and_reaches_goal(with_table_weld):
    report = with_table_weld
    assert report.within_limits, report.verdict
    assert report.goal_position_error < 0.02
    assert report.goal_rotation_error < np.radians(5)
    assert report.verdict.startswith("OK")


def test_measured_hand_force_agrees_with_prediction(with_table_weld):
    """Peak within 30 % (or 3 N) of the planner's, and 8 N RMS along the motion: the weld over-constrains
    the object a little (the residual sideways force of a rigid grasp on a compliant base)."""
    report = with_table_weld
    assert abs(report.peak_hand_force - report.peak_hand_force_predicted) <= max(3.0, 0.3 * report.peak_hand_force_predicted)
    assert report.hand_force_error_rms < 8.0
    assert report.peak_hand_force < 34.32  # within the payload, as planned


def test_log_reads_back_with_schemas_and_counts(with_table_weld):
    with open(with_table_weld.log_path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {s.id: s for s in summary.schemas.values()}
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == set(TOPICS)
        for topic, channel in channels.items():
            schema = schemas[channel.schema_id]
            assert schema.name == TOPICS[topic] and schema.encoding == "jsonschema"
            json.loads(schema.data)
        counts = summary.statistics.channel_message_counts
        n = counts[channels["/joint_torques"].id]
        # 25 Hz over the whole replay, one message per topic per sample; the 3D scene every fifth sample.
        assert n == pytest.approx(with_table_weld.sim_time * 25, abs=2)
        for topic, channel in channels.items():
            assert counts[channel.id] == (-(-n // 5) if topic == "/scene" else n), topic
    metadata, messages, _ = read_log(with_table_weld.log_path)
    assert metadata["scene"] == "cabinet_upright" and metadata["thickness"] == "dynamic"
    assert metadata["grasp_model"] == "weld" and metadata["grip_force"] == "nan"  # the weld has no grip force
    phases = [m["phase"] for _, m in messages["/object_pose"]]
    assert [p for i, p in enumerate(phases) if i == 0 or p != phases[i - 1]] == ["close", "move", "hold", "release", "rest"]
    first = messages["/joint_torques"][0][1]
    assert first["limit"] == [50, 50, 30, 30, 30, 20, 20]
    # The report's peaks are over every physics step; the log's samples are 25 Hz instants among them.
    logged = np.max([m["ratio"] for _, m in messages["/joint_torques"]], axis=0)
    assert np.all(logged <= with_table_weld.peak_torque_ratio + 1e-9)
    assert logged.max() == pytest.approx(with_table_weld.peak_torque_ratio.max(), rel=0.1)


def test_without_table_the_joints_exceed_their_limits(planned):
    scene, plan = planned
    report = replay(scene, plan, remove=("table",), torque_limits="reported", grasp="weld")
    assert not report.within_limits
    assert report.peak_hand_force > 0.95 * scene.object.weight  # the arm now carries the whole tatami


def test_interrupted_replay_leaves_no_file(planned, tmp_path):
    scene, plan = planned
    path = tmp_path / "broken.mcap"
    with pytest.raises(RuntimeError, match="interrupted"):
        replay(scene, plan, log_path=path, fail_after_steps=500)
    assert not path.exists()
    assert list(tmp_path.iterdir()) == []


def test_bad_replay_arguments(planned):
    scene, plan = planned
    with pytest.raises(mjcplan.ParameterError, match="cannot remove"):
        replay(scene, plan, remove=("sofa",))
    with pytest.raises(mjcplan.ParameterError, match="torque_limits"):
        replay(scene, plan, torque_limits="sometimes")


def test_enforced_limits_saturate_without_the_table(planned):
    """With the motors' force ranges on, the arm cannot hold the tatami alone: motors saturate and the
    object does not reach the goal."""
    scene, plan = planned
    report = replay(scene, plan, remove=("table",), torque_limits="enforced", grasp="weld")
    assert report.peak_torque_ratio.max() == pytest.approx(1.0, abs=1e-3)
    assert not report.within_limits and not report.at_goal
    assert "saturated" in report.verdict


def test_writing_the_log_leaves_the_replay_as_it_is(planned, task_log):
    """At each logged instant the log re-runs MuJoCo's forward pass for the contacts' forces; the next step
    still acts on the sensors as the step left them, so the run with the log is the run without it, bit for
    bit."""
    scene, plan = planned
    logged = task_log[1]
    assert_same_report(replay(scene, plan, torque_limits="reported"), logged)
