"""mjcplan.poses against mink's Lie groups: composition, inverse, angles, slerp, the screw motion and its
vectorised path, the quaternion sign, and the half turn (where mink's own SO3.log returns no rotation)."""

import mink
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mjcplan import poses
from mjcplan.errors import PoseError

TIGHT = 1e-12


def random_pose(rng) -> np.ndarray:
    return poses.make_pose(rng.normal(scale=0.5, size=3), Rotation.random(random_state=rng))


def same_pose(a, b, tol=TIGHT) -> bool:
    """Equal positions and rotations (q and -q alike)."""
    sign = 1.0 if a[3:] @ b[3:] >= 0 else -1.0
    return np.abs(a[:3] - b[:3]).max() <= tol and np.abs(a[3:] - sign * b[3:]).max() <= tol


def mink_pose(transform: mink.SE3) -> np.ndarray:
    return np.concatenate([transform.translation(), transform.rotation().wxyz])


@pytest.fixture
def pairs():
    rng = np.random.default_rng(7)
    return [(random_pose(rng), random_pose(rng), rng.uniform()) for _ in range(200)]


def test_compose_and_inverse_are_minks(pairs):
    for a, b, _ in pairs:
        expected = poses.to_se3(a) @ poses.to_se3(b)
        assert same_pose(poses.compose(a, b), mink_pose(expected))
        assert same_pose(poses.inverse(a), mink_pose(poses.to_se3(a).inverse()))
        assert same_pose(poses.compose(a, poses.inverse(a)), np.array([0, 0, 0, 1.0, 0, 0, 0]))
        point = np.array([0.3, -0.2, 0.1])
        np.testing.assert_allclose(poses.transform_points(a, point[None])[0], poses.to_se3(a).apply(point), atol=TIGHT)


def test_returned_quaternions_have_qw_non_negative(pairs):
    for a, b, f in pairs:
        for pose in (poses.compose(a, b), poses.inverse(a), poses.interpolate(a, b, f), poses.screw_interpolate(a, b, f)):
            assert pose[3] >= 0.0
            assert abs(np.linalg.norm(pose[3:]) - 1.0) < TIGHT
        assert (poses.screw_path(a, b, np.linspace(0, 1, 5))[:, 3] >= 0.0).all()


def test_rotation_angle_is_the_norm_of_minks_log(pairs):
    for a, b, _ in pairs:
        expected = np.linalg.norm((mink.SO3(a[3:]).inverse() @ mink.SO3(b[3:])).log())
        assert abs(poses.rotation_angle(a, b) - expected) < TIGHT
        assert abs(poses.rotation_angle(a, b) - poses.rotation_angle(b, a)) < TIGHT
        flipped = np.concatenate([b[:3], -b[3:]])  # the same rotation: the angle cannot see the sign
        assert abs(poses.rotation_angle(a, flipped) - expected) < TIGHT


def test_vectorised_angles_equal_the_one_by_one_angle_near_zero_and_near_pi():
    rng = np.random.default_rng(3)
    reference = random_pose(rng)[3:]
    base = Rotation.from_quat(np.roll(reference, -1))
    switch = 2 * np.arccos(1 - 1e-4)  # where quat_angles changes formula
    angles = np.concatenate([[0.0, 1e-10, 1e-7, 1e-4, switch * (1 - 1e-9), switch * (1 + 1e-9)], rng.uniform(0, np.pi, 40),
                             [np.pi - 1e-7, np.pi - 1e-12, np.pi]])
    axes = rng.normal(size=(len(angles), 3))
    rotations = base * Rotation.from_rotvec(axes / np.linalg.norm(axes, axis=1, keepdims=True) * angles[:, None])
    quats = np.roll(rotations.as_quat(), 1, axis=1)
    quats[::2] *= -1.0  # half of them with qw < 0
    batch = poses.quat_angles(quats, reference)
    one_by_one = np.array([poses.quat_angle(q, reference) for q in quats])
    np.testing.assert_allclose(batch, one_by_one, atol=TIGHT)
    np.testing.assert_allclose(batch, angles, atol=1e-9)  # the construction's own rounding
    # 2 arccos(|q·p|), the form this replaces, is off by ~1e-8 rad at 1e-10:
    assert abs(batch[1] - 1e-10) < 1e-15


