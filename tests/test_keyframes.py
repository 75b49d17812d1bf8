"""The scene's start and goal keyframes: both required, and the robot part of the goal keyframe (unused: the
robot reaches the goal by IK) warned about once per file; a keyframe with too few numbers, one outside a
joint's range or not finite is one line naming the joint."""

import logging

import numpy as np
import pytest

import mjcplan
from conftest import GOOD_OBJECT, board_variant as _board
from conftest import one_line_scene_error as _one_line_error, write_scene as _write


def test_the_robot_part_of_the_goal_keyframe_is_warned_as_ignored(tmp_path, caplog):
    same, moved = _board(tmp_path), _board(tmp_path, goal_robot="0.2 0 0 1.2")
    with caplog.at_level(logging.WARNING, logger="mjcplan"):
        mjcplan.load_scene(same)
        assert not caplog.records
        for _ in range(2):
            scene = mjcplan.load_scene(moved)
    warnings = [r.getMessage() for r in caplog.records]
    assert len(warnings) == 1 and "the robot part of keyframe 'goal' (base_x, joint1) is ignored" in warnings[0]
    assert np.allclose(scene.start_qpos[scene.robot.arm_qpos_adr][0], 1.5708)


def test_missing_keyframe(tmp_path):
    _one_line_error(_write(tmp_path, GOOD_OBJECT, keys=False), "no keyframe 'start'")


START = "0 0 0 0 0 0 0 0 0 0 0 0  0 0 0.5 1 0 0 0"  # write_scene's start keyframe: 12 robot numbers, the object's 7


def _start_keyframe(tmp_path, qpos):
    path = _write(tmp_path, GOOD_OBJECT)
    path.write_text(path.read_text().replace(START, qpos, 1))
    return path


@pytest.mark.parametrize("qpos, words", [
    ("0 0 0 0 0 0 0 0 0 0 0 0  0 0 0.5", (r"keyframe 'start' has 15 qpos numbers, the model has 19 \(missing: "
                                         r"joint #12 qw, joint #12 qx, joint #12 qy, joint #12 qz\)")),
    ("0 0.2 0 0 0 0 0 0 0 0 0 0  0 0 0.5 1 0 0 0", (r"keyframe 'start' sets compliance_x = 0.2, outside its range "
                                                  r"\[-0.00872665, 0.00872665\]")),
    ("0 0 0 nan 0 0 0 0 0 0 0 0  0 0 0.5 1 0 0 0", r"keyframe 'start' qpos\[3\] \(joint1\) is nan: give finite numbers"),
], ids=["too-few-numbers", "out-of-range", "nan"])
def test_a_bad_keyframe_is_one_line_naming_the_qpos(tmp_path, qpos, words):
    _one_line_error(_start_keyframe(tmp_path, qpos), words)


def test_a_keyframe_written_with_a_rounded_limit_loads(tmp_path, caplog):
    """The fingers' range ends at 0.042: 0.0420000001 is within the rounding tolerance."""
    with caplog.at_level(logging.WARNING, logger="mjcplan"):
        scene = mjcplan.load_scene(_start_keyframe(tmp_path, "0 0 0 0 0 0 0 0 0 0 0.0420000001 0  0 0 0.5 1 0 0 0"))
    assert scene.start_qpos[10] == pytest.approx(0.042)
