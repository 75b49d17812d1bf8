"""The MCAP writer and reader: no NaN or infinity in a real replay's log, a non-finite number written as a
finite one and counted, and a summary without empty index groups."""

import io
import json
import struct

import numpy as np
import pytest
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import SummaryOffset
from mcap.stream_reader import StreamReader

from mjcplan.files.logfile import LogWriter, read_log
from mjcplan.files.mcapinspect import format_summary, summarise


def test_no_nan_or_inf_in_the_log(task_log):
    _, report, _, _, _ = task_log
    with open(report.log_path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            json.loads(message.data, parse_constant=lambda c: pytest.fail(f"{channel.topic}: {c} in the log"))


def test_nonfinite_numbers_are_sanitised_and_counted(tmp_path):
    path = tmp_path / "nan.mcap"
    writer = LogWriter(path, {"scene": "test"})
    writer.write("/hand_wrench", 0.0, {"hand_force_norm": float("nan"), "predicted_force_norm": 2.0,
                                       "sensor_force": [np.inf, -np.inf, 1.0]})
    assert writer.nonfinite["/hand_wrench"] == 3
    writer.write("/joint_torques", 0.0, {"torque": [0.0] * 7, "limit": [50.0] * 7})  # (a summary needs a sample of each)
    writer.write("/object_pose", 0.0, {"phase": "move", "in_hand_slip": 0.0, "in_hand_rotation": 0.0})
    writer.close({"peak_hand_force": "1.0"})
    metadata, messages, _ = read_log(path)
    message = messages["/hand_wrench"][0][1]
    assert message["hand_force_norm"] == 0.0
    assert message["sensor_force"] == [1.7976931348623157e308, -1.7976931348623157e308, 1.0]
    assert metadata["report.nonfinite_values"] == "3"
    assert "3 NaN or infinite values" in format_summary(summarise(path))


def test_summary_offsets_point_at_non_empty_groups(task_log):
    """Strict checkers flag a summary offset to an empty group (it was the attachment index): every offset
    must cover at least one record, all of the group's opcode."""
    _, report, _, _, _ = task_log
    with open(report.log_path, "rb") as f:
        raw = f.read()
    records = list(StreamReader(io.BytesIO(raw), validate_crcs=True).records)
    offsets = [r for r in records if isinstance(r, SummaryOffset)]
    assert {o.group_opcode for o in offsets} == {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.STATISTICS, Opcode.CHUNK_INDEX,
                                                  Opcode.METADATA_INDEX}
    for offset in offsets:
        assert offset.group_length > 0, f"empty summary group, opcode {offset.group_opcode:#x}"
        group = raw[offset.group_start : offset.group_start + offset.group_length]
        # the records as they lie in the file: opcode (1 byte), length (8 bytes), content
        opcodes, at = [], 0
        while at < len(group):
            opcodes.append(group[at])
            at += 9 + struct.unpack_from("<Q", group, at + 1)[0]
        assert at == len(group) and set(opcodes) == {offset.group_opcode}, f"{offset.group_opcode:#x}: {opcodes}"
