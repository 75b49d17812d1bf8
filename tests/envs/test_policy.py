"""The plan as a controller: its per-step action is its schedule's reference through feed-forward plus PD,
the reference velocity is continuous, the phases follow the timing, the gripper squeezes (friction) or
closes to the width (weld) and opens gradually after relax, in which the arm yields to the wrench it
measures; a plan it cannot replay is refused."""

import dataclasses

import dm_env
import mujoco
import numpy as np
import pytest

import mjcplan
from mjcplan import envs
from mjcplan.envs.model import HandSensor
from mjcplan.envs.policy import MOVE_RAMP, RELAX_TIME_CONSTANTS, YIELD_LIMIT
from mjcplan.envs.schedule import FINGER_CLEARANCE, ReplayTiming


@pytest.fixture(scope="module")
def planned(supported_plan):
    return supported_plan


@pytest.fixture(scope="module")
def policy(planned):
    return envs.PlanPolicy(*planned)


def test_the_policy_is_its_schedule_s_feedforward_plus_pd(planned, policy):
    """The policy's per-step arithmetic (its Hermite and smoothstep tables) against ``reference(t)``, in every phase;
    its feed-forward (its own model of the robot) against the environment's physics."""
    scene, _ = planned
    env = envs.load(scene, initial_qpos=policy.initial_qpos)
    first = env.reset()
    obs = first.observation
    data = env.physics.data.ptr
    q, v = obs["joint_positions"][envs.ARM], obs["joint_velocities"][envs.ARM]
    times = policy.times
    instants = [0.1, times[0] + 0.3 * (times[1] - times[0]), 0.5 * (times[0] + policy.move_end), policy.move_end + 0.5,
                policy.hold_end + 0.1, policy.relax_end + 0.1, policy.open_end + 0.4, policy.release_end + 0.5]
    assert [policy.phase(t) for t in instants] == ["close", "move", "move", "hold", "release", "release", "release", "rest"]
    jacp, jacr = np.zeros((3, env.physics.model.ptr.nv)), np.zeros((3, env.physics.model.ptr.nv))
    mujoco.mj_jacSite(env.physics.model.ptr, data, jacp, jacr, scene.robot.tcp_site)
    arm_v = scene.robot.arm_dof_adr
    for t in instants:
        policy.reset()  # the feed-forward is recomputed on the first step
        action = policy(first._replace(step_type=dm_env.StepType.MID, observation=dict(obs, time=np.array([t]))))
        q_ref, v_ref, wrench = policy.reference(t)
        feedforward = data.qfrc_bias[arm_v] + jacp[:, arm_v].T @ wrench[:3] + jacr[:, arm_v].T @ wrench[3:]
        np.testing.assert_allclose(policy.feedforward, feedforward, atol=1e-9)
        arm = scene.robot.arm_qpos_adr
        # from relax on the reference is less what it yielded to the measured wrench (only relax's steps yield);
        # through hold it advances by what the hold's integral added (envs/arrival.py; only hold's steps add)
        assert policy.relaxed.any() == (policy.hold_end <= t < policy.relax_end)
        assert not policy.arrival.offset.any() or policy.move_end <= t < policy.hold_end
        offset = policy.arrival.offset - policy.relaxed
        expected = feedforward + envs.KP * (q_ref[arm] + offset - q) + envs.KD * (v_ref[arm] - v)
        np.testing.assert_allclose(action[1:8], expected, rtol=1e-12, atol=1e-9, err_msg=policy.phase(t))
        assert action[0] == pytest.approx(q_ref[scene.robot.base_qpos_adr], abs=1e-12)
        assert action[8] == policy.gripper_command(t) == (0.0 if t < policy.relax_end else action[8])


def test_the_reference_velocity_is_continuous_and_starts_and_ends_at_rest(policy):
    """A step in q̇_ref is K_d Δq̇ of torque in one physics step (the flip's J2 went 0.91 -> 1.01 of its limit
    at a path pose with a piecewise-linear reference; crate_push's J4 1.59x at the back-off's start): the
    reference passes through every pose with a continuous velocity, from rest at the move's start to rest at
    the end of the back-off."""
    eps = 1e-7
    start, end = policy.times[0], policy.move_end
    np.testing.assert_allclose(policy.reference(start + eps)[1], 0.0, atol=1e-5)
    np.testing.assert_allclose(policy.reference(end - eps)[1], 0.0, atol=1e-5)
    for k in range(1, len(policy.times) - 1, 7):  # path poses: both sides of each agree
        tau = policy.times[k]
        t = start + (tau - start) + 0.5 * policy.ramp if tau - start > policy.ramp else None
        if t is None or t >= end - policy.ramp:
            continue
        before, after = policy.reference(t - eps), policy.reference(t + eps)
        np.testing.assert_allclose(before[1], after[1], atol=1e-4)
        np.testing.assert_allclose(after[0], policy.qpos[k], atol=1e-5)
    back = policy.open_end
    np.testing.assert_allclose(policy.reference(back + eps)[1], 0.0, atol=1e-5)
    np.testing.assert_allclose(policy.reference(policy.release_end - eps)[1], 0.0, atol=1e-5)



