"""From a crust path to what is executed: supports beyond the gap dropped, a hovering pose checked and
executed on its support (poses inserted where settled neighbours are too far apart), the executed hand
force with only the touching supports (nothing falls back to the static force), and the failure that says
where a path hovers. The tatami resting flat on its table, held by its best grasp, in a 1 cm crust."""

from dataclasses import replace

import numpy as np
import pytest

import mjcplan
from mjcplan.contact.contacts import ContactSet
from mjcplan.planning.constraints import NodeInfo, ObjectMotionValidity
from mjcplan.planning.executed import (
    SETTLE_GAP,
    SUPPORT_GAP,
    executed_failure,
    executed_hand_forces,
    settle_path,
    touching,
)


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


def test_a_pose_hovering_in_the_crust_is_checked_and_executed_on_its_support(resting):
    """6 mm above the table, within the 1 cm crust: the check settles it along the table's normal and
    balances it there, on the supports that touch; the settled path is that pose."""
    scene, validity, (start, _), (raised, (ok, _, info)) = resting
    assert ok and info.contacts.distances.min() == pytest.approx(SETTLE_GAP)
    np.testing.assert_allclose(info.settled, start + [0, 0, SETTLE_GAP, 0, 0, 0, 0], atol=1e-12)
    assert np.linalg.norm(info.hand_force) < 1e-6  # the table carries the tatami: the hand pushes nothing
    path, infos = settle_path(scene, np.array([raised]), [info], validity)
    np.testing.assert_allclose(path[0], info.settled, atol=0)
    assert infos[0] is info


def test_settled_neighbours_too_far_apart_get_poses_between(resting):
    """Where settling moves neighbours by different amounts (the nearest support changes, a turn lifts a
    far corner) their settled poses can be farther apart than the crust poses. Here a check whose settled
    pose rises 1.5 mm per mm along x: two crust poses 9 mm apart settle 16 mm apart, and settling inserts
    the checked, settled pose halfway between them, so every executed step is within the 1 cm spacing."""
    scene, validity, (start, _), _ = resting

    def rising(pose):
        ok, reason, info = validity(pose)
        return ok, reason, replace(info, settled=info.settled + [0.0, 0.0, 1.5 * (pose[0] - start[0]), 0, 0, 0, 0])

    a, b = start.copy(), start.copy()
    b[0] += 0.009
    ends = [rising(a)[2], rising(b)[2]]
    assert np.linalg.norm(ends[1].settled[:3] - ends[0].settled[:3]) > 0.016
    path, infos = settle_path(scene, np.array([a, b]), ends, rising)
    assert len(path) == len(infos) == 3 and path[1][0] == pytest.approx(start[0] + 0.0045)
    np.testing.assert_allclose(path[1], infos[1].settled, atol=0)
    assert np.linalg.norm(np.diff(path[:, :3], axis=0), axis=1).max() <= 0.01


def test_executed_forces_resting_need_nothing_and_hovering_drops_every_support(resting):
    """Resting on the table the hand pushes nothing; a path 6 mm above it (its crust contacts, unsettled)
    has no support touching, so the grip alone would have to hold the 2.5 kg tatami by its edge: every
    step infeasible, with the grasp's reason, its force left as the pose's own check found it (no fallback
    to the static force), and the failure says where it hovers, how high, above what and what to try."""
    scene, validity, (start, (_, _, info)), (raised, _) = resting
    rest = executed_hand_forces(np.array([start, start]), [info, info], validity)
    assert rest.infeasible == () and rest.dropped_supports == 0 and rest.sliding == 0
    assert np.linalg.norm(rest.hand_forces, axis=1).max() < 1e-6
    state = validity.crust.crust.classify_unchecked(raised, 0.01)
    hover = NodeInfo(info.tcp + [0, 0, 0.006], 0.01, state.contacts, info.hand_force, info.hand_torque)
    lifted = executed_hand_forces(np.array([raised, raised]), [hover, hover], validity)
    assert lifted.infeasible == (0, 1) and lifted.dropped_supports == 2 * len(hover.contacts) > 0
    assert all("grasp cannot transmit" in reason for reason in lifted.reasons)
    np.testing.assert_array_equal(lifted.hand_forces, [hover.hand_force, hover.hand_force])
    assert [h[0] for h in lifted.hovering] == [0, 1] and lifted.hovering[0][1] == pytest.approx(0.006)
    message = executed_failure(scene, lifted, 2)
    assert "nothing touches on steps 0-1: the path runs 6 mm above table" in message and "try " in message


def test_the_papers_check_is_lowered_after_planning(resting):
    """With ``settle=False`` (the paper's check, static friction) the raised pose is valid on its crust
    contacts as it is; settle_path lowers it onto the table, where it passes the check too."""
    scene, validity, (start, _), (raised, _) = resting
    grasp = mjcplan.candidate_grasps(scene)[0].grasp
    paper = ObjectMotionValidity(scene, grasp.tcp_in_object, 0.01, grasp_width=grasp.width, grasp_depth=grasp.depth,
                                 settle=False)
    ok, _, info = paper(raised)
    assert ok and info.settled is None and info.contacts.distances.min() == pytest.approx(0.006)
    path, infos = settle_path(scene, np.array([raised]), [info], paper)
    np.testing.assert_allclose(path[0], start + [0, 0, SETTLE_GAP, 0, 0, 0, 0], atol=1e-12)
    assert infos[0].contacts.distances.min() == pytest.approx(SETTLE_GAP)
