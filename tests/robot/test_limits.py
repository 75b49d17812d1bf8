"""The mink limits of the robot-motion stage: the torque limit's linearisation and its "do not make it
worse" clamp, and the base's step bound."""

import mink
import numpy as np
import pytest

import mjcplan
from mjcplan.robot.kinematics import ArmModel
from mjcplan.robot.limits import BaseStepLimit, JointTorqueLimit


@pytest.fixture(scope="module")
def arm():
    return ArmModel(mjcplan.load_scene("cabinet_upright"))


def configuration(arm, q):
    config = mink.Configuration(arm.model)
    config.update(q)
    return config


def test_the_torque_jacobian_predicts_a_small_step(arm):
    limit = JointTorqueLimit(arm.model, "tcp", arm.arm_dof, arm.scene.robot.torque_limits)
    limit.set_wrench([3.0, -2.0, 15.0], [0.2, 0.0, -0.5])
    q = arm.q_rest.copy()
    q[arm.arm_qpos] += [0.1, 0.3, 0.0, 0.4, 0.0, -0.3, 0.2]
    tau, T = limit.jacobian(q)
    assert T.shape == (7, arm.model.nv)
    step = np.zeros(arm.model.nv)
    step[arm.arm_dof] = np.array([1.0, -0.5, 0.3, 0.8, -0.2, 0.4, 0.1]) * 1e-3
    np.testing.assert_allclose(limit.torques(q + step), tau + T @ step, atol=2e-5)  # q + step: hinges and slides only
    assert np.abs(T @ step).max() > 1e-3  # and the step does change the torques


def test_the_torque_limit_allows_what_is_left_and_clamps_a_violated_bound_at_zero(arm):
    limits = arm.scene.robot.torque_limits
    limit = JointTorqueLimit(arm.model, "tcp", arm.arm_dof, limits, safety=0.95)
    q = arm.q_rest
    limit.set_wrench(np.zeros(3))
    tau = limit.torques(q)
    constraint = limit.compute_qp_inequalities(configuration(arm, q), dt=1.0)
    np.testing.assert_allclose(constraint.h, np.concatenate([0.95 * limits - tau, 0.95 * limits + tau]), atol=1e-9)
    limit.set_wrench([0.0, 0.0, -400.0])  # pulling 400 N down at the TCP: beyond what the shoulder holds
    tau = limit.torques(q)
    assert (np.abs(tau) > 0.95 * limits).any()
    h = limit.compute_qp_inequalities(configuration(arm, q), dt=1.0).h
    assert (h >= 0).all()
    over = np.concatenate([tau > 0.95 * limits, tau < -0.95 * limits])
    assert over.any() and (h[over] == 0).all()


def test_the_base_moves_at_most_one_step_from_its_reference(arm):
    limit = BaseStepLimit(arm.model, "base_x", step=0.02)
    q = arm.q_rest.copy()
    q[arm.base_qpos] = 0.11
    limit.set_reference(0.10)
    constraint = limit.compute_qp_inequalities(configuration(arm, q), dt=1.0)
    dof = int(arm.model.joint("base_x").dofadr[0])
    assert constraint.G[0, dof] == 1.0 and constraint.G[1, dof] == -1.0 and np.count_nonzero(constraint.G) == 2
    np.testing.assert_allclose(constraint.h, [0.01, 0.03], atol=1e-12)  # up to 0.12, down to 0.08
    q[arm.base_qpos] = 0.15  # already beyond: no step further out, back in allowed
    np.testing.assert_allclose(limit.compute_qp_inequalities(configuration(arm, q), dt=1.0).h, [0.0, 0.07], atol=1e-12)