def test_the_phases_follow_the_timing(planned):
    scene, plan = planned
    timing = ReplayTiming(close=0.2, hold=0.4, open=0.1, back_off_time=0.5, rest=0.3, relax=0.25)
    policy = envs.PlanPolicy(scene, plan, timing=timing)
    assert policy.times[0] == pytest.approx(0.2)  # the move starts once the hand has closed
    assert policy.ramp == pytest.approx(min(MOVE_RAMP, policy.times[-1] - policy.times[0]))
    assert policy.move_end == pytest.approx(policy.times[-1] + policy.ramp)
    assert policy.hold_end - policy.move_end == pytest.approx(0.4)
    assert policy.relax_end - policy.hold_end == pytest.approx(0.25)
    assert policy.open_end - policy.relax_end == pytest.approx(0.1)
    assert policy.release_end - policy.open_end >= 0.5  # the shortest back-off, longer for a far one
    assert policy.end_time - policy.release_end == pytest.approx(0.3)
    assert [policy.phase(t) for t in (0.1, policy.move_end - 1e-6, policy.hold_end - 1e-6, policy.hold_end, policy.open_end,
                                      policy.end_time)] == ["close", "move", "hold", "release", "release", "rest"]


def test_the_gripper_squeezes_or_closes_to_the_width_and_opens_gradually_after_relax(planned):
    """The fingers hold through hold and relax, then open over ``open`` along a smoothstep from the command at
    which the servo still squeezes at the grip force (friction) or the width (weld): a step command snapped
    them open in 10 ms."""
    scene, plan = planned
    width = plan.grasp.width
    kp = scene.model.actuator_gainprm[scene.model.actuator("gripper").id, 0]
    for grasp, closed, start in (("friction", 0.0, width - scene.robot.gripper_grip_force / kp), ("weld", width, width)):
        policy = envs.PlanPolicy(scene, plan, grasp=grasp)
        assert policy.open_width == pytest.approx(min(width + 4 * FINGER_CLEARANCE, scene.robot.gripper_max_opening))
        assert policy.open_from == pytest.approx(start)
        assert [policy.gripper_command(t) for t in (0.0, policy.move_end, policy.hold_end, policy.relax_end - 1e-9)] == \
            [closed] * 4
        opening = policy.gripper_commands(np.linspace(policy.relax_end, policy.open_end, 50))
        assert opening[0] == pytest.approx(start) and opening[-1] == pytest.approx(policy.open_width)
        assert np.all(np.diff(opening) > 0) and np.max(np.diff(opening)) < 0.1 * (policy.open_width - start)
        assert policy.gripper_command(policy.end_time) == pytest.approx(policy.open_width)
    np.testing.assert_allclose(policy.initial_qpos[scene.robot.finger_qpos_adr], width / 2 + FINGER_CLEARANCE)
    np.testing.assert_array_equal(np.delete(policy.initial_qpos, scene.robot.finger_qpos_adr),
                                  np.delete(plan.robot_trajectory.qpos[0], scene.robot.finger_qpos_adr))


def test_a_plan_without_a_trajectory_or_an_unknown_grasp_is_refused(planned):
    scene, plan = planned
    with pytest.raises(mjcplan.ParameterError, match="no robot trajectory to replay"):
        envs.PlanPolicy(scene, dataclasses.replace(plan, robot_trajectory=None))
    with pytest.raises(mjcplan.ParameterError, match="grasp must be one of friction, weld"):
        envs.PlanPolicy(scene, plan, grasp="glue")


