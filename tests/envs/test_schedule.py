"""When the replay does what: each path step takes as long as its slowest limit (object speed and turn,
joint and base speed, a floor), the spline's basis meets its end conditions, the back-off is long and far
enough and goes straight back along the approach."""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mjcplan.envs.schedule import (
    BASE_SPEED,
    JOINT_SPEED,
    MIN_STEP_TIME,
    OBJECT_SPEED,
    OBJECT_TURN,
    ReplayTiming,
    back_off_configuration,
    back_off_distance,
    back_off_duration,
    hermite,
    knot_velocities,
    smoothstep,
    time_parameterise,
)
from mjcplan.errors import ParameterError
from mjcplan.poses import compose, make_pose


def test_each_step_takes_as_long_as_its_slowest_limit(scenes):
    """Five steps, each limited by one thing: 1 cm of travel, 0.1 rad of turn, 0.06 rad of joint3, 2 mm of
    base, nothing at all (the floor)."""
    scene = scenes["cabinet_upright"]
    pose = scene.start_pose
    path = [pose, compose(pose, make_pose([0.01, 0, 0], Rotation.identity()))]
    path.append(make_pose(path[-1][:3], Rotation.from_quat(np.roll(path[-1][3:], -1)) * Rotation.from_rotvec([0, 0, 0.1])))
    path += [path[-1]] * 3
    qpos = np.tile(scene.start_qpos, (6, 1))
    qpos[3:, scene.robot.arm_qpos_adr[2]] += 0.06
    qpos[4:, scene.robot.base_qpos_adr] += 0.002
    times = time_parameterise(np.array(path), qpos, scene)
    steps = [0.01 / OBJECT_SPEED, 0.1 / OBJECT_TURN, 0.06 / JOINT_SPEED, 0.002 / BASE_SPEED, MIN_STEP_TIME]
    np.testing.assert_allclose(times, np.concatenate([[0.0], np.cumsum(steps)]), rtol=1e-9)
    np.testing.assert_allclose(np.diff(times), [0.2, 0.5, 0.2, 0.04, 0.02], rtol=1e-9)


def test_the_hermite_basis_meets_its_end_conditions_and_its_slope_is_its_derivative():
    value0, slope0 = hermite(0.0)
    value1, slope1 = hermite(1.0)
    np.testing.assert_array_equal(value0, [1, 0, 0, 0])  # q = p0 at the start, p1 at the end
    np.testing.assert_array_equal(value1, [0, 0, 1, 0])
    np.testing.assert_array_equal(slope0, [0, 1, 0, 0])  # dq/dα = m0 at the start, m1 at the end
    np.testing.assert_array_equal(slope1, [0, 0, 0, 1])
    for alpha in (0.2, 0.5, 0.9):
        h = 1e-6
        np.testing.assert_allclose(hermite(alpha)[1], (hermite(alpha + h)[0] - hermite(alpha - h)[0]) / (2 * h), atol=1e-8)
        assert hermite(alpha)[0][[0, 2]].sum() == pytest.approx(1.0)  # the positions' weights: a constant stays put


def test_smoothstep_starts_and_ends_at_rest():
    assert smoothstep(0.0) == (0.0, 0.0) and smoothstep(1.0) == (1.0, 0.0)
    assert smoothstep(0.5) == (0.5, 1.5)  # the peak speed: 1.5x the mean


def test_knot_velocities_average_the_steps_either_side():
    steps = np.array([[1.0, 0.0], [3.0, 2.0], [5.0, -2.0]])
    np.testing.assert_array_equal(knot_velocities(steps), [[1, 0], [2, 1], [4, 0], [5, -2]])
    np.testing.assert_array_equal(knot_velocities(np.zeros((0, 3))), np.zeros((1, 3)))  # one pose: at rest


def test_the_back_off_is_long_and_far_enough(scenes):
    assert back_off_duration(np.array([0.01, -0.02]), 0.7) == 0.7
    assert back_off_duration(np.array([0.01, -0.3]), 0.7) == pytest.approx(1.5 * 0.3 / JOINT_SPEED)  # 1.5 s
    robot = scenes["cabinet_upright"].robot
    reach = robot.pad_centre[1] + robot.pad_half_size[1]

    class Held:
        depth = 0.058

    assert back_off_distance(scenes["cabinet_upright"], Held, 0.05) == pytest.approx(0.058 + reach + 0.01)
    Held.depth = 0.0
    assert back_off_distance(scenes["cabinet_upright"], Held, 0.05) == 0.05


def test_the_back_off_goes_straight_back_along_the_approach(supported_plan):
    scene, plan = supported_plan
    q_final = plan.robot_trajectory.qpos[-1]
    q_back = back_off_configuration(scene, q_final, plan.grasp, 0.05)
    data = mujoco.MjData(scene.model)

    def tcp(q):
        data.qpos[:] = q
        mujoco.mj_kinematics(scene.model, data)
        return data.site_xpos[scene.robot.tcp_site].copy(), data.site_xmat[scene.robot.tcp_site].reshape(3, 3).copy()

    (p0, r0), (p1, r1) = tcp(q_final), tcp(q_back)
    moved = p1 - p0
    assert moved @ r0[:, 2] == pytest.approx(-0.05, abs=1e-3)  # out along the approach (the TCP's z)
    assert np.linalg.norm(moved - (moved @ r0[:, 2]) * r0[:, 2]) < 1e-3
    assert np.degrees(np.arccos(np.clip((np.trace(r0.T @ r1) - 1) / 2, -1, 1))) < 0.5
    others = np.setdiff1d(np.arange(len(q_final)), [*scene.robot.arm_qpos_adr, scene.robot.base_qpos_adr])
    np.testing.assert_array_equal(q_back[others], q_final[others])  # only the base and the arm move


@pytest.mark.parametrize("field", ["close", "hold", "open", "back_off_time", "rest", "back_off", "relax"])
def test_a_timing_that_is_negative_or_not_finite_is_refused(field):
    for bad in (-0.1, float("nan"), float("inf")):
        with pytest.raises(ParameterError, match=f"ReplayTiming.{field} must be a finite number >= 0"):
            ReplayTiming(**{field: bad})
    assert getattr(ReplayTiming(**{field: 0.0}), field) == 0.0
