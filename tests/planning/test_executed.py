"""From a crust path to what is executed: supports beyond the gap dropped, a hovering pose lowered onto its
support, and the executed hand force with only the touching supports (nothing falls back to the static
force). The tatami resting flat on its table, held by its best grasp, in a 1 cm crust."""

import numpy as np
import pytest

import mjcplan
from mjcplan.contact.contacts import ContactSet
from mjcplan.planning.constraints import ObjectMotionValidity
from mjcplan.planning.executed import SETTLE_GAP, SUPPORT_GAP, executed_hand_forces, settle_path, touching


@pytest.fixture(scope="module")
def resting(scenes):
    """(scene, validity, the start pose and its check, the start raised 6 mm and its check)."""
    scene = scenes["tatami_flip"]
    grasp = mjcplan.candidate_grasps(scene)[0].grasp
    validity = ObjectMotionValidity(scene, grasp.tcp_in_object, 0.01, grasp_width=grasp.width, grasp_depth=grasp.depth)
    raised = scene.start_pose.copy()
    raised[2] += 0.006
    return scene, validity, (scene.start_pose, validity(scene.start_pose)), (raised, validity(raised))


def test_a_support_beyond_the_gap_is_dropped():
    contacts = ContactSet.from_points([[0, 0, 0], [1, 0, 0]], [[0, 0, 1], [0, 0, 1]], distances=[0.0005, SUPPORT_GAP + 1e-4])
    kept = touching(contacts)
    assert len(kept) == 1 and kept.distances[0] == pytest.approx(0.0005)



def test_contacts_all_within_the_gap_are_the_same_set():
    contacts = ContactSet.from_points([[0, 0, 0], [1, 0, 0]], [[0, 0, 1], [0, 0, 1]], distances=[0.0, SUPPORT_GAP])
    assert touching(contacts) is contacts  # executed_hand_forces reuses the pose's own static QP then


def test_a_pose_hovering_in_the_crust_is_lowered_onto_its_support(resting):
    scene, validity, (start, _), (raised, (ok, _, info)) = resting
    assert ok and info.contacts.distances.min() == pytest.approx(0.006)  # valid: within the 1 cm crust
    path, infos = settle_path(scene, np.array([raised]), [info], validity)
    np.testing.assert_allclose(path[0], start + [0, 0, SETTLE_GAP, 0, 0, 0, 0], atol=1e-12)  # along the table's normal
    assert infos[0].contacts.distances.min() == pytest.approx(SETTLE_GAP)


def test_executed_forces_resting_need_nothing_and_hovering_drops_every_support(resting):
    """Resting on the table the hand pushes nothing; 6 mm above it no support touches, so the grip alone
    would have to hold the 2.5 kg tatami by its edge: every step infeasible, with the grasp's reason, and
    its force left as the pose's own check found it (no fallback to the static force)."""
    _, validity, (start, (_, _, info)), (raised, (_, _, hover)) = resting
    rest = executed_hand_forces(np.array([start, start]), [info, info], validity)
    assert rest.infeasible == () and rest.dropped_supports == 0 and rest.sliding == 0
    assert np.linalg.norm(rest.hand_forces, axis=1).max() < 1e-6
    lifted = executed_hand_forces(np.array([raised, raised]), [hover, hover], validity)
    assert lifted.infeasible == (0, 1) and lifted.dropped_supports == 2 * len(hover.contacts) > 0
    assert all("grasp cannot transmit" in reason for reason in lifted.reasons)
    np.testing.assert_array_equal(lifted.hand_forces, [hover.hand_force, hover.hand_force])