def test_slerp_is_minks_so3_interpolate(pairs):
    for a, b, f in pairs:
        pose = poses.interpolate(a, b, f)
        rot = mink.SO3(a[3:]).interpolate(mink.SO3(b[3:]), f)
        assert same_pose(pose, np.concatenate([a[:3] + f * (b[:3] - a[:3]), rot.wxyz]))
        assert abs(poses.rotation_angle(a, pose) - f * poses.rotation_angle(a, b)) < 1e-10


def test_screw_interpolation_is_minks_se3_interpolate(pairs):
    for a, b, f in pairs:
        expected = mink_pose(poses.to_se3(a).interpolate(poses.to_se3(b), f))
        assert same_pose(poses.screw_interpolate(a, b, f), expected)
    a, b, _ = pairs[0]
    assert same_pose(poses.screw_interpolate(a, b, 0.0), a) and same_pose(poses.screw_interpolate(a, b, 1.0), b)


def test_vectorised_screw_path_equals_the_screw_one_pose_at_a_time(pairs):
    # Not below 1e-3: there mink's SE3.exp loses digits to 1 - cos θ (and below θ² = 1e-10 swaps V for R).
    fractions = np.array([0.0, 1e-3, 0.25, 0.5, 0.731, 1.0])
    for long_way in (False, True):
        for a, b, _ in pairs[:60]:
            path = poses.screw_path(a, b, fractions, long_way=long_way)
            for pose, f in zip(path, fractions):
                assert same_pose(pose, poses.screw_interpolate(a, b, f, long_way=long_way), 1e-12)
            assert same_pose(path[-1], b, 1e-12)


def test_a_tiny_turn_stays_on_the_screw():
    """Where the turn is 5e-8 rad, the twist and the path keep every digit (no 1 - cos cancellation)."""
    v, omega = np.array([0.3, -0.2, 0.5]), np.array([4e-8, 1e-8, -2e-8])
    a = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    rotation_b = mink.SO3.exp(omega)
    b = np.concatenate([v + 0.5 * np.cross(omega, v), rotation_b.wxyz])  # V(ω) v to O(θ²) = 1e-15
    np.testing.assert_allclose(poses.screw_twist(a, b), np.concatenate([v, omega]), rtol=0, atol=1e-14)
    halfway = poses.screw_path(a, b, np.array([0.5]))[0]
    np.testing.assert_allclose(halfway[:3], 0.5 * v + 0.125 * np.cross(omega, v), rtol=0, atol=1e-15)


def test_a_pivot_on_the_screw_axis_stays_put_and_the_long_way_turns_the_other_sense():
    # A box edge along x through the origin: the pose turns 120° about that edge, its origin 0.1 from it.
    start = np.array([0.0, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0])
    turn = Rotation.from_rotvec([2 * np.pi / 3, 0, 0])
    goal = poses.make_pose(turn.apply(start[:3]), turn)
    fractions = np.linspace(0, 1, 33)
    for long_way, sense, sweep in ((False, 1.0, 2 * np.pi / 3), (True, -1.0, 4 * np.pi / 3)):
        path = poses.screw_path(start, goal, fractions, long_way=long_way)
        np.testing.assert_allclose(np.linalg.norm(path[:, :3], axis=1), 0.1, atol=1e-12)  # the edge's distance kept
        np.testing.assert_allclose(path[:, 0], 0.0, atol=1e-12)  # no slide along the edge
        first = (poses.rotation(path[1]) * poses.rotation(start).inv()).as_rotvec()
        assert first[0] * sense > 0  # the sense of the turn about +x
        steps = [poses.rotation_angle(p, q) for p, q in zip(path[:-1], path[1:])]
        assert sum(steps) == pytest.approx(sweep, abs=1e-10)
        assert same_pose(path[-1], goal, 1e-12)


