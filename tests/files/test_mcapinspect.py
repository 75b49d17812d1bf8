"""Reading logs back, on a small log written here with known peaks (a real replay's log is
tests/files/test_replaylog.py's): the peaks against the limits, the verdict, the CSV and the plot."""

import csv

import numpy as np
import pytest

from mjcplan.files.mcapinspect import export_csv, format_summary, plot, summarise
from mjcplan.files.logfile import LogWriter

LIMITS = [50.0, 50.0, 30.0, 30.0, 30.0, 20.0, 20.0]
XYZ = "xyz"


def vec(values):
    return dict(zip(XYZ, map(float, values)))


def write_log(path, torque_scale):
    """Ten samples at 0.1 s; joint 3 peaks at 36 sin(4π/9) N m when ``torque_scale`` is 1.2 (limit 30)."""
    with LogWriter(path, {"scene": "toy", "variant": "with table", "torque_limits": "reported"}) as log:
        for i in range(10):
            t = 0.1 * i
            torque = np.array(LIMITS) * 0.5 * np.sin(np.pi * i / 9) * np.array([1, 1, 2 * torque_scale, 1, 1, 1, 1])
            log.write("/joint_torques", t, {"torque": torque.tolist(), "limit": LIMITS})
            hand = np.array([0.0, 0.0, 2.0 * i])
            log.write("/hand_wrench", t, {"hand_force": vec(hand), "hand_force_norm": float(np.linalg.norm(hand)),
                                          "predicted_force_norm": 1.5 * i, "payload_force": 34.3,
                                          "grasp_force": vec([0.5, 0, -i]), "grasp_torque": vec([0, 0.1 * i, 0])})
            log.write("/object_pose", t, {"phase": "move" if i < 8 else "rest", "in_hand_slip": 0.001 * i,
                                          "in_hand_rotation": 0.01 * i, "position_error": 0.002 * i})
    return path


def test_peaks_and_verdict_of_a_log_over_one_limit(tmp_path):
    summary = summarise(write_log(tmp_path / "over.mcap", torque_scale=1.2))
    peaks = {j["joint"]: j for j in summary["joints"]}
    assert peaks["joint3"]["peak_torque"] == pytest.approx(36.0 * np.sin(np.pi * 4 / 9), rel=1e-9)  # sample 4 of 0..9
    assert peaks["joint3"]["ratio"] > 1.0 and peaks["joint1"]["ratio"] < 1.0
    assert not summary["within_limits"] and summary["verdict"] == "over the torque limits: joint3 1.18x"
    assert summary["peak_hand_force"] == pytest.approx(18.0) and summary["peak_hand_force_predicted"] == pytest.approx(13.5)
    assert summary["in_hand_slip"] == pytest.approx(0.007)  # move and hold only, not the rest
    assert summary["peak_grasp_wrench"] == pytest.approx([0.5, 0, 9, 0, 0.9, 0])
    assert summary["duration"] == pytest.approx(0.9)
    assert summary["channels"]["/joint_torques"]["messages"] == 10
    text = format_summary(summary)
    assert "joint3" in text and "OVER" in text and "verdict: over the torque limits" in text


def test_within_limits(tmp_path):
    summary = summarise(write_log(tmp_path / "ok.mcap", torque_scale=0.5))
    assert summary["within_limits"] and summary["verdict"] == "torques within limits"


def test_csv_has_one_row_per_sample_and_the_plot_is_a_png(tmp_path):
    log = write_log(tmp_path / "x.mcap", torque_scale=1.0)
    rows = list(csv.reader(open(export_csv(log, tmp_path / "x.csv"))))
    assert rows[0][0] == "time" and rows[0][1] == "tau_joint1" and len(rows) == 11
    assert float(rows[5][rows[0].index("hand_force")]) == pytest.approx(8.0)
    assert rows[0][-1] == "phase" and [row[-1] for row in rows[1:]] == ["move"] * 8 + ["rest"] * 2
    out = plot([log, log], tmp_path / "fig8.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _other_program(path, topics, data=b'{"text": "hi"}'):
    from mcap.writer import Writer

    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="another program")
        schema = writer.register_schema(name="Other", encoding="jsonschema", data=b"{}")
        for topic in topics:
            channel = writer.register_channel(topic=topic, message_encoding="json", schema_id=schema)
            writer.add_message(channel, log_time=0, publish_time=0, data=data)
        writer.finish()
    return path


def test_a_log_that_is_not_ours_or_has_no_samples_is_one_line(tmp_path):
    from mjcplan.errors import MjcplanError

    other = _other_program(tmp_path / "other.mcap", ["/chatter"])
    for read in (summarise, lambda p: export_csv(p, tmp_path / "x.csv"), lambda p: plot([p], tmp_path / "x.png")):
        with pytest.raises(MjcplanError, match=r"not an mjcplan replay log: it has no 'mjcplan' metadata .*\(its topics: /chatter\)"):
            read(other)
    with pytest.raises(MjcplanError, match="its messages have no field 'torque'"):
        summarise(_other_program(tmp_path / "shape.mcap", ["/joint_torques", "/hand_wrench", "/object_pose"]))
    with LogWriter(tmp_path / "empty.mcap", {"scene": "toy"}):
        pass
    with pytest.raises(MjcplanError, match="has no /joint_torques, /hand_wrench, /object_pose samples"):
        summarise(tmp_path / "empty.mcap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty.mcap", "other.mcap", "shape.mcap"]


def test_the_plot_and_the_csv_never_replace_their_log(tmp_path):
    from mjcplan.errors import ParameterError

    log = write_log(tmp_path / "x.mcap", torque_scale=1.0)
    before = log.read_bytes()
    for write in (lambda: export_csv(log, log), lambda: plot([log], log)):
        with pytest.raises(ParameterError, match="is the input"):
            write()
    assert log.read_bytes() == before
