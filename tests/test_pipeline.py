"""plan()'s arguments and small pieces (plans themselves are tests/test_planning.py's): thickness modes,
refused arguments before any work, the metric weight; and its seams: the chosen candidate and the baseline
on the plan, the structured failure, the loop's typed stop (only for what no grasp changes), and the lazy
grasp checks in the full filter's order."""

import time
from pathlib import Path

import numpy as np
import pytest
import trimesh

import mjcplan
from conftest import goal_moved
from mjcplan.grasping import rays as ray_queries, types as grasps_types
from mjcplan.contact.compliance import dynamic_thickness
from mjcplan.errors import ParameterError
from mjcplan.grasping.ranking import LazyCandidates, filter_grasps
from mjcplan.outcomes import PlanStage, Rejection, RejectionKind, RRTStatus
from mjcplan.planning.plan import GraspAttempt, PlanFailure
from mjcplan.planning.request import check_thickness_mode
from mjcplan.planning.pipeline import grasp_independent, scene_candidates
from mjcplan.planning.space import rotation_weight
from mjcplan.planning.rrt import RRTLimits


@pytest.fixture(scope="module")
def scene():
    return mjcplan.load_scene("cabinet_upright")


def test_thickness_modes():
    assert check_thickness_mode("dynamic") == "dynamic"
    assert check_thickness_mode(0.015) == 0.015 and check_thickness_mode(np.float32(0.005)) == pytest.approx(0.005)
    for bad, words in ((0, "> 0 m"), (-0.01, "> 0 m"), (float("nan"), "> 0 m"), (1.5, "is it in cm"),
                       ("thick", "'dynamic' or a number"), ("0.005", "'dynamic' or a number"), (None, "'dynamic' or a number")):
        with pytest.raises(ParameterError, match=words):
            check_thickness_mode(bad)


@pytest.mark.parametrize("kwargs, words", [
    ({"sampler": "gaussian"}, "unknown sampler 'gaussian'"),
    ({"friction": "viscous"}, "unknown friction model 'viscous'"),
    ({"thickness": 3.0}, "is it in cm"),
])
def test_bad_arguments_are_refused_before_any_work(scene, kwargs, words):
    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match=words):
        mjcplan.plan(scene, **kwargs)
    assert time.perf_counter() - t0 < 0.5  # refused up front: no grasp filtering, no RRT


def test_no_candidate_grasp_is_a_failed_plan_with_its_reason(scene):
    result = mjcplan.plan(scene, grasps=[])
    assert not result.success and result.reason.startswith("no grasp is reachable without collision at both start and goal")
    assert "mjcplan check" in result.reason  # says where to look next
    assert result.object_path.shape == (0, 7) and result.scene_name == "cabinet_upright"
    assert result.failure.stage == mjcplan.PlanStage.GRASPS and result.failure.grasps_tried == 0


def test_a_board_no_finger_gets_under_fails_naming_the_floor():
    """The structured breakdown reaches the reason: the rejections by cause and geom."""
    board = mjcplan.load_scene(str(Path(__file__).parent / "scenes" / "board_on_floor.xml"))
    result = mjcplan.plan(board, limits=mjcplan.RRTLimits(max_time=60))
    assert not result.success and result.failure.stage == mjcplan.PlanStage.GRASPS
    assert "gripper collision with floor at start" in result.reason


def test_the_rotation_weight_is_half_the_objects_reach_from_its_centre_of_mass(scene):
    radius = np.linalg.norm(scene.object.mesh.vertices - scene.object.com, axis=1).max()
    assert rotation_weight(scene) == pytest.approx(radius / 2)
    assert 0.1 < rotation_weight(scene) < 1.0  # m per rad: of the cabinet's size


LIMITS = RRTLimits(max_time=60.0)


@pytest.fixture(scope="module")
def upright(scenes):
    scene = scenes["cabinet_upright"]
    return scene, mjcplan.plan(scene, seed=0, limits=LIMITS, baseline=True)