def test_an_exact_half_turn_turns():
    """mink's SO3.log multiplies by sign(qw) = 0 here and returns no rotation; the tatami flip is exactly this."""
    start = np.array([0.0, 1.2, 0.77, np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)])
    goal = poses.compose(start, np.array([0, 0, 0, 0.0, 1.0, 0.0, 0.0]))
    assert poses.rotation_angle(start, goal) == pytest.approx(np.pi, abs=1e-12)
    assert np.linalg.norm((mink.SO3(start[3:]).inverse() @ mink.SO3(goal[3:])).log()) == 0.0  # the mink trap
    for fn in (poses.interpolate, poses.screw_interpolate):
        assert poses.rotation_angle(start, fn(start, goal, 0.5)) == pytest.approx(np.pi / 2, abs=1e-12)
    path = poses.screw_path(start, goal, np.array([0.25, 0.5]))
    np.testing.assert_allclose([poses.rotation_angle(start, p) for p in path], [np.pi / 4, np.pi / 2], atol=1e-12)
    short, long = (poses.screw_interpolate(start, goal, 0.5, long_way=lw) for lw in (False, True))
    assert poses.rotation_angle(short, long) == pytest.approx(np.pi, abs=1e-12)  # opposite senses meet at a half turn


def test_no_rotation_is_a_straight_line():
    a = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    b = np.array([1.0, -2.0, 0.5, 1.0, 0.0, 0.0, 0.0])
    for long_way in (False, True):
        np.testing.assert_allclose(poses.screw_interpolate(a, b, 0.3, long_way=long_way), [0.3, -0.6, 0.15, 1, 0, 0, 0], atol=TIGHT)
        np.testing.assert_allclose(poses.screw_path(a, b, np.array([0.3]), long_way=long_way)[0], [0.3, -0.6, 0.15, 1, 0, 0, 0], atol=TIGHT)


@pytest.mark.parametrize("bad, words", [
    ([0, 0, 0, 1, 0, 0], "shape"),
    ([0, 0, 0, 2, 0, 0, 0], "norm 2"),
    ([0, 0, np.nan, 1, 0, 0, 0], "NaN"),
    ("pose", "7 numbers"),
])
def test_as_pose_refuses_what_is_not_a_pose(bad, words):
    with pytest.raises(PoseError, match=words):
        poses.as_pose(bad)


@pytest.mark.parametrize("pose", [np.array([0, 0, 0.5j, 1, 0, 0, 0]), np.zeros(7, dtype=complex) + [0, 0, 0, 1, 0, 0, 0],
                                  [0, 0, 0, 1j, 0, 0, 0], [True, False, False, True, False, False, False]])
def test_a_complex_or_boolean_pose_is_refused_not_cast(pose):
    with pytest.raises(PoseError, match="real numbers"):
        poses.as_pose(pose)


def test_point_displacements_are_the_largest_over_the_points(pairs):
    """quat_matrices is scipy's; largest_displacements is the brute-force largest distance of the points;
    screw_travel is the length of each point's helix (summed over 1000 small chords) and bounds the chord."""
    rng = np.random.default_rng(7)
    points = rng.normal(scale=0.4, size=(9, 3))
    pairs = [(a, b) for a, b, _ in pairs[:6]]
    quats = np.array([b[3:7] for _, b in pairs])
    assert np.allclose(poses.quat_matrices(quats), Rotation.from_quat(quats[:, [1, 2, 3, 0]]).as_matrix(), atol=TIGHT)
    for a, b in pairs:
        moved = np.linalg.norm(poses.transform_points(b, points) - poses.transform_points(a, points), axis=1)
        assert poses.largest_displacement(points, a, b) == pytest.approx(moved.max(), abs=1e-12)
        along = np.array([poses.transform_points(p, points) for p in poses.screw_path(a, b, np.linspace(0, 1, 1001))])
        helix = np.linalg.norm(np.diff(along, axis=0), axis=2).sum(axis=0)
        assert poses.screw_travel(points, a, b) == pytest.approx(helix.max(), rel=1e-6)
        assert poses.screw_travel(points, a, b) >= moved.max() - 1e-12
    many = np.array([b for _, b in pairs])
    one = pairs[0][0]
    assert np.allclose(poses.largest_displacements(points, many, one), [poses.largest_displacement(points, one, b) for b in many], atol=TIGHT)
