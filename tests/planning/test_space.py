"""The object-pose space: its metric, steering and edges, checked against hand-computed poses; the rotation
weight a scene gives it."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mjcplan
from mjcplan.errors import ParameterError
from mjcplan.planning.rrt import RRTSettings
from mjcplan.planning.space import PoseSpace, object_points, on_object, rotation_weight
from mjcplan.poses import (
    compose,
    largest_displacement,
    make_pose,
    rotation_angle,
    screw_interpolate,
    screw_travel,
    transform_points,
)


@pytest.fixture(scope="module")
def scene():
    return mjcplan.load_scene("cabinet_upright")


SPACE = PoseSpace(rotation_weight=0.2, max_translation_step=0.03, max_rotation_step=np.radians(6.0),
                  edge_translation_resolution=0.009, edge_rotation_resolution=np.radians(1.8))


def pose(xyz, rotvec=(0, 0, 0)):
    return make_pose(np.asarray(xyz, float), Rotation.from_rotvec(rotvec))


def test_the_metric_is_travel_plus_weighted_turn():
    a, b = pose([0, 0, 0]), pose([0.3, 0.4, 0], [0, 0, 0.5])
    assert SPACE.distance(np.array([a, b]), b) == pytest.approx([0.5 + 0.2 * 0.5, 0.0], abs=1e-12)
    path = [a, pose([0.3, 0, 0]), b]
    assert SPACE.path_length(path) == pytest.approx(0.3 + 0.4 + 0.2 * 0.5, abs=1e-12)


def test_a_step_is_bounded_by_both_limits_and_a_near_target_is_reached():
    a, far = pose([0, 0, 0]), pose([1.0, 0, 0], [0, 0, 1.0])
    fraction = min(0.03 / 1.0, np.radians(6.0) / 1.0)
    linear = PoseSpace(rotation_weight=0.2, steering="linear").steer(a, far)
    assert np.linalg.norm(linear[:3] - a[:3]) == pytest.approx(0.03) and rotation_angle(a, linear) <= np.radians(6.0) + 1e-9
    # Along the screw the same fraction of the motion: the origin rides a helix, so it may move a little
    # more than that fraction of the chord (here 0.031 m for a 0.03 m bound); the turn is bounded exactly.
    screw = SPACE.steer(a, far)
    assert np.allclose(screw, screw_interpolate(a, far, fraction)) and rotation_angle(a, screw) == pytest.approx(0.03)
    near = pose([0.01, 0, 0], [0, 0, 0.02])
    assert np.array_equal(SPACE.steer(a, near), near)


def test_screw_steering_keeps_a_pivot_in_place_and_linear_does_not():
    """An object turning about an edge moves on a screw: the edge's points stay where they are."""
    pivot_local = np.array([0.5, 0.0, 0.0])  # a point on the turning axis (parallel to y through it)
    a = pose([0, 0, 0])
    turn = Rotation.from_rotvec([0, np.pi / 2, 0])
    b = make_pose(pivot_local - turn.apply(pivot_local), turn)  # turned 90 deg about the axis through the pivot
    for steering, moves in (("screw", False), ("linear", True)):
        step = PoseSpace(rotation_weight=0.2, steering=steering).steer(a, b)
        moved = np.linalg.norm(transform_points(step, pivot_local[None])[0] - pivot_local)
        assert bool(moved > 1e-3) is moves, (steering, moved)


def test_an_edge_ends_at_its_target_its_poses_within_the_resolutions():
    a, b = pose([0, 0, 0.1]), pose([0.2, -0.1, 0.15], [0.4, 0.1, 0.7])
    poses = np.array(SPACE.edge_poses(a, b))
    assert np.array_equal(poses[-1], b) and not np.array_equal(poses[0], a)
    chain = np.vstack([a, poses])
    assert np.linalg.norm(np.diff(chain[:, :3], axis=0), axis=1).max() <= 0.009 + 1e-12
    assert max(rotation_angle(p, q) for p, q in zip(chain[:-1], chain[1:])) <= np.radians(1.8) + 1e-9


def test_edges_are_screws_whatever_the_steering():
    """The edge between two nodes is the screw motion in both spaces (a linear space steers differently)."""
    a, b = pose([0, 0, 0]), pose([0.1, 0.05, 0], [0, 0, 0.6])
    linear = PoseSpace(rotation_weight=0.2, steering="linear").edge_poses(a, b)
    screw = PoseSpace(rotation_weight=0.2, steering="screw").edge_poses(a, b)
    assert np.array_equal(np.array(linear), np.array(screw))


def test_the_space_of_rrt_settings_and_the_scenes_weight(scenes):
    settings = RRTSettings(rotation_weight=0.42, max_translation_step=0.02, steer="linear")
    space = PoseSpace.from_settings(settings)
    assert (space.rotation_weight, space.max_translation_step, space.steering) == (0.42, 0.02, "linear")
    scene = scenes["cabinet_upright"]
    reach = np.linalg.norm(scene.object.mesh.vertices - scene.object.com, axis=1).max()
    assert rotation_weight(scene) == pytest.approx(reach / 2)


