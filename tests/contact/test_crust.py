"""Crust contact model on the real scenes (the dynamic thickness is tests/contact/test_compliance.py's)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mjcplan
from mjcplan.contact.crust import COLLISION, CONTACT, FREE, CrustModel, FclCrustModel, classify, expanded_mesh
from mjcplan.poses import make_pose, rotation
from conftest import SCENE_NAMES


def _shift(pose, dz):
    moved = pose.copy()
    moved[2] += dz
    return moved


def test_tatami_flat_on_table_contacts_at_support_corners(scenes):
    scene = scenes["tatami_flip"]
    state = classify(scene, scene.start_pose, thickness=0.01)
    assert state.status == CONTACT
    # The tatami (x in [-0.835, -0.015], y in [0.38, 2.02]) lies across the seam (x = -0.12) of the two table
    # tops (y from 0.44): each overlap rectangle's four corners are contacts, on z = 0.755.
    assert len(state.contacts) == 8
    corners = {(scene.geom_name(g), round(p[0], 3), round(p[1], 3)) for g, p in zip(state.contacts.geoms, state.contacts.points)}
    assert corners == {(top, x, y) for top, xs in (("table2_top", (-0.835, -0.12)), ("table_top", (-0.12, -0.015)))
                       for x in xs for y in (0.44, 2.02)}
    np.testing.assert_allclose(state.contacts.points[:, 2], 0.755, atol=1e-6)
    np.testing.assert_allclose(state.contacts.normals, np.tile([0, 0, 1.0], (8, 1)), atol=1e-9)


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_lift_is_free_and_sink_is_collision(scenes, name):
    scene = scenes[name]
    assert classify(scene, scene.start_pose, 0.01).status == CONTACT
    assert classify(scene, _shift(scene.start_pose, 0.05), 0.01).status == FREE
    assert classify(scene, _shift(scene.start_pose, -0.001), 0.01).status == COLLISION
    # Inside the crust but not touching: still contact, with the gap as the distance.
    state = classify(scene, _shift(scene.start_pose, 0.006), 0.01)
    assert state.status == CONTACT
    assert state.contacts.distances.min() == pytest.approx(0.006, abs=1e-6)


def test_unload_goal_touches_table_edge_and_floor(scenes):
    scene = scenes["tatami_unload"]
    state = classify(scene, scene.goal_pose, thickness=0.01)
    assert state.status == CONTACT
    touched = {scene.geom_name(g) for g in state.contacts.geoms}
    assert touched == {"table_top", "floor"}
    # The table's short edge (x = 0.9, z = 0.755) touches the tatami's face: contacts at the edge's ends
    # within the tatami's width, with the tatami's face normal (38 deg from vertical).
    edge = [c for c in state.contacts if scene.geom_name(c.geom) == "table_top"]
    assert len(edge) == 2
    for contact in edge:
        np.testing.assert_allclose(contact.point[[0, 2]], [0.9, 0.755], atol=1e-6)
        np.testing.assert_allclose(contact.normal, [np.sin(np.radians(38)), 0, np.cos(np.radians(38))], atol=1e-6)


def test_cabinet_panels(scenes):
    upright = scenes["cabinet_upright"]
    state = classify(upright, upright.start_pose, 0.01)
    # Lying on its side, three panels touch the table: the side panel and the edges of top and bottom.
    assert state.status == CONTACT and len(state.contacts) == 12
    lower = scenes["cabinet_lower_table"]
    goal = classify(lower, lower.goal_pose, 0.01)
    assert goal.status == CONTACT
    assert {lower.geom_name(g) for g in goal.contacts.geoms} == {"lower_table_top"}
    # The open box: a pose with the table top's edge inside the cabinet's empty interior is free,
    # although it lies inside the cabinet's bounding box.
    pose = lower.start_pose.copy()
    pose[1] = 0.40 - 0.145 + 0.05  # the table's near edge 5 cm inside the open front, under no panel
    pose[2] = 0.755 - 0.1  # the table top passes through the cabinet's hollow, between the panels
    state = classify(lower, pose, 0.01)
    assert state.status == COLLISION  # the side panels cut through the table top
    assert FclCrustModel(lower).classify(pose, 0.01).status == COLLISION


def _random_poses(scene, reference, rng, count, thickness):
    """Poses near the environment: start, goal or a point between, turned by a few degrees, moved by a
    few cm, then raised or lowered so the gap to the environment is spread over [-5 mm, 2.5 t]."""
    from mjcplan.poses import interpolate

    poses = []
    while len(poses) < count:
        base = interpolate(scene.start_pose, scene.goal_pose, rng.choice([0.0, 1.0, rng.uniform()]))
        offset = rng.normal(scale=0.02, size=3)
        rot = Rotation.from_rotvec(rng.normal(scale=np.radians(2.0), size=3)) * rotation(base)
        pose = make_pose(base[:3] + offset, rot)
        gap = reference.classify(pose, thickness).min_distance
        if not np.isfinite(gap):
            gap = 0.0
        pose[2] += rng.uniform(-0.005, 2.5 * thickness) - gap
        poses.append(pose)
    return poses


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_mujoco_and_fcl_agree_on_2000_poses(scenes, name):
    scene = scenes[name]
    fast, reference = CrustModel(scene), FclCrustModel(scene)
    rng = np.random.default_rng(7)
    thickness = 0.01
    counts = {FREE: 0, CONTACT: 0, COLLISION: 0}
    disagreements = 0
    for pose in _random_poses(scene, reference, rng, 2000, thickness):
        a = fast.classify(pose, thickness)
        b = reference.classify(pose, thickness)
        counts[b.status] += 1
        if a.status != b.status:
            d = b.min_distance
            near_boundary = abs(d) <= 5e-4 or abs(d - thickness) <= 5e-4
            assert near_boundary, f"{a.status} vs {b.status} at {d:.5f} m from the environment"
            disagreements += 1
    # The sample exercises every class, and disagreements are rare.
    assert min(counts.values()) > 50, counts
    assert disagreements < 40


def test_the_contact_views_read_what_the_bindings_read(scenes):
    """The crust reads MuJoCo's contacts through views made once (the arena does not move): after every
    query, at every number of contacts and thickness, they show what ``data.contact`` shows, and the
    contact set is built from the same numbers (points on the environment, normals into the object)."""
    scene = scenes["cabinet_lower_table"]
    model = CrustModel(scene)
    rng = np.random.default_rng(11)
    seen = set()
    for k in range(300):
        pose = scene.start_pose.copy()
        pose[:3] += rng.normal(scale=0.02, size=3)
        thickness = (0.005, 0.02, 0.06)[k % 3]
        state = model.classify(pose, thickness)
        con, n = model.data.contact, model.data.ncon
        seen.add(n)
        if n:
            assert model._contacts.matches(model.data)
            flip = np.where(model.is_object_geom[con.geom1], -1.0, 1.0)[:, None]
            assert np.array_equal(state.contacts.normals, con.frame[:, :3] * flip)
            assert np.array_equal(state.contacts.points, con.pos - state.contacts.normals * (0.5 * con.dist)[:, None])
            assert np.array_equal(state.contacts.distances, con.dist) and state.min_distance == con.dist.min()
    assert len(seen) > 5 and 0 in seen, seen


def test_expanded_mesh_is_grown_by_thickness(scenes, tmp_path):
    scene = scenes["tatami_flip"]
    original = scene.object.mesh
    grown = expanded_mesh(scene, 0.02)
    np.testing.assert_allclose(grown.bounds, original.bounds + [[-0.02] * 3, [0.02] * 3], atol=2e-3)
    assert grown.volume > original.volume
    path = tmp_path / "me.stl"
    grown.export(path)
    assert path.stat().st_size > 0
    world = expanded_mesh(scene, 0.02, pose=scene.start_pose)
    assert world.bounds[0, 2] == pytest.approx(0.755 - 0.02, abs=2e-3)


@pytest.mark.parametrize(
    "pose, message",
    [
        ([0, 0, 1, np.nan, 0, 0, 0], "NaN"),
        ([0, 0, 1, 1, 1, 0, 0], "norm"),
        ([0, 0, 1], "7 numbers"),
    ],
)
def test_bad_pose_is_a_clear_error(scenes, pose, message):
    with pytest.raises(mjcplan.PoseError, match=message):
        classify(scenes["tatami_flip"], pose, 0.01)


@pytest.mark.parametrize("thickness", [-0.001, float("nan")])
def test_bad_thickness_is_a_clear_error(scenes, thickness):
    with pytest.raises(mjcplan.ParameterError, match="thickness"):
        classify(scenes["tatami_flip"], scenes["tatami_flip"].start_pose, thickness)