def test_plan_carries_its_candidate_and_the_baseline(upright):
    scene, plan = upright
    assert plan.success, plan.reason
    assert plan.candidate.grasp is plan.grasp
    assert plan.candidate is scene_candidates(scene)[plan.stats["grasp_rank"]]
    assert plan.candidate.start.status == plan.candidate.goal.status == "feasible"  # with its IK solutions
    baseline = plan.baseline_trajectory
    assert baseline is not None and len(baseline.qpos) == len(plan.object_path) == len(plan.robot_trajectory.qpos)
    # The baseline is the same path through sequential IK without the torque limit.
    assert plan.robot_trajectory.torque_limited and not baseline.torque_limited
    from mjcplan.robot.motion import optimise_robot_motion

    again = optimise_robot_motion(scene, plan.candidate, plan.object_path, plan.hand_forces, plan.hand_torques,
                                  torque_limit=False)
    np.testing.assert_array_equal(baseline.qpos, again.qpos)
    assert plan.failure is None and plan.stats["time_baseline"] > 0


def test_baseline_only_on_request(scenes, upright):
    scene, first = upright
    plan = mjcplan.plan(scene, seed=0, limits=LIMITS)
    assert plan.success and plan.baseline_trajectory is None
    np.testing.assert_array_equal(plan.object_path, first.object_path)  # the baseline changes nothing else


def test_grasp_independent_causes(scenes):
    scene = scenes["tatami_flip"]
    grasps = [c.grasp for c in scene_candidates(scene)[:5]]
    pose = scene.goal_pose
    largest = max(dynamic_thickness(scene, g.tcp_pose(pose)[:3]) for g in grasps)
    assert 0.01 < largest < 0.05
    gap = lambda value: Rejection(RejectionKind.NO_CONTACT, "not in contact", value)  # noqa: E731
    assert grasp_independent(scene, Rejection(RejectionKind.PENETRATING, "in collision", 0.002), "dynamic", grasps, pose)
    assert grasp_independent(scene, gap(1.1 * largest), "dynamic", grasps, pose)
    assert not grasp_independent(scene, gap(0.9 * largest), "dynamic", grasps, pose)  # another grasp's crust is thicker
    assert grasp_independent(scene, gap(0.02), 0.015, grasps, pose)  # a fixed crust is every grasp's
    assert grasp_independent(scene, gap(np.inf), "dynamic", grasps, pose)
    for kind in (RejectionKind.REACH, RejectionKind.PAYLOAD, RejectionKind.GRASP_LIMIT, RejectionKind.FORCE):
        assert not grasp_independent(scene, Rejection(kind, "x", 1.0), "dynamic", grasps, pose)


def test_floating_goal_stops_the_loop_with_a_structured_failure(scenes):
    scene = scenes["tatami_flip"]
    floating = goal_moved(scene, dz=0.2)
    plan = mjcplan.plan(floating, thickness="dynamic", grasps=scene_candidates(scene)[:3], limits=LIMITS, optimise_motion=False)
    assert not plan.success
    failure = plan.failure
    assert isinstance(failure, PlanFailure) and failure.stage == PlanStage.OBJECT_MOTION
    assert failure.grasps_tried == 1  # 20 cm above anything: no grasp's crust reaches, the loop stops
    attempt = failure.per_grasp[0]
    assert attempt.status == RRTStatus.GOAL_INVALID and attempt.kind == RejectionKind.NO_CONTACT
    assert failure.causes == {RejectionKind.NO_CONTACT: 1}
    assert "goal pose is invalid: not in contact" in plan.reason
    summary = failure.summary()
    assert "\n" not in summary and "1 grasp(s) tried" in summary and "no contact" in summary


def test_unreachable_goal_tries_every_grasp(scenes):
    scene = scenes["cabinet_upright"]
    far = goal_moved(scene, dy=1.5)
    plan = mjcplan.plan(far, thickness=0.03, grasps=scene_candidates(scene)[:3], limits=LIMITS, optimise_motion=False)
    assert not plan.success and plan.failure.grasps_tried == 3  # reach depends on the grasp: no early stop
    assert {a.kind for a in plan.failure.per_grasp} == {RejectionKind.REACH}
    assert plan.failure.causes == {RejectionKind.REACH: 3}
    assert plan.reason.startswith("goal pose is invalid: TCP out of reach")
    assert plan.failure.summary().startswith("3 grasp(s) tried (object motion: reach x3)")