def test_the_rotation_weight_is_half_the_objects_reach_from_its_centre_of_mass(scene):
    radius = np.linalg.norm(scene.object.mesh.vertices - scene.object.com, axis=1).max()
    assert rotation_weight(scene) == pytest.approx(radius / 2)
    assert 0.1 < rotation_weight(scene) < 1.0  # m per rad: of the cabinet's size


# --- measured on the object, not at its frame (docs/design.md §7) -------------------------------------------

BEAM = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.02, 0.02) for z in (-0.02, 0.02)])  # a 1 m beam's corners


def moved(space: PoseSpace, offset) -> tuple[PoseSpace, np.ndarray]:
    """The same object with its frame moved by ``offset`` (object frame): the space of its points there, and
    the pose of the new frame in the old one."""
    shift = np.concatenate([offset, [1.0, 0, 0, 0]])
    return PoseSpace(**{**space.__dict__, "points": space.points - offset, "centre": space.centre - offset}), shift


def test_a_far_corner_moves_no_more_than_the_resolution_between_edge_poses():
    """A beam yawed 90 deg about one end: its edge poses are cut so that its free end, 1 m from the
    pivot, moves at most 9 mm between checks (the frame's origin at the centre, 0.5 m from the pivot,
    moving 9 mm left the end 18 mm apart), and every corner's displacement is at most its helix's travel."""
    space = PoseSpace(rotation_weight=0.25, points=BEAM, centre=np.zeros(3))
    pivot = np.array([-0.5, 0.0, 0.0])
    turn = Rotation.from_rotvec([0, 0, np.pi / 2])
    a, b = pose([0, 0, 0]), make_pose(pivot - turn.apply(pivot), turn)
    chain = np.vstack([a, space.edge_poses(a, b)])
    ends = np.array([transform_points(p, BEAM) for p in chain])  # (n, 8, 3)
    step = np.linalg.norm(np.diff(ends, axis=0), axis=2).max()
    assert 0.0085 < step <= 0.009 + 1e-12
    assert screw_travel(BEAM, a, b) == pytest.approx(np.pi / 2 * np.hypot(1.0, 0.02), rel=1e-9)
    assert largest_displacement(BEAM, a, b) == pytest.approx(np.sqrt(2) * np.hypot(1.0, 0.02), rel=1e-9)
    assert np.allclose(ends[-1], transform_points(b, BEAM))


def test_moving_the_frame_changes_no_length_step_or_edge():
    """The same motion with the object frame 0.4 m along the beam: metric, steps, goal tolerance and edges
    are the same motions of the same material."""
    space = PoseSpace(rotation_weight=0.25, points=BEAM, centre=np.array([0.0, 0.0, -0.01]))
    other, shift = moved(space, np.array([0.4, 0.0, 0.0]))
    rng = np.random.default_rng(1)
    for _ in range(5):
        a = make_pose(rng.normal(size=3), Rotation.random(random_state=rng))
        b = make_pose(a[:3] + 0.3 * rng.normal(size=3), Rotation.from_rotvec(0.4 * rng.normal(size=3)) * Rotation.from_quat(a[[4, 5, 6, 3]]))
        a2, b2 = compose(a, shift), compose(b, shift)
        assert other.distance(b2[None], a2)[0] == pytest.approx(space.distance(b[None], a)[0], rel=1e-9)
        assert np.allclose(compose(space.steer(a, b), shift), other.steer(a2, b2), atol=1e-9)
        assert space.near(a, b, 0.5, 1.0) is other.near(a2, b2, 0.5, 1.0)
        edge, edge2 = space.edge_poses(a, b), other.edge_poses(a2, b2)
        assert len(edge) == len(edge2) and np.allclose([compose(p, shift) for p in edge], edge2, atol=1e-9)


def test_the_object_points_are_its_hull_and_the_tcp_and_plan_measures_at_the_centre_of_mass(scene):
    points = object_points(scene, np.array([0.1, 0.2, 0.3]))
    assert np.array_equal(points[-1], [0.1, 0.2, 0.3])
    hull = points[:-1]
    assert len(hull) == 8 and np.allclose(np.sort(np.abs(hull), axis=0)[0], [0.205, 0.145, 0.145])
    space = PoseSpace.from_settings(on_object(RRTSettings(), scene))
    assert np.allclose(space.points, [scene.object.com]) and np.allclose(space.centre[0], scene.object.com)
    own = PoseSpace.from_settings(on_object(RRTSettings(points=hull), scene))  # a user's points are kept
    assert np.allclose(own.points, hull)


@pytest.mark.parametrize("points", [[[0, 0]], [], [[0, 0, float("nan")]], "abc"])
def test_points_that_are_not_points_are_one_line(points):
    with pytest.raises(ParameterError, match="RRTSettings.points must be"):
        RRTSettings(points=points)
    with pytest.raises(ParameterError, match="RRTSettings.centre must be"):
        RRTSettings(centre=[0, 0])
