"""A trial's start: the object displaced about its centre of mass and settled; the plan re-targeted to
the observed pose, starting where the object is and ending at the planned goal."""

import numpy as np
import pytest

from mjcplan.envs.execution import (
    GOAL_RESIDUAL,
    com_position,
    displace,
    goal_on_one_plane,
    path_fractions,
    perturbed_start,
    retarget_path,
    settle,
)
from mjcplan.envs.model import build_physics_model
from mjcplan.envs.policy import PlanPolicy
from mjcplan.envs.uncertainty import Perturbation
from mjcplan.poses import quat_angle


def test_displace_moves_the_centre_of_mass_and_turns_about_it(scenes):
    scene = scenes["tatami_flip"]
    start = scene.start_pose
    moved = displace(scene, start, 0.01, -0.004, np.radians(2.0))
    assert np.allclose(com_position(scene, moved) - com_position(scene, start), [0.01, -0.004, 0.0], atol=1e-12)
    assert np.isclose(quat_angle(moved[3:], start[3:]), np.radians(2.0))
    assert np.isclose(moved[2], start[2]) or not np.allclose(scene.object.com[:2], 0)  # a yaw keeps the height


def test_a_retargeted_path_starts_at_the_observation_and_ends_at_the_goal(supported_plan):
    scene, plan = supported_plan
    observed = displace(scene, plan.object_path[0], 0.008, 0.006, np.radians(-1.5))
    goal = plan.object_path[-1]
    fractions = path_fractions(scene, plan.object_path)
    assert fractions[0] == 1.0 and fractions[-1] == 0.0 and np.all(np.diff(fractions) <= 1e-12)
    assert goal_on_one_plane(scene)  # the cabinet stands on the table: the rigid kind
    rigid = retarget_path(scene, plan.object_path, observed)
    assert np.allclose(rigid[0], observed, atol=1e-9)
    miss = np.linalg.norm(com_position(scene, rigid[-1]) - com_position(scene, goal))
    assert miss <= GOAL_RESIDUAL + 1e-9  # the goal's offset kept only up to the residual, the rest slid back
    turns = [quat_angle(a[3:], b[3:]) for a, b in zip(rigid, plan.object_path)]
    assert np.allclose(turns, np.radians(1.5))  # the same turn everywhere: no loaded edge twisted
    exact = retarget_path(scene, plan.object_path, observed, rigid=False)
    assert np.allclose(exact[0], observed, atol=1e-9) and np.allclose(exact[-1], goal, atol=1e-9)
    shift = np.linalg.norm(np.diff(exact[:, :3] - plan.object_path[:, :3], axis=0), axis=1)
    assert shift.max() < 0.01 * 0.5  # the 1 cm offset is taken out along the path, never at once


def test_goals_leaning_on_a_second_support_are_met_as_planned():
    import mjcplan

    assert not goal_on_one_plane(mjcplan.load_scene("board_lean"))  # against the wall
    assert goal_on_one_plane(mjcplan.load_scene("crate_push"))


def test_a_resting_object_settles_where_it_lies(supported_plan):
    scene, plan = supported_plan
    model = build_physics_model(scene)
    qpos = PlanPolicy(scene, plan).initial_qpos
    adr = scene.object.qpos_adr
    settled = settle(model, qpos, scene)
    assert np.linalg.norm(settled[adr : adr + 3] - qpos[adr : adr + 3]) < 0.004
    assert np.array_equal(np.delete(settled, range(adr, adr + 7)), np.delete(qpos, range(adr, adr + 7)))


@pytest.mark.parametrize("retarget", [True, False])
def test_the_perturbed_start_displaces_the_object_and_follows_it_only_when_asked(supported_plan, retarget):
    scene, plan = supported_plan
    p = Perturbation(dx=0.008, dy=-0.006, dyaw=np.radians(1.0))
    model = build_physics_model(scene, perturbation=p)
    start = perturbed_start(scene, model, plan, PlanPolicy(scene, plan).initial_qpos, p, retarget)
    moved = com_position(scene, start.settled_pose) - com_position(scene, scene.start_pose)
    assert start.retargeted == retarget, start.note
    if retarget:  # (as made, the hand stands where the plan put it and may push the displaced object while it settles)
        assert np.linalg.norm(moved[:2] - [0.008, -0.006]) < 0.004
        tcp = start.plan.grasp.tcp_pose(start.plan.object_path[0])[:3]
        assert np.linalg.norm(tcp - plan.grasp.tcp_pose(start.observed_pose)[:3]) < 1e-9
        end = com_position(scene, start.plan.object_path[-1]) - com_position(scene, plan.object_path[-1])
        assert np.linalg.norm(end) <= GOAL_RESIDUAL + 1e-9
    else:
        assert start.plan is plan
