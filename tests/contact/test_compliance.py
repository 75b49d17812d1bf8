"""Crust thickness from the base's two virtual hinges (paper Sec. IV.A): the paper's measured drifts at
a 1.7 m lever, the cross-product formula, zero out of reach, the base placed beside the TCP; and on the
real scenes: the paper's vertical pose, our robot's, the thickness along each task's start-goal line."""

import numpy as np
import pytest

import mjcplan
from conftest import SCENE_NAMES
from mjcplan.contact import compliance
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


def test_paper_vertical_pose_reproduces_15_and_25_mm(scenes):
    scene = scenes["tatami_flip"]
    # The paper's levers ([paper Sec. VI.A]): 15 mm at 0.5 deg needs 1.719 m, 25 mm at 0.859 deg 1.667 m.
    about_x = compliance.tcp_displacement(scene, np.array([0.0, 0.0, 1.719]), base_x=0.0)
    about_y = compliance.tcp_displacement(scene, np.array([0.0, 0.0, 1.667]), base_x=0.0)
    assert abs(about_x[1]) == pytest.approx(0.015, abs=1e-4)  # the x hinge moves the TCP along y
    assert abs(about_y[0]) == pytest.approx(0.025, abs=1e-4)  # the y hinge moves it along x


def test_our_robots_vertical_pose_thickness(scenes):
    """The arm straight up on this model (mounted at 0.6 m): the TCP ~1.7 m above the hinges, so the hinges at
    their ranges move it by the paper's measured 15 mm (about x) and 25 mm (about y), to within 10 %."""
    import mujoco

    scene = scenes["tatami_flip"]
    model = scene.model
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    # Upper arm up (J2 = 0), forearm up (J4 = pi - small offset angle), wrist straight.
    data.qpos[scene.robot.arm_qpos_adr] = [0, 0, 0, np.pi - 0.2, 0, 0.2 + np.pi / 2 - np.pi / 2, 0]
    mujoco.mj_kinematics(model, data)
    tcp = data.site_xpos[scene.robot.tcp_site].copy()
    assert tcp[2] > 1.6
    displacement = compliance.tcp_displacement(scene, tcp, base_x=0.0)
    assert abs(displacement[1]) == pytest.approx(0.015, rel=0.1) and abs(displacement[0]) == pytest.approx(0.025, rel=0.1)


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_thickness_along_start_goal_line(scenes, name, record_property):
    """Report the dynamic thickness at a hand point on the object's near edge along start -> goal."""
    from mjcplan.poses import interpolate, inverse, transform_points

    scene = scenes[name]
    vertices = transform_points(scene.start_pose, scene.object.mesh.vertices)
    near = vertices[np.argmin(vertices[:, 1])]  # the object point nearest the robot's side
    local = transform_points(inverse(scene.start_pose), near[None, :])[0]
    values = []
    for fraction in np.linspace(0, 1, 11):
        pose = interpolate(scene.start_pose, scene.goal_pose, fraction)
        values.append(compliance.dynamic_thickness(scene, transform_points(pose, local[None, :])[0]))
    record_property("thickness_mm", [round(v * 1000, 2) for v in values])
    print(name, "thickness along start-goal (mm):", [round(v * 1000, 1) for v in values])
    assert all(0.005 < v < 0.04 for v in values), values


def test_thickness_zero_out_of_reach(scenes):
    scene = scenes["tatami_flip"]
    far = np.array([0.0, 2.5, 0.8])
    assert not compliance.in_reach(scene, far)
    assert compliance.dynamic_thickness(scene, far) == 0.0
    near = np.array([0.3, 0.5, 0.9])
    assert compliance.in_reach(scene, near)
    assert 0.005 < compliance.dynamic_thickness(scene, near) < 0.035
