"""The RRT's validity check: the force constraint holds the object through the grasp's pads, a support
that carries the object alone is checked with the single-support margin, and a pose whose balance needs
two supports is leant on the second (the settling itself: tests/planning/test_executed.py)."""

import numpy as np
import pytest

import mjcplan
from mjcplan.contact.contacts import ContactSet
from conftest import SCENES
from mjcplan.planning.constraints import (SINGLE_SUPPORT_MARGIN, ForceConstraint, ObjectMotionValidity, tcp_position,
                                          tcp_rotation, touching)
from mjcplan.contact.crust import classify
from mjcplan.poses import compose, rotation
from mjcplan.contact.statics import GRASP_LIMIT, min_hand_force


def test_tcp_frame_is_pose_compose_grasp():
    rng = np.random.default_rng(0)
    for _ in range(20):
        pose, grasp = (np.r_[rng.normal(size=3), q / np.linalg.norm(q)] for q in rng.normal(size=(2, 4)))
        tcp = compose(pose, grasp)
        np.testing.assert_allclose(tcp_position(pose, grasp[:3]), tcp[:3], atol=1e-12)
        np.testing.assert_allclose(tcp_rotation(pose, grasp[3:]), rotation(tcp).as_matrix(), atol=1e-12)


@pytest.fixture(scope="module")
def lifted(scenes):
    """The tatami a tenth of the way through its flip, resting on the table, and its best grasp."""
    from mjcplan.grasping.probes import probe_poses

    scene = scenes["tatami_flip"]
    pose = probe_poses(scene, fractions=(0.1,))[0]
    return scene, pose, mjcplan.candidate_grasps(scene)[0].grasp, classify(scene, pose, 0.01).contacts


def test_force_constraint_uses_the_grasp(lifted):
    scene, pose, grasp, contacts = lifted
    constraint = ForceConstraint(scene, grasp_in_object=grasp.tcp_in_object, grasp_width=grasp.width, grasp_depth=grasp.depth)
    tcp = tcp_position(pose, grasp.tcp_in_object[:3])
    result, reason = constraint.check(pose, contacts, tcp)
    reference = min_hand_force(scene, pose, contacts, grasp_in_object=grasp.tcp_in_object, grasp_width=grasp.width,
                               grasp_depth=grasp.depth)
    assert result.feasible == reference.feasible
    assert reason == ("" if reference.feasible else f"force: {reference.reason}")
    if reference.feasible:
        np.testing.assert_allclose(result.hand_force, reference.hand_force, atol=1e-9)
        np.testing.assert_allclose(result.grasp_wrench, reference.grasp_wrench, atol=1e-9)


def test_validity_without_a_width_is_the_point_force(lifted):
    scene, pose, grasp, contacts = lifted
    point = ObjectMotionValidity(scene, grasp.tcp_in_object, 0.01)
    gripped = ObjectMotionValidity(scene, grasp.tcp_in_object, 0.01, grasp_width=grasp.width, grasp_depth=grasp.depth)
    assert point.force.grasp is None and gripped.force.grasp is not None
    assert gripped.force.grasp.width == grasp.width
    ok, reason, _ = gripped(pose)
    assert ok or "force" not in reason or GRASP_LIMIT in reason or "payload" in reason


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


def test_a_pose_that_needs_two_supports_leans_on_the_second():
    """The plank of plank_pivot leaning from the floor on the table's edge, slid 4 mm away from the edge:
    settled, only the floor touches and the grip cannot hold the rest; the check then leans it on the edge
    too (translated along the edge's normal without its vertical part, so the foot stays on the floor), and
    balances it there."""
    scene = mjcplan.load_scene(SCENES / "plank_pivot.xml")
    pose = scene.start_pose.copy()
    pose[0] -= 0.004
    alone = touching(classify(scene, pose, 0.015).contacts)
    assert 0 < len(alone) < len(touching(classify(scene, scene.start_pose, 0.015).contacts))
    for candidate in mjcplan.candidate_grasps(scene)[:6]:  # the first whose grip cannot hold the plank on its foot
        grasp = candidate.grasp
        validity = ObjectMotionValidity(scene, grasp.tcp_in_object, 0.015, grasp_width=grasp.width,
                                        grasp_depth=grasp.depth)
        if validity.force.check(pose, alone, tcp_position(pose, grasp.tcp_in_object[:3]))[1]:
            break
    else:
        pytest.fail("every grasp holds the plank on its foot alone")
    ok, reason, info = validity(pose)
    assert ok, reason
    supports = touching(info.contacts)
    assert len(set(supports.geoms.tolist())) == 2  # the floor and the table's top (its edge)
    assert abs(info.settled[2] - pose[2]) < 1e-9 and np.linalg.norm(info.settled[:3] - pose[:3]) <= 0.015
