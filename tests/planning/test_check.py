"""`mjcplan check`: whether a task can be attempted, and why not, before any planning (run's comparison body
is tests/cli/test_arguments.py's, the goal keyframe's ignored robot part tests/test_keyframes.py's)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import mjcplan
from conftest import BOARD, CASE_NO_WALL, ROOT, SCENE_NAMES, board_variant as _board
from mjcplan.planning.check import REST_MOTION, check_scene
from mjcplan.cli.parser import main
from mjcplan.grasping.grasps import FEASIBLE, GRIPPER_COLLISION, REJECTION_CAUSES, TOO_WIDE
from mjcplan.grasping.feasibility import check_grasp

CLI = [sys.executable, "-m", "mjcplan.cli"]


def run(*args):
    return subprocess.run(CLI + [str(a) for a in args], capture_output=True, text=True, cwd=ROOT,
                          env=dict(os.environ, MUJOCO_GL="egl"), timeout=600)


@pytest.fixture(scope="module")
def checks(scenes):
    return {name: check_scene(scene) for name, scene in scenes.items()}


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_every_shipped_scene_can_be_attempted(checks, scenes, name):
    """Start and goal rest on their supports, at rest by themselves, and the grasps check finds at both ends
    are exactly the planner's candidates."""
    from mjcplan.planning.pipeline import scene_candidates

    check = checks[name]
    assert check.ok, check.reason
    for report in (check.start, check.goal):
        assert report.status == "contact" and report.supports, report
        assert abs(report.distance) < 1e-3  # resting on the support, not hovering in the crust
        assert report.at_rest and report.settle_motion < REST_MOTION
        assert report.feasible + sum(report.rejections.values()) == check.grasps
        assert set(report.rejections) <= set(REJECTION_CAUSES)
    assert check.feasible_both == len(scene_candidates(scenes[name])) > 0
    assert not check.advice


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_cli_check_exits_0_on_every_shipped_scene(checks, name, capsys, monkeypatch):
    """The command on each task, given the check computed above (the board's test below runs it whole)."""
    def computed(scene, thickness, probe_thickness):
        assert scene.name == name and thickness == 0.005 and probe_thickness == "dynamic"
        return checks[name]

    monkeypatch.setattr("mjcplan.planning.check.check_scene", computed)
    assert main(["check", name, "-q"]) == 0  # OK, or WARN when the probe's direct motion fails: exit 0 both
    out = capsys.readouterr().out
    verdict = checks[name].verdict.upper()
    assert verdict in ("OK", "WARN")
    assert out.strip().splitlines()[-1].startswith(f"{verdict}: the task can be attempted ({checks[name].feasible_both} grasps")


def test_rejection_causes_are_structured(scenes):
    """Each rejection says its cause, what it hit and by how much it missed, in fields, not only in text."""
    scene = scenes["cabinet_upright"]
    check = check_scene(scene)
    grasp, start, _ = next(o for o in check.outcomes if o[1].cause == GRIPPER_COLLISION)
    assert start.status == "collided" and start.geoms == ("table_top",) and 0 < start.miss < 0.1
    assert check_grasp(scene, grasp, scene.start_pose).geoms == start.geoms
    feasible = next(o[1] for o in check.outcomes if o[1].status == FEASIBLE)
    assert feasible.cause == "" and feasible.geoms == ()
    wide = check_grasp(scene, type(grasp)(grasp.tcp_in_object, 0.3, grasp.depth, -1), scene.start_pose)
    assert wide.cause == TOO_WIDE and wide.miss == pytest.approx(0.3 - 0.080)


def test_board_on_the_floor_cannot_be_attempted_and_the_floor_is_named(tmp_path):
    """A 2 cm board flat on the floor: every finger under an edge is in the floor; the check says so, how
    deep, and what to change, exits 1 and still draws the picture."""
    png = tmp_path / "board.png"
    result = run("check", BOARD, "--out", png)
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr and not result.stderr.strip()
    lines = result.stdout.strip().splitlines()
    assert lines[0] == f"picture written to {png}"
    assert lines[-1].startswith("FAIL: no grasp of ") and "gripper collision with floor" in lines[-1]
    assert any(l.startswith("advice: the fingers collide with floor at the start and at the goal") for l in lines)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_board_on_the_floor_in_json():
    check = check_scene(mjcplan.load_scene(BOARD))
    assert not check.ok and check.feasible_both == 0 and check.grasps > 50
    for report in (check.start, check.goal):
        assert report.status == "contact" and report.supports == ("floor",) and report.at_rest
        assert report.feasible == 0 and report.rejections == {GRIPPER_COLLISION: check.grasps}
        assert report.hit == {f"{GRIPPER_COLLISION}: floor": check.grasps}
    nearest = check.nearest_misses[0]
    # the fingers reach 2-5 cm below the board's bottom face: lifting it that much would clear the floor
    assert nearest.geoms == ("floor",) and 0.02 < nearest.miss < 0.06
    assert all(m.miss >= nearest.miss for m in check.nearest_misses)
    data = json.loads(json.dumps(check.to_dict()))
    assert data["ok"] is False and "floor" in data["reason"] and data["nearest_misses"][0]["geoms"] == ["floor"]


