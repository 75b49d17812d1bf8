"""The RRT's samplers: the uniform one's box and its SO(3) uniformity (statistical tests at a fixed seed),
the projecting one landing a pose in the crust of the tatami on its table, the orientation mode about the
start-to-goal axis and the paper's configuration."""

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

import mjcplan
from mjcplan.planning.constraints import CrustConstraint
from mjcplan.poses import make_pose, rotation
from mjcplan.planning.samplers import PAPER_SAMPLER, ProjectSampler, UniformSampler, paper_sampler, paper_settings

THICKNESS = 0.01  # m


def test_uniform_sampler_stays_in_its_box_and_fills_it():
    low, high = np.array([-0.2, 0.5, 0.7]), np.array([0.4, 1.5, 1.0])
    sampler = UniformSampler(low, high)
    rng = np.random.default_rng(0)
    samples = np.array([sampler.sample(rng) for _ in range(4000)])
    assert (samples[:, :3] >= low).all() and (samples[:, :3] <= high).all()
    width = high - low
    assert (samples[:, :3].min(axis=0) < low + 0.01 * width).all() and (samples[:, :3].max(axis=0) > high - 0.01 * width).all()
    for axis in range(3):  # uniform along each axis
        assert stats.kstest((samples[:, axis] - low[axis]) / width[axis], "uniform").pvalue > 0.01
    np.testing.assert_allclose(np.linalg.norm(samples[:, 3:], axis=1), 1.0, atol=1e-12)
    assert (samples[:, 3] >= 0).all()


def test_uniform_sampler_rotations_are_uniform_on_so3():
    """Haar measure: the rotation angle θ has CDF (θ - sin θ)/π, and a rotated axis is uniform on the sphere."""
    rng = np.random.default_rng(1)
    sampler = UniformSampler(np.zeros(3), np.ones(3))
    samples = np.array([sampler.sample(rng) for _ in range(4000)])
    angles = 2.0 * np.arctan2(np.linalg.norm(samples[:, 4:], axis=1), samples[:, 3])
    assert stats.kstest(angles, lambda t: (t - np.sin(t)) / np.pi).pvalue > 0.01
    # A wrong sampler, uniform angle about a uniform axis, is caught by the same test:
    wrong = rng.uniform(0, np.pi, 4000)
    assert stats.kstest(wrong, lambda t: (t - np.sin(t)) / np.pi).pvalue < 1e-6
    z_axes = np.array([rotation(p).apply([0.0, 0.0, 1.0]) for p in samples[:1000]])
    assert stats.kstest(z_axes[:, 2], "uniform", args=(-1, 2)).pvalue > 0.01  # cos(polar angle) uniform
    assert stats.kstest(np.arctan2(z_axes[:, 1], z_axes[:, 0]), "uniform", args=(-np.pi, 2 * np.pi)).pvalue > 0.01


def test_uniform_sampler_is_reproducible_and_around_spans_start_and_goal():
    start = np.array([0.0, 1.0, 0.8, 1, 0, 0, 0])
    goal = np.array([0.5, 1.2, 0.8, 0, 1, 0, 0])
    sampler = UniformSampler.around(start, goal, margin=0.3)
    np.testing.assert_allclose(sampler.low, [-0.3, 0.7, 0.5])
    np.testing.assert_allclose(sampler.high, [0.8, 1.5, 1.1])
    a = [sampler.sample(np.random.default_rng(4)) for _ in range(3)]
    b = [sampler.sample(np.random.default_rng(4)) for _ in range(3)]
    np.testing.assert_array_equal(a, b)
    pose = a[0]
    assert sampler.refine(pose, np.random.default_rng(0)) is pose  # the paper's sampler keeps what it steered to


@pytest.fixture(scope="module")
def tatami():
    scene = mjcplan.load_scene("tatami_flip")
    constraint = CrustConstraint(scene, THICKNESS)
    box = UniformSampler.around(scene.start_pose, scene.goal_pose)
    sampler = ProjectSampler(box.low, box.high, constraint, grasp_position=np.zeros(3))
    return scene, sampler


