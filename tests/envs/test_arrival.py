"""The hold's integral action (envs/arrival.py): it finishes the hand's last motion, never pushes across it
or back, stops at its bounds; in physics it brings a slid object to the goal the friction stopped it short of."""

import numpy as np
import pytest

import mjcplan
from mjcplan.envs.arrival import FORCE_SHARE, PUSH_LIMIT, Arrival
from mjcplan.tasks import mjcf_dir

JAC = np.hstack([np.eye(3), np.zeros((3, 4))])  # the TCP moves with the first three joints, 1 m per rad


def _arrival(direction=(1.0, 0.0, 0.0)):
    return Arrival(np.zeros(3), None if direction is None else np.asarray(direction), np.full(7, 100.0), np.zeros(7),
                   34.3, 0.002, 1.0)


def test_it_pushes_along_the_last_motion_only():
    arrival, error = _arrival(), np.r_[0.01, 0.0, 0.0, 0, 0, 0, 0]
    offset = arrival.step(np.array([-0.01, 0.02, -0.03]), JAC, error, 10.0).copy()  # 1 cm short, off to the side too
    assert offset[0] > 0 and np.allclose(offset[1:], 0.0, atol=1e-9)
    for tcp in (np.array([0.01, 0.0, 0.0]), np.array([0.0, -0.05, 0.05])):  # past the target, or only across the path
        assert np.array_equal(arrival.step(tcp, JAC, error, 10.0), offset)


def test_it_stops_at_its_bounds():
    arrival, error = _arrival(), np.r_[0.01, 0.0, 0.0, 0, 0, 0, 0]
    for _ in range(2000):
        offset = arrival.step(np.array([-0.5, 0.0, 0.0]), JAC, error, 10.0)
    assert np.linalg.norm(100.0 * offset) == pytest.approx(PUSH_LIMIT * 100.0 * 0.01)  # the push's bound
    held = _arrival()
    assert not held.step(np.array([-0.01, 0.0, 0.0]), JAC, error, FORCE_SHARE * 34.3).any()  # the hand at its share
    assert not _arrival(direction=None).step(np.array([-0.01, 0.0, 0.0]), JAC, error, 10.0).any()  # a pure turn


def test_a_slid_pipe_arrives_at_its_goal():
    """pipe_roll: the table's static friction stopped the pipe, and the hand with it, 13 mm short of the goal
    (the plan's push underestimates the friction); with the hold's integral it ends within 7 mm."""
    scene = mjcplan.load_scene(mjcf_dir() / "scenes" / "pipe_roll.xml")
    plan = mjcplan.plan(scene, seed=0, limits=mjcplan.RRTLimits(max_time=30))
    report = mjcplan.replay(scene, plan, grasp="friction")
    assert report.ok, report.verdict
    assert report.goal_position_error < 0.007 and report.rest_position_error < 0.007, report.verdict
