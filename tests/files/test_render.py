"""Offscreen pictures (EGL): frames of the right size that show the scene, a filmstrip of them, a PNG
written whole, grasp sticks in their status colours."""

import matplotlib.image
import numpy as np
import pytest

import mjcplan
from mjcplan.files.render import GRASP_COLOURS, filmstrip, render_grasps, render_qpos, save_png


@pytest.fixture(scope="module")
def scene():
    return mjcplan.load_scene("cabinet_upright")


def test_frames_show_the_scene_and_differ_when_the_robot_moves(scene):
    moved = scene.start_qpos.copy()
    moved[scene.robot.arm_qpos_adr[0]] += 1.0  # joint1 turns the arm
    lookat = scene.start_pose[:3]
    frames = render_qpos(scene.model, [scene.start_qpos, moved], lookat, width=96, height=64)
    assert [f.shape for f in frames] == [(64, 96, 3)] * 2 and frames[0].dtype == np.uint8
    assert frames[0].std() > 10  # not a blank image
    assert np.abs(frames[0].astype(int) - frames[1].astype(int)).mean() > 0.5


def test_a_filmstrip_tiles_frames_and_a_png_is_written_whole(tmp_path):
    frames = [np.full((4, 6, 3), value, dtype=np.uint8) for value in (10, 20, 30)]
    sheet = filmstrip(frames, columns=2)
    assert sheet.shape == (8, 12, 3)
    assert sheet[0, 0, 0] == 10 and sheet[0, 6, 0] == 20 and sheet[4, 0, 0] == 30 and sheet[4, 6, 0] == 255
    assert filmstrip(frames).shape == (4, 18, 3)
    save_png(sheet, tmp_path / "strip.png")
    back = matplotlib.image.imread(tmp_path / "strip.png")
    assert back.shape[:2] == (8, 12) and round(float(back[4, 0, 0]) * 255) == 30
    assert [p.name for p in tmp_path.iterdir()] == ["strip.png"]


def test_grasp_sticks_are_drawn_in_their_status_colour(scene):
    from mjcplan.grasping.grasps import Grasp

    # A stick in free air, 0.6 m above the object's origin, pointing down (approach = the TCP's z).
    grasp = Grasp(np.array([0.0, 0.0, 0.6, 1.0, 0.0, 0.0, 0.0]), 0.02, 0.01, 0)
    lookat = grasp.tcp_pose(scene.start_pose)[:3] - np.array([0.0, 0.0, 0.03])
    camera = {"distance": 0.3, "width": 120, "height": 90}
    plain = render_grasps(scene, [], scene.start_pose, scene.start_qpos, lookat, **camera)
    for status in ("collided", "feasible"):
        drawn = render_grasps(scene, [(grasp, status)], scene.start_pose, scene.start_qpos, lookat, **camera)
        changed = np.abs(drawn.astype(int) - plain.astype(int)).sum(axis=2) > 30
        assert changed.sum() > 50
        mean = drawn[changed].astype(float).mean(axis=0)
        dominant = int(np.argmax(GRASP_COLOURS[status][:3]))  # red for collided, green for feasible
        assert int(np.argmax(mean)) == dominant


def test_nothing_to_render_is_one_line(scene):
    from mjcplan.errors import ParameterError

    with pytest.raises(ParameterError, match="at least one frame"):
        filmstrip([])
    with pytest.raises(ParameterError, match="finite numbers"):
        render_qpos(scene.model, [np.full(scene.model.nq, np.nan)], [0, 0, 0])
