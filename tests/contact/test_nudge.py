"""A goal the object rolls from (mjcplan.contact.nudge): a pipe lying on a table rolls on when nudged across
and `mjcplan check` warns; a crate, a plank on a ramp and a cabinet standing come back to rest."""

import pytest

import mjcplan
from conftest import SCENES
from mjcplan.contact.nudge import NUDGE_SPEED, WATCH_TIME, nudge, rest_warning
from mjcplan.planning.check import check_scene, format_check


def test_a_lying_pipe_rolls_on_across_and_stops_along():
    scene = mjcplan.load_scene(SCENES / "pipe_roll.xml")
    pushes = {p.direction: p for p in nudge(scene, scene.goal_pose)}
    for across in ("+y", "-y"):  # rolls: its top still moves at about the push's speed, its centre has gone on
        assert pushes[across].keeps_moving
        assert pushes[across].speed_after > 0.5 * NUDGE_SPEED and pushes[across].moved > 0.25 * NUDGE_SPEED * WATCH_TIME
    for along in ("+x", "-x", "turn"):  # slides along its axis or turns about the vertical: friction stops it
        assert not pushes[along].keeps_moving and pushes[along].moved < 0.001
    words = rest_warning(scene, scene.goal_pose)
    assert words.startswith("the goal is a neutral rest: nudged at 3 cm/s") and "rolls" in words and "\n" not in words


@pytest.mark.parametrize("name", ["crate_push", "plank_ramp", "cabinet_upright"])
def test_a_stable_rest_gives_no_warning(name):
    scene = mjcplan.load_scene(SCENES / f"{name}.xml")
    assert rest_warning(scene, scene.goal_pose) == ""
    assert all(not p.keeps_moving and p.moved < 0.002 for p in nudge(scene, scene.goal_pose))


def test_check_warns_of_a_neutral_goal_and_still_lets_the_task_be_attempted():
    check = check_scene(mjcplan.load_scene(SCENES / "pipe_roll.xml"))
    assert check.ok and len(check.warnings) == 1 and "neutral rest" in check.warnings[0]
    assert check.to_dict()["warnings"] == list(check.warnings)
    lines = format_check(check).splitlines()
    assert f"warning: {check.warnings[0]}" in lines and check.verdict == "warn"
    assert lines[-1].startswith("WARN: the task can be attempted") and "neutral rest" in lines[-1]
