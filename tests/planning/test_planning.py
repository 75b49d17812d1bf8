"""The object-motion RRT and the grasp loop (mjcplan.plan) on the real scenes."""

import time

import numpy as np
import pytest

import mjcplan
from mjcplan.contact import compliance
from mjcplan.contact.crust import CONTACT, classify
from mjcplan.planning.pipeline import scene_candidates
from mjcplan.poses import rotation_angle
from mjcplan.planning.rrt import RRTLimits
from mjcplan.contact.statics import min_hand_force
from conftest import SCENE_NAMES, STATIC_ONLY, goal_moved

LIMITS = RRTLimits(max_time=60.0)


@pytest.fixture(scope="session")
def plans(scenes):
    out = {}
    for name in SCENE_NAMES:
        for thickness in (0.03, "dynamic"):
            out[name, thickness] = mjcplan.plan(scenes[name], thickness=thickness, sampler="project", seed=0,
                                                limits=LIMITS, optimise_motion=False,
                                                friction="static" if (name, thickness) in STATIC_ONLY else "kinetic")
    return out


@pytest.mark.parametrize("name", SCENE_NAMES)
@pytest.mark.parametrize("thickness", [0.03, "dynamic"])
def test_plans_keep_contact_and_affordable_force(scenes, plans, name, thickness):
    scene = scenes[name]
    plan = plans[name, thickness]
    assert plan.success, plan.reason
    path = plan.object_path
    np.testing.assert_allclose(path[0], scene.start_pose, atol=1e-12)
    np.testing.assert_allclose(path[-1], scene.goal_pose, atol=1e-12)
    grasp = plan.grasp
    for pose in path:
        tcp = grasp.tcp_pose(pose)[:3]
        t = compliance.dynamic_thickness(scene, tcp) if thickness == "dynamic" else thickness
        state = classify(scene, pose, t)
        assert state.status == CONTACT
        force = min_hand_force(scene, pose, state.contacts, grasp_in_object=grasp.tcp_in_object, grasp_width=grasp.width,
                               grasp_depth=grasp.depth)
        assert force.feasible, force.reason
        assert force.hand_force_norm <= scene.robot.max_hand_force
    steps = np.linalg.norm(np.diff(path[:, :3], axis=0), axis=1)
    angles = [rotation_angle(a, b) for a, b in zip(path[:-1], path[1:])]
    assert steps.max() <= 0.01 + 1e-9
    assert max(angles) <= np.radians(2.0) + 1e-9
    # Stored per-step data lines up with the path.
    assert len(plan.hand_forces) == len(plan.thicknesses) == len(path)
    if thickness == "dynamic":
        assert 0.005 < plan.thicknesses.min() <= plan.thicknesses.max() < 0.04


def test_cabinet_is_never_lifted_free(scenes, plans):
    """54 N against a 34.3 N payload: every pose is supported, the hand carries less than the weight."""
    plan = plans["cabinet_lower_table", "dynamic"]
    assert np.all(plan.contact_counts > 0)
    assert np.linalg.norm(plan.hand_forces, axis=1).max() < scenes["cabinet_lower_table"].robot.max_hand_force


def test_same_seed_same_path(scenes, plans):
    again = mjcplan.plan(scenes["tatami_flip"], thickness=0.03, sampler="project", seed=0, limits=LIMITS, optimise_motion=False,
                        friction="static" if ("tatami_flip", 0.03) in STATIC_ONLY else "kinetic")
    np.testing.assert_array_equal(again.object_path, plans["tatami_flip", 0.03].object_path)


def test_time_limit_is_respected(scenes):
    scene = scenes["tatami_flip"]
    scene_candidates(scene)[:1]  # grasp checks are kept per scene: time only the planning
    start = time.perf_counter()
    plan = mjcplan.plan(scene, thickness=0.005, sampler="uniform", seed=0, limits=RRTLimits(max_time=0.5), optimise_motion=False)
    elapsed = time.perf_counter() - start
    assert not plan.success
    assert elapsed < 0.6


def test_floating_goal_fails_saying_not_in_contact(scenes):
    scene = scenes["tatami_flip"]
    floating = goal_moved(scene, dz=0.2)
    plan = mjcplan.plan(floating, thickness=0.03, grasps=scene_candidates(scene)[:2], limits=LIMITS, optimise_motion=False)
    assert not plan.success
    assert "goal pose is invalid" in plan.reason and "not in contact" in plan.reason


def test_bad_parameters(scenes):
    scene = scenes["tatami_flip"]
    with pytest.raises(mjcplan.ParameterError, match="sampler"):
        mjcplan.plan(scene, sampler="magic")
    with pytest.raises(mjcplan.ParameterError, match="thickness"):
        mjcplan.plan(scene, thickness=-0.01)
    with pytest.raises(mjcplan.ParameterError, match="in cm"):
        mjcplan.plan(scene, thickness=1.5)
