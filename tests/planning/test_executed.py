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



def test_a_long_step_is_cut_finer_each_pose_checked(resting):
    """The tatami turned 5 deg about its centre in one step: its corners, 0.92 m out, move 8 cm. Cut so that
    no hull vertex moves more than 1 cm a step and the turn stays under 2 deg, every pose put in checked;
    the TCP alone to 5 mm. A step through invalid poses (into the table) is kept as it was."""
    from mjcplan.planning.executed import StepCutter, densify
    from mjcplan.planning.space import object_points
    from mjcplan.poses import compose, largest_displacement, rotation_angle

    scene, validity, (start, (_, _, info)), _ = resting
    turned = compose(start, np.array([0, 0, 0, np.cos(np.radians(2.5)), 0, 0, np.sin(np.radians(2.5))]))
    ok, _, turned_info = validity(turned)
    assert ok
    hull = object_points(scene)
    assert largest_displacement(hull, start, turned) > 0.07
    for points, bound in ((hull, 0.01), (validity.grasp_position[None], 0.005)):
        path, infos = densify(np.array([start, turned]), [info, turned_info], StepCutter(validity, points, bound, np.radians(2.0)))
        assert np.array_equal(path[0], start) and np.array_equal(path[-1], turned) and len(infos) == len(path)
        steps = [largest_displacement(points, a, b) for a, b in zip(path[:-1], path[1:])]
        assert max(steps) <= bound + 1e-12 and min(steps) > 0.7 * bound
        assert max(rotation_angle(a, b) for a, b in zip(path[:-1], path[1:])) <= np.radians(2.0)
        assert all(validity(pose)[0] for pose in path[1:-1])
    sunk = start.copy()
    sunk[2] -= 0.05
    path, _ = densify(np.array([start, sunk]), [info, info], StepCutter(validity, hull, 0.01, np.radians(2.0)))
    assert len(path) == 2


def test_where_the_hand_outruns_the_base_the_path_is_cut_finer_not_failed():
    """crate_turn's plan with only every 4th pose: its hand moves 32 mm a step, the base 10 mm (base_step),
    and the robot motion misses the hand pose, saying so; follow_the_hand cuts those steps (the TCP to half
    the base's step) and the motion succeeds on the finer path, every pose of it checked."""
    from mjcplan.planning.executed import follow_the_hand
    from mjcplan.robot.motion import optimise_robot_motion

    scene = mjcplan.load_scene("crate_turn")
    plan = mjcplan.plan(scene, seed=0, limits=mjcplan.RRTLimits(max_time=60))
    assert plan.success, plan.reason
    grasp = plan.grasp
    validity = ObjectMotionValidity(scene, grasp.tcp_in_object, "dynamic", grasp_width=grasp.width, grasp_depth=grasp.depth)
    keep = sorted(set(range(0, len(plan.object_path), 4)) | {len(plan.object_path) - 1})
    path = plan.object_path[keep]
    infos = [validity(pose)[2] for pose in path]
    executed = executed_hand_forces(path, infos, validity)
    coarse = optimise_robot_motion(scene, plan.candidate, path, executed.hand_forces, executed.hand_torques)
    assert not coarse.success and coarse.base_outrun is not None
    assert "more than the base can follow (base_step 10 mm a step, reached; the planner cut the path finer there): raise" in coarse.reason
    trajectory, finer, finer_infos, finer_executed = follow_the_hand(scene, plan.candidate, path, infos, validity, executed)
    assert trajectory.success, trajectory.reason
    assert len(finer) > len(path) and len(trajectory.qpos) == len(finer) == len(finer_infos) == len(finer_executed.hand_forces)
    assert all(validity(pose)[0] for pose in finer)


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


def test_a_step_missed_by_a_little_is_cut_finer_and_solved_again(supported_plan, monkeypatch):
    """A step that misses its hand pose by a little with no limit holding the arm (``missed``) is cut finer
    (the steps up to it to half of its TCP travel, each pose checked) and the motion solved again; a step
    that misses at full stretch (``missed`` None) is not."""
    from mjcplan.planning.executed import follow_the_hand
    from mjcplan.robot import motion

    scene, plan = supported_plan
    grasp = plan.grasp
    validity = ObjectMotionValidity(scene, grasp.tcp_in_object, "dynamic", grasp_width=grasp.width, grasp_depth=grasp.depth)
    path = plan.object_path
    infos = [validity(pose)[2] for pose in path]
    executed = executed_hand_forces(path, infos, validity)
    real, calls = motion.optimise_robot_motion, []

    def missing_once(scene, candidate, path, forces, torques, **kwargs):
        calls.append(len(path))
        trajectory = real(scene, candidate, path, forces, torques, **kwargs)
        return replace(trajectory, success=False, reason="missed", missed=5) if len(calls) == 1 else trajectory

    monkeypatch.setattr(motion, "optimise_robot_motion", missing_once)
    trajectory, finer, finer_infos, _ = follow_the_hand(scene, plan.candidate, path, infos, validity, executed)
    assert trajectory.success and len(calls) == 2 and len(finer) > len(path) == calls[0]
    assert all(validity(pose)[0] for pose in finer)
    calls.clear()
    monkeypatch.setattr(motion, "optimise_robot_motion",
                        lambda *a, **k: replace(real(*a, **k), success=False, reason="stretched", missed=None))
    trajectory, same, _, _ = follow_the_hand(scene, plan.candidate, path, infos, validity, executed)
    assert not trajectory.success and len(same) == len(path)