def test_the_replay_clock_s_table_is_the_schedule_computed_at_that_instant(planned, policy):
    """On the replay's clock the policy looks its commands up (tabulated once); off it (another instant, or
    a step counted differently) it computes them: the same action to the bit, in every phase."""
    scene, _ = planned
    env = envs.load(scene, initial_qpos=policy.initial_qpos)
    first = env.reset()
    dt = env.physics.model.ptr.opt.timestep
    clock = policy._clock
    assert clock[1] == dt and clock[-1] >= policy.end_time
    samples = np.linspace(0, len(clock) - 1, 40).astype(int)
    assert {policy.phase(clock[i]) for i in samples} == {"close", "move", "hold", "release", "rest"}
    for i in [*samples, *(samples - samples % 4)]:  # a multiple of 4: the feed-forward (and its wrench) updated too
        timestep = first._replace(step_type=dm_env.StepType.MID, observation=dict(first.observation, time=np.array([clock[i]])))
        policy.reset()
        policy.steps = int(i)  # on the clock: looked up
        looked_up = policy(timestep)
        policy.reset()
        policy.steps = int(i)
        policy._clock = clock[:0]  # no table: computed
        try:
            computed = policy(timestep)
        finally:
            policy._clock = clock
        np.testing.assert_array_equal(looked_up, computed, err_msg=policy.phase(clock[i]))


def test_relax_yields_to_the_measured_wrench_and_ramps_the_planned_one_out(planned, policy):
    """Between hold and open (``relax``) the feed-forward's share of the goal's wrench falls from 1 to 0, and
    each step the reference yields by K_p⁻¹ Jᵀ (W − W_p) dt / τ, W the hand's wrench on the object from the
    F/T sensor: the servo's torque changes by the TCP wrench −(W − W_p) dt / τ, so it pushes less along what
    it measures. Opened under such a push (16.7 N on pipe_roll), the hand sprang on and threw the pipe."""
    scene, _ = planned
    env = envs.load(scene, initial_qpos=policy.initial_qpos)
    first = env.reset()
    obs = first.observation
    middle = policy.hold_end + 0.5 * policy.timing.relax
    np.testing.assert_allclose(policy.carried_share(np.array([policy.hold_end - 1e-9, middle, policy.relax_end])), [1, 0.5, 0])
    np.testing.assert_allclose(policy.planned_wrench(middle), 0.5 * policy.wrenches[-1])
    sensor = HandSensor(env.physics.model.ptr, scene.robot)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, obs["tcp_pose"][3:])
    to_sensor = (rotation.reshape(3, 3) @ sensor.ft_rot_in_tcp).T
    push = np.array([10.0, -4.0, 2.0])  # N, world: the hand pressing on what it holds
    ft = obs["ft_wrench"].copy()
    ft[:3] += to_sensor @ push
    measured = np.concatenate([w[0] for w in sensor.wrenches(obs["tcp_pose"][None, 3:], ft[None])[2:4]])
    policy.reset()
    policy(first._replace(step_type=dm_env.StepType.MID, observation=dict(obs, time=np.array([middle]), ft_wrench=ft)))
    rate = env.physics.model.ptr.opt.timestep * RELAX_TIME_CONSTANTS / policy.timing.relax
    jac = policy.jac[:, scene.robot.arm_dof_adr]
    change, *_ = np.linalg.lstsq(jac.T, -envs.KP * policy.relaxed, rcond=None)  # the servo's change as a TCP wrench
    np.testing.assert_allclose(change, -rate * (measured - policy.planned_wrench(middle)), atol=1e-9)
    assert change[:3] @ push < 0  # it yields: the push it measured gets smaller
    # A push the yield cannot relieve (the same reading every step) winds it up no further than YIELD_LIMIT times
    # the first step's push with the joints' friction: the servo does not end up pushing the other way.
    friction = env.physics.model.ptr.dof_frictionloss[scene.robot.arm_dof_adr]
    bound = YIELD_LIMIT * np.linalg.norm(np.abs((measured - policy.planned_wrench(middle)) @ jac) + friction)
    assert policy.yield_bound == pytest.approx(bound)
    reading = dict(obs, time=np.array([middle]), ft_wrench=ft)
    for _ in range(int(3 / rate)):  # three relaxes long
        policy(first._replace(step_type=dm_env.StepType.MID, observation=reading))
    assert np.linalg.norm(envs.KP * policy.relaxed) == pytest.approx(bound)
    # The weld (the comparison's idealisation) does not yield: a welded object without its support hangs on the hand.
    weld = envs.PlanPolicy(*planned, grasp="weld")
    weld(first._replace(step_type=dm_env.StepType.MID, observation=reading))
    assert not weld.yields and not weld.relaxed.any()
