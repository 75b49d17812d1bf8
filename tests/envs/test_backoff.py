"""The back-off after release (mjcplan/envs/backoff.py, docs/design.md §9): a straight TCP line, the base held
where the arm can do it alone, the direction checked against the object and the environment; in physics the
hand ends off the object."""

import mujoco
import numpy as np
import pytest

import mjcplan
from mjcplan.envs.replaying import replay
from mjcplan.envs.backoff import BackOffPath, plan_back_off
from mjcplan.envs.policy import PlanPolicy
from conftest import PANEL_LEAN


def _tcp(scene, data, q):
    data.qpos[:] = q
    mujoco.mj_kinematics(scene.model, data)
    return data.site_xpos[scene.robot.tcp_site].copy(), data.site_xmat[scene.robot.tcp_site].reshape(3, 3).copy()


def test_the_back_off_is_a_straight_line_out_along_the_approach_with_the_base_held(supported_plan):
    scene, plan = supported_plan
    q_final = plan.robot_trajectory.qpos[-1]
    path = plan_back_off(scene, q_final, plan.grasp, 0.05, plan.object_path[-1])
    data = mujoco.MjData(scene.model)
    p0, r0 = _tcp(scene, data, q_final)
    np.testing.assert_array_equal(path.q[0], q_final)
    q, _ = path.at(np.linspace(0.0, 1.0, 101))
    for i, qi in enumerate(q):
        p, r = _tcp(scene, data, qi)
        along = (p - p0) @ -r0[:, 2]
        assert np.linalg.norm((p - p0) - along * -r0[:, 2]) < 6e-4  # on the line, between waypoints too
        assert np.degrees(np.arccos(np.clip((np.trace(r0.T @ r) - 1) / 2, -1, 1))) < 0.1
    assert along == pytest.approx(0.05, abs=5e-4)
    np.testing.assert_allclose(path.q[:, scene.robot.base_qpos_adr], q_final[scene.robot.base_qpos_adr])  # held
    np.testing.assert_allclose(path.direction, -r0[:, 2], atol=1e-9)
    others = np.setdiff1d(np.arange(len(q_final)), [*scene.robot.arm_qpos_adr, scene.robot.base_qpos_adr])
    np.testing.assert_array_equal(path.q[:, others], np.repeat(q_final[None, others], len(path.q), axis=0))


def test_the_path_interpolates_its_waypoints_with_a_continuous_rate():
    q = np.array([[0.0, 0.0], [1.0, 0.5], [3.0, 1.0]])
    path = BackOffPath(q)
    at, rate = path.at(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(at, q)
    s = np.array([0.5 - 1e-7, 0.5 + 1e-7])
    np.testing.assert_allclose(path.at(s)[1][0], path.at(s)[1][1], atol=1e-5)  # no jump at a waypoint
    h = 1e-6
    np.testing.assert_allclose((path.at(np.array([0.3 + h]))[0] - path.at(np.array([0.3 - h]))[0]) / (2 * h),
                               path.at(np.array([0.3]))[1], rtol=1e-5)
    np.testing.assert_allclose(path.peak_change([0]), [4.0])  # the second segment's 2 per half: 4 per unit


@pytest.fixture(scope="module")
def panel_lean():
    scene = mjcplan.load_scene(PANEL_LEAN)
    plan = mjcplan.plan(scene, thickness="dynamic", seed=0)
    assert plan.success, plan.reason
    return scene, plan


def test_a_back_off_that_would_put_the_arm_into_the_table_goes_another_way(panel_lean):
    scene, plan = panel_lean
    policy = PlanPolicy(scene, plan)
    data = mujoco.MjData(scene.model)
    _, r0 = _tcp(scene, data, plan.robot_trajectory.qpos[-1])
    assert policy.back_path.direction @ -r0[:, 2] < 0.99  # not straight out along the approach: link 6 meets the table
    assert policy.back_path.clearance >= 0.0


def test_the_hand_lets_go_of_a_leaning_panel(panel_lean):
    """The joint-space back-off swung the left pad onto the panel's face and link 6 into the table: the pad
    pressed on it with 11.4 N through the rest ("NOT let go")."""
    scene, plan = panel_lean
    report = replay(scene, plan)
    assert report.ok, report.verdict
    assert report.hand_force_after_release <= 0.1
