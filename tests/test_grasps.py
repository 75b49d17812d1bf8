"""Grasp annotation and filtering on the real scenes."""

import mujoco
import numpy as np
import pytest
import trimesh

from mjcplan.grasping.types import COLLIDED, FEASIBLE, UNREACHABLE, Grasp
from mjcplan.grasping.annotation import annotate_grasps
from mjcplan.grasping.feasibility import check_grasp
from mjcplan.grasping.ranking import filter_grasps
from mjcplan.robot.kinematics import ArmModel
from mjcplan.poses import make_pose, rotation
from conftest import ROOT, SCENE_NAMES


@pytest.fixture(scope="session")
def reports(scenes, tmp_path_factory):
    import os

    os.environ["MJCPLAN_CACHE"] = str(tmp_path_factory.mktemp("grasp-cache"))
    return {name: filter_grasps(scenes[name]) for name in SCENE_NAMES}


@pytest.mark.parametrize("name", ["tatami_flip", "tatami_unload"])
def test_tatami_grasps_hold_a_3cm_edge(scenes, name):
    scene = scenes[name]
    grasp_set = annotate_grasps(scene)
    assert len(grasp_set.grasps) > 50
    assert grasp_set.infeasible_width > 0  # the 82 cm and 164 cm spans were seen and refused
    for grasp in grasp_set.grasps:
        assert grasp.width == pytest.approx(0.03, abs=1e-3)
        assert abs(grasp.closing_axis @ [0, 0, 1]) > 0.99  # closing through the thickness
        assert 0.008 <= grasp.depth <= 0.06


@pytest.mark.parametrize("name", ["cabinet_lower_table", "cabinet_upright"])
def test_cabinet_grasps_hold_a_panel_edge(scenes, name):
    grasp_set = annotate_grasps(scenes[name])
    assert len(grasp_set.grasps) > 20
    for grasp in grasp_set.grasps:
        assert grasp.width == pytest.approx(0.018, abs=1e-3)


def test_annotation_is_deterministic_for_a_seed(scenes):
    a = annotate_grasps(scenes["cabinet_upright"], seed=3, use_cache=False)
    b = annotate_grasps(scenes["cabinet_upright"], seed=3, use_cache=False)
    assert len(a.grasps) == len(b.grasps)
    np.testing.assert_array_equal([g.tcp_in_object for g in a.grasps], [g.tcp_in_object for g in b.grasps])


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


def test_grasp_under_the_table_is_collided(scenes):
    scene = scenes["tatami_flip"]
    # TCP inside the work table's top (x > -0.12), approaching upwards, under the tatami.
    frame = np.column_stack([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]])
    from scipy.spatial.transform import Rotation

    tcp_world = make_pose([-0.06, 1.1, 0.74], Rotation.from_matrix(frame))
    from mjcplan.poses import compose, inverse

    grasp = Grasp(compose(inverse(scene.start_pose), tcp_world), 0.03, 0.015, -1)
    check = check_grasp(scene, grasp, scene.start_pose)
    assert check.status == COLLIDED and "table_top" in check.detail


def test_grasp_3m_away_is_unreachable(scenes):
    scene = scenes["tatami_flip"]
    from scipy.spatial.transform import Rotation

    from mjcplan.poses import compose, inverse

    tcp_world = make_pose([0.0, 3.0, 0.8], Rotation.identity())
    grasp = Grasp(compose(inverse(scene.start_pose), tcp_world), 0.03, 0.015, -1)
    assert check_grasp(scene, grasp, scene.start_pose).status == UNREACHABLE


@pytest.mark.parametrize("name", ["tatami_flip", "cabinet_upright"])
def test_rays_within_a_reach_find_the_full_querys_first_hits(scenes, name):
    """The annotation's short ray queries: every first hit within ``reach`` is the full query's (location
    and face normal, bit for bit), and the two-pass query is the full one for every ray."""
    from mjcplan.grasping import rays as grasps_module

    mesh = scenes[name].object.mesh
    rng = np.random.default_rng(5)
    points, faces = trimesh.sample.sample_surface(mesh, 2000, seed=5)
    inward = -mesh.face_normals[faces]
    directions = np.concatenate([inward, rng.normal(size=(2000, 3))])
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    origins = np.concatenate([points + 1e-6 * inward, points + 0.01 * inward])
    full = grasps_module.first_hits(mesh, origins, directions, None)
    by_ray = {int(r): (p, mesh.face_normals[f]) for p, r, f in zip(*full)}
    reach = 0.03
    short = grasps_module.first_hits(mesh, origins, directions, None, reach=reach)
    within = 0
    for p, r, f in zip(*short):
        if np.dot(p - origins[r], directions[r]) <= reach:
            within += 1
            assert np.array_equal(p, by_ray[int(r)][0]) and np.array_equal(mesh.face_normals[f], by_ray[int(r)][1])
    assert within > 500
    two_pass = grasps_module.first_hits_near_first(mesh, origins, directions, None, reach)
    assert sorted(two_pass[1].tolist()) == sorted(by_ray)
    for p, r, f in zip(*two_pass):
        assert np.array_equal(p, by_ray[int(r)][0]) and np.array_equal(mesh.face_normals[f], by_ray[int(r)][1])


