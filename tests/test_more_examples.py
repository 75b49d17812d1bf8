"""The five examples written from README's task-writing section alone (mjcf/README.md "More examples"):
each loads, `mjcplan check` says it can be attempted, and each plans with the default planner in seconds.

Which hold in physics is recorded in mjcf/README.md (mjcplan run, seeds 0-2); plank_ramp, disc_pull,
beam_turn and pipe_roll hold, and the replays of disc_pull and pipe_roll are checked here."""

import dataclasses

import mujoco
import numpy as np
import pytest

import mjcplan
from conftest import MORE_EXAMPLE_SCENES, SCENES
from mjcplan.goals import GoalTolerance
from mjcplan.planning.check import check_scene

# Planned in 0.4-1.7 s (seeds 0-2, one grasp tried); panel_stand takes 6-8 s (14 grasps), so it is left to `mjcplan run`.
PLANS_FAST = ("plank_ramp", "disc_pull", "beam_turn", "pipe_roll")


@pytest.fixture(scope="module", params=MORE_EXAMPLE_SCENES)
def scene(request):
    return mjcplan.load_scene(SCENES / f"{request.param}.xml")


def test_example_checks_ok_at_rest_in_contact(scene):
    check = check_scene(scene)
    assert check.ok, check.reason
    assert check.start.at_rest and check.goal.at_rest and check.feasible_both >= 10
    # only the lying pipe's goal is a neutral rest (it rolls when nudged across)
    assert bool(check.warnings) == (scene.name == "pipe_roll"), check.warnings


def test_example_is_heavier_than_the_payload_or_its_moment_needs_the_support(scene):
    """The robot needs the support: every one of the five weighs more than the payload (34.3 N)."""
    assert scene.object.weight > scene.robot.max_hand_force, (scene.name, scene.object.weight)


@pytest.mark.parametrize("name", PLANS_FAST)
def test_example_plans_in_contact(name):
    scene = mjcplan.load_scene(SCENES / f"{name}.xml")
    plan = mjcplan.plan(scene, seed=0, limits=mjcplan.RRTLimits(max_time=30))
    assert plan.success, plan.reason
    assert np.all(plan.contact_counts > 0)  # the environment carries it at every step
    if name == "disc_pull":  # the cheapest replay of the three that hold (15 steps), against its goal spun 90 deg
        # about the disc's axis: it holds and ends at that goal by the scene's symmetry, 90 deg off it without
        spun = scene.goal_pose.copy()
        mujoco.mju_mulQuat(spun[3:], np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]), scene.goal_pose[3:])
        symmetric = dataclasses.replace(scene, goal_pose=spun)
        assert symmetric.goal_tolerance.symmetry_axis == (0.0, 0.0, 1.0)
        report = mjcplan.replay(symmetric, plan, grasp="friction")
        assert report.ok, report.verdict
        plain = mjcplan.replay(dataclasses.replace(symmetric, goal_tolerance=GoalTolerance()), plan, grasp="friction")
        assert {"hold", "rest"} <= set(plain.failures) and plain.rest_rotation_error == pytest.approx(np.pi / 2, abs=0.05)
    if name == "pipe_roll":  # a neutral rest (it rolls when nudged): only a release that pushes it nowhere leaves it there
        report = mjcplan.replay(scene, plan, remove=None, grasp="friction")
        assert report.ok, report.verdict
        # Where hold left it, there it stays: the hand lets go of its 16.7 N push (relax) before the pads open.
        # Opened under it, the hand sprang on and its pad threw the pipe rolling to 4.0 cm off the goal.
        assert abs(report.rest_position_error - report.goal_position_error) < 0.002, report.verdict