def test_a_floating_goal_is_refused_with_the_distance(tmp_path):
    """The board's goal 3 cm above the floor: floating, and it falls when let go."""
    check = check_scene(mjcplan.load_scene(_board(tmp_path, goal_z="0.04")))
    assert check.start.status == "contact" and check.goal.status == "free" and check.goal.supports == ()
    assert check.goal.nearest == "floor" and check.goal.distance == pytest.approx(0.030, abs=1e-4)
    assert not check.goal.at_rest and check.goal.settle_motion == pytest.approx(0.030, abs=2e-3)
    assert check.reason == "the object floats at the goal (30.0 mm from floor; the crust is 5 mm)"
    assert "lower the object at the goal by 30.0 mm onto floor: it must rest on the environment" in check.advice
    sunk = check_scene(mjcplan.load_scene(_board(tmp_path, goal_z="0.005")))
    assert sunk.goal.status == "collision" and sunk.reason == "the object penetrates floor by 5.0 mm at the goal"


def test_check_bad_input_is_one_line(tmp_path):
    for args in (("check", "cabinet_upright", "--out", tmp_path / "x.txt"), ("check", "cabinet_upright", "--thickness", "-1"),
                 ("check", tmp_path / "missing.xml")):
        result = run(*args)
        assert result.returncode == 2 and "Traceback" not in result.stderr
        assert result.stderr.strip().startswith("mjcplan: error:") and len(result.stderr.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


def test_a_board_beyond_the_reach_is_told_how_far(tmp_path):
    """The board on a pedestal 2 m from the robot: its edges have room for the fingers, but every grasp is out
    of reach, by as much as its near edge is; at the goal its centre is past the pedestal's edge and it tips."""
    text = BOARD.read_text().replace('"../../mjcf/', f'"{ROOT}/mjcf/')
    text = text.replace('<body name="object" pos="0 0.6 0.01">',
                        '<body name="pedestal" pos="0 2 0.2"><geom name="pedestal" class="environment" type="box" '
                        'size="0.05 0.05 0.2"/></body>\n    <body name="object" pos="0 2 0.41">')
    text = text.replace("0 0.6 0.01 1 0 0 0", "0 2 0.41 1 0 0 0").replace("0.3 0.6 0.01 1 0 0 0", "0.1 2 0.41 1 0 0 0")
    path = tmp_path / "far_board.xml"
    path.write_text(text)
    check = check_scene(mjcplan.load_scene(path))
    assert check.start.supports == ("pedestal",) and check.goal.supports == ("pedestal",)
    assert not check.ok and check.start.rejections == {"out of reach": check.grasps}
    # the near edge (y 1.8 m, z 0.41 m) from the shoulder (0.867 m up): 1.857 m, 0.913 m past the 0.944 m reach
    near_edge = np.hypot(1.8, 0.867 - 0.41) - 0.944
    assert all(m.cause == "out of reach" and near_edge < m.miss < near_edge + 0.02 for m in check.nearest_misses)
    assert check.start.at_rest and not check.goal.at_rest  # the goal's centre of mass is off the 10 cm pedestal
    assert check.advice[0].startswith("alone at the goal the object moves")
    assert check.advice[1].startswith("the grasps at the start and at the goal lie beyond the arm's reach (the nearest")
    assert "within 0.944 m of the shoulder" in check.advice[1]


def test_a_goal_the_object_cannot_rest_at_is_refused():
    """A case tipped 35 deg with its centre of mass past its edge and no wall behind it: the replay lets go
    at the goal, so a goal the object does not stay at by itself cannot be attempted."""
    check = check_scene(mjcplan.load_scene(CASE_NO_WALL))
    assert check.goal.status == "contact" and not check.goal.at_rest and check.start.at_rest
    assert not check.ok and "does not stay at the goal by itself" in check.reason
