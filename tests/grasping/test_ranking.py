"""The grasp filter on the real scenes: candidates feasible at start and goal (IK, no collision), best first;
rejections with their reasons; the lazy filter in the full filter's order, scored by its formula, within
its deadline."""

import time

import mujoco
import numpy as np
import pytest

from conftest import SCENE_NAMES
from mjcplan.grasping import grasps as grasps_types
from mjcplan.grasping.grasps import COLLIDED, FEASIBLE, UNREACHABLE
from mjcplan.grasping.ranking import LazyCandidates, filter_grasps
from mjcplan.robot.kinematics import ArmModel
from mjcplan.poses import rotation


@pytest.fixture(scope="session")
def reports(scenes, tmp_path_factory):
    import os

    os.environ["MJCPLAN_CACHE"] = str(tmp_path_factory.mktemp("grasp-cache"))
    return {name: filter_grasps(scenes[name]) for name in SCENE_NAMES}


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_candidates_reach_start_and_goal_without_collision(scenes, reports, name):
    scene = scenes[name]
    report = reports[name]
    assert len(report.candidates) >= 1
    arm = ArmModel(scene)
    model = scene.model
    data = mujoco.MjData(model)
    robot = set(scene.robot.geom_ids.tolist())
    environment = set(scene.environment_geom_ids.tolist())
    for candidate in report.candidates[:10]:
        for pose, check in ((scene.start_pose, candidate.start), (scene.goal_pose, candidate.goal)):
            assert check.status == FEASIBLE
            data.qpos[:] = arm.to_scene_qpos(check.q, pose, finger_opening=candidate.grasp.width)
            mujoco.mj_forward(model, data)
            target = candidate.grasp.tcp_pose(pose)
            tcp = data.site_xpos[scene.robot.tcp_site]
            assert np.linalg.norm(tcp - target[:3]) < 1e-3
            mat = data.site_xmat[scene.robot.tcp_site].reshape(3, 3)
            angle = np.arccos(np.clip((np.trace(rotation(target).as_matrix().T @ mat) - 1) / 2, -1, 1))
            assert angle < np.radians(0.5)
            for contact in data.contact[: data.ncon]:
                pair = {contact.geom1, contact.geom2}
                if pair & robot and pair & environment:
                    assert contact.dist > -1e-4, f"robot cuts {scene.geom_name((pair & environment).pop())}"
    # Best first.
    scores = [c.score for c in report.candidates]
    assert scores == sorted(scores)


def test_rejections_say_why(reports):
    statuses = {check.status for report in reports.values() for _, _, check in report.rejected}
    assert {COLLIDED, UNREACHABLE} <= statuses
    for report in reports.values():
        for _, _, check in report.rejected:
            assert check.detail


def test_lazy_candidates_come_in_the_full_filters_order(scenes):
    scene = scenes["cabinet_upright"]
    full = filter_grasps(scene)
    lazy = LazyCandidates(scene)
    first = lazy[:3]
    assert [c.grasp.index for c in first] == [c.grasp.index for c in full.candidates[:3]]
    assert [c.score for c in first] == [c.score for c in full.candidates[:3]]
    assert lazy._bounds  # the first three left grasps unchecked
    assert [c.grasp.index for c in lazy] == [c.grasp.index for c in full.candidates]
    with pytest.raises(IndexError):
        lazy[len(full.candidates)]
    assert sorted(g.index for g, _, _ in lazy.rejected) == sorted(g.index for g, _, _ in full.rejected)


@pytest.mark.parametrize("name", ["cabinet_upright", "tatami_flip"])
def test_the_lazy_filter_hands_out_the_brute_force_order(scenes, name):
    """Every grasp checked in full, without the lazy filter's bounds, stages or batching, and scored by
    the formula of LazyCandidates' docstring: the candidates come out in that order with those scores."""
    from mjcplan.grasping.grasps import FEASIBLE
    from mjcplan.grasping.probes import least_hand_force, probe_motions
    from mjcplan.grasping.feasibility import check_grasp, reach_possible
    from mjcplan.robot.kinematics import ArmModel

    scene = scenes[name]
    grasps = LazyCandidates(scene).grasps
    arm, probes, payload = ArmModel(scene), probe_motions(scene), scene.robot.max_hand_force
    design = np.array([0.0, 0.0, min(payload, scene.object.weight / 2)])
    expected = []
    for grasp in grasps:
        start, goal = check_grasp(scene, grasp, scene.start_pose, arm), None
        if start.status == FEASIBLE:
            goal = check_grasp(scene, grasp, scene.goal_pose, arm)
        if goal is None or goal.status != FEASIBLE:
            continue
        reach = sum(10.0 for probe, _ in probes if not reach_possible(scene, grasp.tcp_position(probe)))
        lever = max(min(least_hand_force(scene, grasp, probe, ahead) / payload, 10.0) for probe, ahead in probes) + reach
        posture = max(np.max(np.abs(arm.joint_torques(check.q, design)) / scene.robot.torque_limits) for check in (start, goal))
        forces = least_hand_force(scene, grasp, scene.start_pose), least_hand_force(scene, grasp, scene.goal_pose)
        expected.append((posture + lever + (10.0 if not np.isfinite(max(forces)) else 0.0), grasp.index))
    got = [(c.score, c.grasp.index) for c in filter_grasps(scene).candidates]
    assert len(got) > 10
    assert [i for _, i in got] == [i for _, i in sorted(expected)]
    np.testing.assert_allclose([s for s, _ in got], [s for s, _ in sorted(expected)], rtol=1e-12)


def test_lazy_checks_respect_the_deadline(scenes):
    lazy = LazyCandidates(scenes["cabinet_lower_table"])  # every grasp's lever is 10: all need IK
    with pytest.raises(grasps_types.GraspFilteringTimeout, match="time limit"):
        lazy.get(0, deadline=time.perf_counter() + 0.05)
    assert lazy.get(0).grasp.index == filter_grasps(scenes["cabinet_lower_table"]).candidates[0].grasp.index