def test_the_vectorised_box_test_answers_as_fcl_near_contact():
    """The annotation's gripper-object test (:func:`mjcplan.grasping.overlap.boxes_overlap`) against FCL's box-box
    collide, on pairs placed near contact (a third of them with parallel axes, where the edge axes are
    degenerate): the same answer for every pair."""
    import fcl
    from scipy.spatial.transform import Rotation

    from mjcplan.grasping.overlap import boxes_overlap

    rng = np.random.default_rng(7)
    n = 3000
    a, b = rng.uniform(0.005, 0.05, (n, 3)), rng.uniform(0.005, 0.3, (n, 3))
    RA, RB = Rotation.random(n, random_state=1).as_matrix(), Rotation.random(n, random_state=2).as_matrix()
    RB[: n // 3] = RA[: n // 3]
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    cb = direction * rng.uniform(0.0, 1.0, (n, 1)) * (np.linalg.norm(a, axis=1) + np.linalg.norm(b, axis=1))[:, None]
    got = boxes_overlap(np.zeros((n, 3)), RA, a, cb, RB, b)
    request = fcl.CollisionRequest()
    expected = [fcl.collide(fcl.CollisionObject(fcl.Box(*(2 * a[k])), fcl.Transform(RA[k], np.zeros(3))),
                            fcl.CollisionObject(fcl.Box(*(2 * b[k])), fcl.Transform(RB[k], cb[k])), request,
                            fcl.CollisionResult()) > 0 for k in range(n)]
    assert 0.3 < np.mean(expected) < 0.8  # near contact: both answers are common
    np.testing.assert_array_equal(got, expected)


def test_the_gripper_object_test_with_a_geom_that_is_not_a_box(tmp_path):
    """An object of a box and a cylinder: the box by the vectorised test, the cylinder by FCL; every answer
    the one of FCL asked for each gripper box against each of the object's geoms (poses near the object,
    half of them cutting it)."""
    import fcl
    from scipy.spatial.transform import Rotation

    import mjcplan
    from mjcplan.contact.crust import FclCrustModel
    from mjcplan.grasping.overlap import GripperObjectTest
    from mjcplan.grasping.annotation import gripper_boxes

    mjcf = ROOT / "mjcf"
    robot = "0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042"
    path = tmp_path / "mixed.xml"
    path.write_text(f"""<mujoco model="mixed">
      <include file="{mjcf}/mobile_xarm7.xml"/>
      <include file="{mjcf}/common/environment.xml"/>
      <worldbody>
        <frame pos="0 0.77 0"><include file="{mjcf}/common/work_table.xml"/></frame>
        <body name="object" pos="0 0.7 0.9"><freejoint/>
          <geom type="box" size="0.15 0.1 0.02" mass="1"/>
          <geom type="cylinder" size="0.03 0.08" pos="0.1 0 0.1" mass="0.5"/>
        </body>
      </worldbody>
      <keyframe>
        <key name="start" qpos="{robot} 0 0.7 0.9 1 0 0 0"/>
        <key name="goal" qpos="{robot} 0.1 0.7 0.9 1 0 0 0"/>
      </keyframe>
    </mujoco>""")
    scene = mjcplan.load_scene(path)
    boxes = gripper_boxes(ArmModel(scene))
    test = GripperObjectTest(scene, boxes)
    assert len(test.part_half) == 1 and len(test.parts) == 1
    rng = np.random.default_rng(3)
    rots = Rotation.random(400, random_state=4).as_matrix()
    tcps = np.concatenate([rng.uniform([-0.25, -0.2, -0.1], [0.25, 0.2, 0.25], (400, 3)),
                           Rotation.from_matrix(rots).as_quat()[:, [3, 0, 1, 2]]], axis=1)
    parts = [fcl.CollisionObject(*FclCrustModel._fcl_geometry(scene.model, int(g), world=False)) for g in scene.object.geom_ids]
    request = fcl.CollisionRequest()
    expected = []
    for tcp, rot in zip(tcps, rots):
        cut = False
        for size, pose in boxes:
            local = rotation(pose).as_matrix()
            gripper = fcl.CollisionObject(fcl.Box(*(2 * size)), fcl.Transform(rot @ local, rot @ pose[:3] + tcp[:3]))
            cut |= any(fcl.collide(gripper, part, request, fcl.CollisionResult()) > 0 for part in parts)
        expected.append(cut)
    assert 0.2 < np.mean(expected) < 0.8
    np.testing.assert_array_equal(test.cuts(tcps, rots), expected)
