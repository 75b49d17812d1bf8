"""Kinetic friction on the RRT's edges and the executed forces of a settled path (docs/design.md §6).

The planned tatami_unload path is re-checked through public functions: every step whose contacts slide
has a feasible kinetic QP (no fallback to the static force), and only supports within SUPPORT_GAP carry
load. The pieces are checked on their own too: slip directions of a sliding plank, a support beyond the
gap that carries nothing, the single-support margin, and the RRT's execution order on a goal tree."""

import numpy as np
import pytest

import mjcplan
from mjcplan.planning.constraints import SINGLE_SUPPORT_MARGIN, ObjectMotionValidity
from mjcplan.contact.contacts import SLIP_PER_STEP, slip_directions
from mjcplan.contact.contacts import ContactSet
from mjcplan.contact.crust import classify
from mjcplan.planning.executed import SUPPORT_GAP, executed_hand_forces, touching
from mjcplan.planning.rrt import RRT, RRTLimits, RRTSettings
from mjcplan.contact.statics import min_hand_force


def test_slip_directions_of_a_translation_and_of_a_point_that_does_not_move():
    pose = np.array([0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0])
    moved = pose.copy()
    moved[0] += 0.005
    moved[2] += 0.003  # the normal part of the motion is not slip
    contacts = ContactSet.from_points([[0.1, 0.2, 0.485], [-0.1, 0.2, 0.485]], [[0, 0, 1], [0, 0, 1]])
    np.testing.assert_allclose(slip_directions(pose, moved, contacts), [[1, 0, 0], [1, 0, 0]], atol=1e-12)
    small = pose.copy()
    small[0] += 0.5 * SLIP_PER_STEP
    assert slip_directions(pose, small, contacts) is None


def test_a_support_beyond_the_gap_is_dropped():
    contacts = ContactSet.from_points([[0, 0, 0], [1, 0, 0]], [[0, 0, 1], [0, 0, 1]], distances=[0.0005, SUPPORT_GAP + 1e-4])
    kept = touching(contacts)
    assert len(kept) == 1 and kept.distances[0] == pytest.approx(0.0005)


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


def test_one_support_alone_is_checked_with_less_friction(scenes):
    scene = scenes["cabinet_upright"]
    candidate = mjcplan.candidate_grasps(scene)[0]
    grasp = candidate.grasp
    validity = ObjectMotionValidity(scene, grasp.tcp_in_object, 0.01, grasp_width=grasp.width, grasp_depth=grasp.depth)
    ok, _, info = validity(scene.start_pose)
    assert ok
    single = ContactSet(info.contacts.points[:1], info.contacts.normals[:1], info.contacts.distances[:1], info.contacts.geoms[:1])
    result, _, sliding = validity.force.step(scene.start_pose, scene.start_pose, single, info.tcp)
    assert result is not None and not sliding  # checked although nothing slides
    assert SINGLE_SUPPORT_MARGIN == pytest.approx(0.1)


class _Line:
    """A 1-D toy: poses move along x; the motion hook records the order it is shown each edge in."""

    def __init__(self):
        self.orders = []

    def sample(self, rng):
        pose = np.array([rng.uniform(0, 1), 0, 0, 1, 0, 0, 0.0])
        return pose

    def refine(self, pose, rng):
        return pose

    def validity(self, pose):
        return True, "", float(pose[0])

    def motion(self, poses, infos):
        self.orders.append([p[0] for p in poses])
        assert [p[0] for p in poses] == list(infos)  # infos travel with their poses
        return True, ""


def test_rrt_shows_each_edge_in_execution_order():
    toy = _Line()
    settings = RRTSettings(max_translation_step=0.2, goal_translation_tolerance=0.25, rotation_weight=0.1)
    rrt = RRT(toy, toy.validity, settings, RRTLimits(max_iterations=200, smoothing_iterations=0), motion=toy.motion)
    start, goal = np.array([0, 0, 0, 1, 0, 0, 0.0]), np.array([1, 0, 0, 1, 0, 0, 0.0])
    result = rrt.plan(start, goal, seed=0)
    assert result.success and toy.orders
    # The path runs start -> goal; each checked edge, shown in execution order, is a stretch of it
    # walked in the same sense.
    xs = result.path[:, 0]
    assert np.all(np.diff(xs) > 0)
    for order in toy.orders:
        assert np.all(np.diff(order) != 0)
    final = [o for o in toy.orders if set(np.round(o, 9)) <= set(np.round(np.r_[0.0, xs], 9)) and len(o) > 1]
    assert final and all(np.all(np.diff(o) > 0) for o in final)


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
