"""Crust thickness from the base's two virtual hinges (paper Sec. IV.A): the paper's measured drifts at
a 1.7 m lever, the cross-product formula, zero out of reach, the base placed beside the TCP."""

import numpy as np
import pytest

import mjcplan
from mjcplan.contact.compliance import (
    base_position_for_tcp, dynamic_thickness, in_reach, shoulder_position,
    tcp_displacement,
)


@pytest.fixture(scope="module")
def scene():
    return mjcplan.load_scene("tatami_flip")


def test_the_papers_drifts_at_a_vertical_lever_of_1_7_m(scene):
    """The paper measured 15 mm and 25 mm of TCP drift in a vertical pose, about 1.7 m above the hinges."""
    tcp = np.array([0.0, 0.0, 1.7])
    drift = tcp_displacement(scene, tcp, base_x=0.0)
    assert abs(drift[1]) == pytest.approx(0.015, abs=0.0005)  # about x: the TCP moves along y
    assert abs(drift[0]) == pytest.approx(0.025, abs=0.0006)  # about y: along x
    assert drift[2] == pytest.approx(0.0, abs=1e-12)


def test_the_drift_is_the_sum_of_the_two_hinge_cross_products(scene):
    dx, dy = scene.robot.compliance_range
    rng = np.random.default_rng(0)
    for _ in range(20):
        tcp, base_x = rng.uniform([-1, -1, 0.2], [1, 1, 1.5]), rng.uniform(-0.5, 0.5)
        lever = tcp - np.array([base_x, 0.0, 0.0])
        expected = dx * np.cross([1.0, 0, 0], lever) + dy * np.cross([0, 1.0, 0], lever)
        np.testing.assert_allclose(tcp_displacement(scene, tcp, base_x), expected, atol=1e-15)


def test_thickness_is_the_drift_in_reach_and_zero_beyond_it(scene):
    near = shoulder_position(scene, 0.2) + np.array([0.0, 0.4, 0.0])
    assert in_reach(scene, near, 0.2)
    assert dynamic_thickness(scene, near, 0.2) == pytest.approx(np.linalg.norm(tcp_displacement(scene, near, 0.2)))
    assert 0.005 < dynamic_thickness(scene, near, 0.2) < 0.03  # of the order of the paper's 2.6-3.35 cm and below
    far = shoulder_position(scene, 0.2) + np.array([0.0, scene.robot.tcp_reach + 0.01, 0.0])
    assert not in_reach(scene, far, 0.2) and dynamic_thickness(scene, far, 0.2) == 0.0


def test_the_base_goes_beside_the_tcp_within_its_slide(scene):
    low, high = scene.robot.base_range
    assert base_position_for_tcp(scene, np.array([0.3, 0.8, 1.0])) == 0.3
    assert base_position_for_tcp(scene, np.array([high + 1.0, 0.8, 1.0])) == high
    assert base_position_for_tcp(scene, np.array([low - 1.0, 0.8, 1.0])) == low
    tcp = np.array([0.3, 0.6, 0.9])
    assert dynamic_thickness(scene, tcp) == dynamic_thickness(scene, tcp, base_x=0.3)
