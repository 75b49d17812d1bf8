"""The example tasks of mjcf/scenes/ (one kind of contact each: pushing, turning, tumbling, leaning on a wall,
pivoting; see mjcf/README.md): each plans with the default (kinetic) planner, keeps contact with the
environment at every step of its path, needs that contact (the grip alone cannot hold the object anywhere
along the path), and holds in physics with the friction grasp at 30 N (torques within the limits, in-hand
slip within 5 mm / 3 deg, the hand's force within the payload, at the goal after hold and after the hand
lets go)."""

import numpy as np
import pytest

import mjcplan
from conftest import EXAMPLE_SCENES, SCENES
from mjcplan.planning.constraints import ForceConstraint
from mjcplan.contact.contacts import ContactSet


@pytest.fixture(scope="module", params=EXAMPLE_SCENES)
def planned(request):
    scene = mjcplan.load_scene(SCENES / f"{request.param}.xml")
    plan = mjcplan.plan(scene, seed=0, limits=mjcplan.RRTLimits(max_time=60))
    assert plan.success, plan.reason
    return scene, plan


def test_example_plans_in_contact_and_holds_with_the_friction_grasp(planned):
    scene, plan = planned
    assert np.all(plan.contact_counts > 0), plan.contact_counts  # the environment carries the object throughout
    report = mjcplan.replay(scene, plan, grasp="friction")
    assert report.ok, report.verdict


def test_example_needs_the_environment(planned):
    """What makes the method matter: with the planned grasp and no support, the force QP has no balance at
    any pose of the path (too heavy for the payload, or a moment beyond what the two pads transmit)."""
    scene, plan = planned
    grasp = plan.grasp
    alone = ForceConstraint(scene, grasp_in_object=grasp.tcp_in_object, grasp_width=grasp.width, grasp_depth=grasp.depth)
    for pose in plan.object_path[:: max(1, len(plan.object_path) // 8)]:
        result, _ = alone.check(pose, ContactSet.empty(), grasp.tcp_pose(pose)[:3])
        assert not result.feasible, f"{scene.name}: the grip alone holds the object at {np.round(pose, 3)}"