@pytest.mark.parametrize("lift", [0.02, 0.005, -0.004], ids=["2 cm above", "5 mm above", "4 mm into the table"])
def test_project_sampler_moves_a_pose_into_the_crust(tatami, lift):
    scene, sampler = tatami
    pose = scene.start_pose.copy()
    pose[2] += lift
    before = mjcplan.classify(scene, pose, thickness=THICKNESS)
    assert before.status == ("free" if lift > THICKNESS else "collision" if lift < 0 else "contact")
    projected = sampler.refine(pose, np.random.default_rng(0))
    assert projected is not None
    state = mjcplan.classify(scene, projected, thickness=THICKNESS)
    assert state.status == "contact"
    assert -1e-4 <= state.min_distance <= THICKNESS
    np.testing.assert_array_equal(projected[3:], pose[3:])  # moved, not turned
    np.testing.assert_allclose(projected[:2], pose[:2], atol=1e-6)  # along the table's normal only
    if before.status == "contact":
        np.testing.assert_array_equal(projected, pose)  # already in the crust: kept as it is


def test_project_sampler_drops_a_pose_with_nothing_to_lean_on(tatami):
    scene, sampler = tatami
    pose = scene.start_pose.copy()
    pose[2] += 1.0  # a metre above the table: nothing within the search radius
    assert sampler.refine(pose, np.random.default_rng(0)) is None


START = make_pose([-0.4, 1.2, 0.77], Rotation.from_rotvec([0, 0, np.pi / 2]))
GOAL = make_pose([0.4, 1.2, 0.77], Rotation.from_rotvec([0, np.pi, 0]) * Rotation.from_rotvec([0, 0, np.pi / 2]))


def _distance_to_circle(r: Rotation, reference: Rotation, axis: np.ndarray) -> float:
    """Smallest angle from ``r`` to {exp(phi axis) reference}, on a 0.1 degree grid of phi."""
    phis = np.radians(np.arange(-180.0, 180.0, 0.1))
    circle = Rotation.from_rotvec(phis[:, None] * axis) * reference
    return float(np.min((circle.inv() * r).magnitude()))


def test_so3_draws_are_unchanged():
    """The default (project's box) draws a position then Rotation.random, as before the orientation modes."""
    sampler = UniformSampler.around(START, GOAL)
    pose = sampler.sample(np.random.default_rng(5))
    rng = np.random.default_rng(5)
    position = rng.uniform(sampler.low, sampler.high)
    expected = make_pose(position, Rotation.random(random_state=rng))
    assert np.array_equal(pose, expected)


def test_axis_samples_lie_on_the_start_goal_circle():
    sampler = UniformSampler.around(START, GOAL, orientation="axis", spread=0.0)
    assert np.allclose(np.abs(sampler.axis), [0, 1, 0])  # the flip turns about world y
    rng = np.random.default_rng(0)
    for _ in range(50):
        r = rotation(sampler.sample(rng))
        assert _distance_to_circle(r, rotation(START), sampler.axis) < np.radians(0.1)


@pytest.mark.parametrize("spread_deg", [5.0, 20.0])
def test_spread_bounds_the_tilt_off_the_circle(spread_deg):
    sampler = UniformSampler.around(START, GOAL, orientation="axis", spread=np.radians(spread_deg))
    rng = np.random.default_rng(1)
    distances = [_distance_to_circle(rotation(sampler.sample(rng)), rotation(START), sampler.axis) for _ in range(100)]
    assert max(distances) <= np.radians(spread_deg) + np.radians(0.1)
    assert max(distances) > 0.5 * np.radians(spread_deg)


def test_same_orientation_has_no_axis_and_stays_within_the_spread():
    goal = START.copy()
    goal[0] += 0.5
    sampler = UniformSampler.around(START, goal, orientation="axis", spread=np.radians(10.0))
    assert sampler.axis is None
    rng = np.random.default_rng(2)
    for _ in range(50):
        assert (rotation(START).inv() * rotation(sampler.sample(rng))).magnitude() <= np.radians(10.0) + 1e-9


def test_paper_configuration_is_seeded_and_boxed():
    sampler = paper_sampler(START, GOAL)
    a = [sampler.sample(np.random.default_rng(3)) for _ in range(2)]
    assert np.array_equal(a[0], a[1])
    margin = PAPER_SAMPLER["margin"]
    assert np.allclose(sampler.low, np.minimum(START[:3], GOAL[:3]) - margin)
    assert np.allclose(sampler.high, np.maximum(START[:3], GOAL[:3]) + margin)
    settings = paper_settings(0.4)
    assert settings.steer == "linear" and settings.rotation_weight == 0.4


def test_unknown_orientation_mode_is_refused():
    with pytest.raises(ValueError, match="orientation"):
        UniformSampler.around(START, GOAL, orientation="euler")
