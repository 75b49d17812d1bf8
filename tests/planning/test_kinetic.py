"""Kinetic friction on the RRT's edges and the executed forces of a settled path (docs/design.md §6).

The planned tatami_unload path is re-checked through public functions: every step whose contacts slide
has a feasible kinetic QP (no fallback to the static force), and only supports within SUPPORT_GAP carry
load; a plank pushed on the table costs the hand the friction force. The pieces are checked on their own
with their modules: slip directions in tests/contact/test_contacts.py, a support beyond the gap in
tests/planning/test_executed.py, the single-support margin in tests/planning/test_constraints.py, the RRT's
execution order in tests/planning/test_rrt.py."""

import numpy as np
import pytest

import mjcplan
from mjcplan.planning.constraints import ObjectMotionValidity
from mjcplan.contact.contacts import slip_directions
from mjcplan.contact.crust import classify
from mjcplan.planning.executed import executed_hand_forces
from mjcplan.planning.rrt import RRTLimits
from mjcplan.contact.statics import min_hand_force


def test_kinetic_friction_costs_the_hand_the_friction_force(scenes):
    """A plank sliding on the table, pushed through its centre: with kinetic friction the hand must
    supply μ·N horizontally; the static QP needs no horizontal force at all."""
    scene = scenes["tatami_unload"]
    pose = scene.start_pose.copy()
    state = classify(scene, pose, 0.01)
    point = pose[:3] + np.array([0.0, 0.0, 0.0])
    static = min_hand_force(scene, pose, state.contacts, point)
    moved = pose.copy()
    moved[0] += 0.005
    kinetic = min_hand_force(scene, pose, state.contacts, point, sliding_directions=slip_directions(pose, moved, state.contacts))
    assert static.feasible and kinetic.feasible
    assert abs(static.hand_force[0]) < 1e-6
    weight = scene.object.mass * 9.81
    # The least hand force trades lift against friction: F_x = μ (W − F_z).
    assert kinetic.hand_force[0] == pytest.approx(0.5 * (weight - kinetic.hand_force[2]), rel=1e-3)


@pytest.fixture(scope="module")
def unload_plan(scenes):
    return mjcplan.plan(scenes["tatami_unload"], seed=0, optimise_motion=False, limits=RRTLimits(max_time=100))


def test_planned_unload_has_no_kinetic_fallback(scenes, unload_plan):
    """Every step of the planned path re-checked: the kinetic QP (only touching supports) is feasible."""
    scene, plan = scenes["tatami_unload"], unload_plan
    assert plan.success, plan.reason
    assert plan.stats["executed_infeasible"] == 0
    assert plan.stats["motion_sliding"] > 0 and plan.stats["executed_sliding"] > 0.5 * len(plan.object_path)
    grasp = plan.grasp
    validity = ObjectMotionValidity(scene, grasp.tcp_in_object, "dynamic", grasp_width=grasp.width, grasp_depth=grasp.depth)
    infos = []
    for pose in plan.object_path:
        ok, reason, info = validity(pose)
        assert ok, reason
        infos.append(info)
    executed = executed_hand_forces(plan.object_path, infos, validity)
    assert executed.infeasible == ()
    np.testing.assert_allclose(executed.hand_forces, plan.hand_forces, atol=1e-4)
    assert np.linalg.norm(plan.hand_forces, axis=1).max() <= scene.robot.max_hand_force + 1e-9