def test_a_failed_plan_keeps_no_grasp_fields(scenes):
    """The unload with its first goal (tilted 35 deg, see the scene's header): the best grasp passes the RRT,
    but the settled path's last step onto the floor needs just over the payload with kinetic friction."""
    import dataclasses

    first_goal = np.array([1.31515072, 0.67, 0.48261996, 0.95371695, 0.0, 0.3007058, 0.0])
    scene = dataclasses.replace(scenes["tatami_unload"], goal_pose=first_goal)
    plan = mjcplan.plan(scene, seed=0, limits=LIMITS, max_grasps=1)
    assert not plan.success
    assert plan.failure.stage == PlanStage.EXECUTED_FORCES and plan.failure.per_grasp[0].kind == RejectionKind.KINETIC
    assert plan.grasp is None and plan.candidate is None and plan.robot_trajectory is None
    for field in ("object_path", "hand_forces", "hand_torques", "static_hand_forces", "thicknesses", "contact_counts"):
        assert len(getattr(plan, field)) == 0, field
    assert not any(k.startswith(("executed_", "motion_")) for k in plan.stats)
    assert plan.failure.causes and all(isinstance(k, RejectionKind) for k in plan.failure.causes)
    assert plan.attempts[0].stage == PlanStage.EXECUTED_FORCES and plan.attempts == plan.failure.per_grasp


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
    from mjcplan.grasping.types import FEASIBLE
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


@pytest.mark.parametrize("name", ["tatami_flip", "cabinet_upright", "cabinet_lower_table"])
def test_rays_against_all_faces_are_trimeshs_first_hits(scenes, name):
    """The annotation's ray query without the r-tree: the same hits and faces, also where faces tie (the
    cabinet's panels meet; there the pick follows trimesh's r-tree order without asking trimesh)."""
    mesh = scenes[name].object.mesh
    points, faces = trimesh.sample.sample_surface(mesh, 3000, seed=3)
    normals = mesh.face_normals[faces]
    origins = points - normals * 1e-6
    expected = mesh.ray.intersects_location(origins, -normals, multiple_hits=False)
    got = ray_queries.first_hits_all_faces(mesh, origins, -normals)
    a, b = np.argsort(expected[1]), np.argsort(got[1])
    np.testing.assert_array_equal(expected[1][a], got[1][b])
    np.testing.assert_array_equal(expected[0][a], got[0][b])
    np.testing.assert_array_equal(expected[2][a], got[2][b])
    if name.startswith("cabinet"):  # the tie-break is what this asks: the panels' rays tie
        from trimesh.ray.ray_triangle import ray_triangle_id

        _, rays, locations = ray_triangle_id(mesh.triangles, origins, -normals, tree=mesh.triangles_tree,
                                             triangles_normal=mesh.face_normals)
        first = {}
        for ray, distance in zip(rays, np.linalg.norm(locations - origins[rays], axis=1)):
            first.setdefault(ray, []).append(distance)
        assert sum(sorted(d)[:2].count(min(d)) == 2 for d in first.values()) > 50  # rays with two first hits


def test_the_failure_summary_says_a_later_stage_failed_not_its_rrts_success():
    """A grasp whose RRT succeeded and whose robot motion (or executed forces) then failed reads "failed",
    never "robot motion: success"."""
    attempts = (GraspAttempt(3, PlanStage.ROBOT_MOTION, RRTStatus.SUCCESS, None, "TCP 5.2 mm off the hand pose"),
                GraspAttempt(7, PlanStage.EXECUTED_FORCES, RRTStatus.SUCCESS, RejectionKind.KINETIC, "1 of 190 steps"),
                GraspAttempt(9, PlanStage.OBJECT_MOTION, RRTStatus.ITERATION_LIMIT, None, "no path"))
    summary = PlanFailure(PlanStage.ROBOT_MOTION, 3, {}, attempts).summary()
    assert summary.startswith("3 grasp(s) tried (")
    assert "robot motion: failed x1" in summary and "executed forces: kinetic friction x1" in summary
    assert "object motion: iteration limit x1" in summary and "success" not in summary
