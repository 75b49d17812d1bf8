"""UniformSampler's orientation modes and the paper's configuration (mjcplan.samplers)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mjcplan.poses import make_pose, rotation
from mjcplan.samplers import (
    PAPER_SAMPLER,
    UniformSampler,
    paper_sampler,
    paper_settings,
)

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
