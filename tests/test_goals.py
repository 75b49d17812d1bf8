"""A scene's goal tolerance and symmetry (mjcplan.goals, docs/design.md §2): the errors at the centre of mass,
the rotation less any turn about the symmetry axis, and one-line errors for bad entries."""

import math
import re

import numpy as np
import pytest
from conftest import SCENES
from scipy.spatial.transform import Rotation

import mjcplan
from mjcplan.errors import SceneError
from mjcplan.goals import DEFAULT_POSITION_TOLERANCE, DEFAULT_ROTATION_TOLERANCE, GoalTolerance


def pose(position, rotation: Rotation) -> np.ndarray:
    x, y, z, w = rotation.as_quat()
    return np.array([*position, w, x, y, z])


ROLLED = GoalTolerance(symmetry_axis=(1.0, 0.0, 0.0))  # a cylinder along its frame's x


def test_a_rolled_cylinder_is_at_its_goal_within_its_symmetry_and_not_outside_it():
    goal = pose([0.0, 0.5, 0.8], Rotation.from_euler("z", 30, degrees=True))
    for roll in (0.0, 40.0, 90.0, 180.0, 270.0):  # any turn about its own axis, through the centre of mass
        rolled = pose(goal[:3], Rotation.from_euler("z", 30, degrees=True) * Rotation.from_euler("x", roll, degrees=True))
        position, rotation = ROLLED.errors(rolled, goal, np.zeros(3))
        assert position < 1e-12 and rotation < 1e-6, roll
        assert ROLLED.within(position, rotation)
        assert GoalTolerance().errors(rolled, goal, np.zeros(3))[1] == pytest.approx(math.radians(roll if roll <= 180 else 360 - roll), abs=1e-6)
    # its axis tilted 8 deg off the goal's (a swing, whatever the roll with it): 8 deg, beyond 5
    tilted = pose(goal[:3], Rotation.from_euler("z", 30, degrees=True) * Rotation.from_euler("y", 8, degrees=True)
                  * Rotation.from_euler("x", 123, degrees=True))
    position, rotation = ROLLED.errors(tilted, goal, np.zeros(3))
    assert rotation == pytest.approx(math.radians(8.0), abs=1e-6) and not ROLLED.within(position, rotation)
    # the axis turned end for end is not the same goal: a direction, not a line
    assert ROLLED.errors(pose(goal[:3], Rotation.from_euler("z", 210, degrees=True)), goal, np.zeros(3))[1] == pytest.approx(math.pi)


def test_the_position_error_is_at_the_centre_of_mass_whatever_the_frame():
    """The same motion of the same object written with its frame 0.5 m from its centre of mass: the frame
    origin moves, the centre of mass does not, and the error is the centre of mass's."""
    com = np.array([0.5, 0.0, 0.0])  # the frame origin 0.5 m from the centre of mass
    goal = pose([0.0, 0.5, 0.8], Rotation.identity())
    turned = Rotation.from_euler("z", 3, degrees=True)
    # turned 3 deg about the vertical through the centre of mass: the frame origin swings 2.6 cm
    origin = goal[:3] + com - turned.apply(com)
    moved = pose(origin, turned)
    assert np.linalg.norm(moved[:3] - goal[:3]) > 0.02
    position, rotation = GoalTolerance().errors(moved, goal, com)
    assert position < 1e-12 and rotation == pytest.approx(math.radians(3.0))
    assert GoalTolerance().within(position, rotation)


def test_defaults_are_the_replays_tolerances_and_a_scene_without_entries_has_them():
    scene = mjcplan.load_scene(SCENES / "crate_push.xml")
    assert scene.goal_tolerance == GoalTolerance()
    assert (DEFAULT_POSITION_TOLERANCE, DEFAULT_ROTATION_TOLERANCE) == (0.02, math.radians(5.0))


def scene_with(tmp_path, numerics: str):
    text = (SCENES / "pipe_roll.xml").read_text()
    text = re.sub(r"\s*<custom>.*?</custom>", "", text, flags=re.S)
    text = text.replace("<worldbody>", f"<custom>{numerics}</custom>\n  <worldbody>", 1)
    path = SCENES / f"_test_goal_{tmp_path.name}.xml"  # beside the scenes: their includes hold
    path.write_text(text)
    try:
        return mjcplan.load_scene(path)
    finally:
        path.unlink()


def test_a_scene_states_its_tolerance_and_symmetry(tmp_path):
    scene = scene_with(tmp_path, '<numeric name="goal_position_tolerance" data="0.03"/>'
                                 '<numeric name="goal_rotation_tolerance" data="0.1"/>'
                                 '<numeric name="goal_symmetry_axis" data="2 0 0"/>')
    assert scene.goal_tolerance == GoalTolerance(0.03, 0.1, (1.0, 0.0, 0.0))


@pytest.mark.parametrize("numerics, words", [
    ('<numeric name="goal_position_tolerance" data="-0.02"/>', "'goal_position_tolerance'> must be one positive number (m), got -0.02"),
    ('<numeric name="goal_position_tolerance" data="0.02 0.03"/>', "must be one positive number (m), got 0.02 0.03"),
    ('<numeric name="goal_position_tolerance" data="20"/>', "is 20 m, more than 1 m: it is in metres"),
    ('<numeric name="goal_rotation_tolerance" data="5"/>', "is 5, more than pi: it is in radians (5 deg is 0.0873)"),
    ('<numeric name="goal_rotation_tolerance" data="0"/>', "must be one positive number (rad), got 0"),
    ('<numeric name="goal_symmetry_axis" data="0 0 0"/>', "must be 3 numbers, a nonzero direction in the object frame, got 0 0 0"),
    ('<numeric name="goal_symmetry_axis" data="1 0"/>', "must be 3 numbers, a nonzero direction in the object frame, got 1 0"),
    ('<numeric name="goal_tolerance" data="0.02"/>', "unknown <numeric name='goal_tolerance'>: a goal's entries are goal_position_tolerance"),
])
def test_bad_entries_are_one_line(tmp_path, numerics, words):
    with pytest.raises(SceneError) as err:
        scene_with(tmp_path, numerics)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_the_verdict_uses_the_tolerance_the_report_carries():
    from conftest import replay_report

    off = dict(goal_position_error=0.025, rest_position_error=0.025, rest_rotation_error=0.12)
    assert {"hold", "rest"} <= set(replay_report(**off).failures)  # beyond the default 2 cm / 5 deg
    assert replay_report(**off, goal_position_tolerance=0.03, goal_rotation_tolerance=0.15).ok
    assert "NOT at the goal after release" in replay_report(**off).verdict
