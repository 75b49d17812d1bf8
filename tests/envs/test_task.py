"""mjcplan.envs: the tasks as dm_control environments (action and observation specs, determinism, reward,
termination, the weld), the plan as a policy run in them by a plain dm_env loop (the policy's own arithmetic
is tests/envs/test_policy.py's)."""

import subprocess
import sys

import dm_env
import numpy as np
from conftest import assert_same_report
import pytest

import mjcplan
from conftest import ROOT, SCENES
from mjcplan import envs
from mjcplan.poses import compose, rotation_angle
from mjcplan.envs.measurements import Measurements
from mjcplan.envs.replaying import replay

LOG_EVERY = 20  # physics steps between the replay's samples (25 Hz at 2 ms)
OBSERVATIONS = {"time": (1,), "joint_positions": (12,), "joint_velocities": (12,), "joint_torques": (7,),
                "ft_wrench": (6,), "tcp_pose": (7,), "object_pose": (7,), "tcp_in_object": (7,),
                "contact_forces": (2, 3), "contact_points": (2,)}


@pytest.fixture(scope="module")
def planned(supported_plan):
    return supported_plan


@pytest.fixture(scope="module")
def policy(planned):
    return envs.PlanPolicy(*planned)


def run_episode(env, policy, measure=None, torques=None):
    """A plain dm_env loop, as anyone would write it; ``measure`` sampled as the replay samples; each
    step's joint torques appended to ``torques``."""
    timestep = env.reset()
    rewards, steps = [], 0
    while not timestep.last():
        timestep = env.step(policy(timestep))
        rewards.append(timestep.reward)
        if torques is not None:
            torques.append(timestep.observation["joint_torques"].copy())
        if measure is not None:
            measure.after_step(timestep.observation, policy)
            if steps % LOG_EVERY == 0 or timestep.last():
                measure.sample(timestep.observation, policy)
        steps += 1
    return timestep, np.array(rewards)


def hold_still(policy):
    """The plan's first configuration held (the policy's arm and base commands), the fingers open."""
    def act(timestep):
        action = policy(timestep)
        action[8] = 0.084
        return action
    return act


def test_action_spec_is_the_actuators_bounded_by_their_ranges(planned):
    scene, _ = planned
    spec = envs.load(scene).action_spec()
    assert spec.shape == (9,) and spec.dtype == np.float64
    assert spec.name.split("\t") == ["base_x", *(f"joint{i}" for i in range(1, 8)), "gripper"]
    np.testing.assert_allclose(spec.minimum, [-1.6, -50, -50, -30, -30, -30, -20, -20, 0.0])
    np.testing.assert_allclose(spec.maximum, [1.6, 50, 50, 30, 30, 30, 20, 20, 0.084])
    reported = envs.load(scene, torque_limits="reported").action_spec()  # the motors apply whatever is asked
    assert np.all(reported.maximum[1:8] >= 1e9) and np.all(reported.minimum[1:8] <= -1e9)
    assert reported.maximum[0] == 1.6 and reported.maximum[8] == 0.084


def test_observation_spec_names_shapes_and_meaning(planned, policy):
    scene, plan = planned
    env = envs.load(scene, initial_qpos=policy.initial_qpos)
    spec = env.observation_spec()
    assert {name: s.shape for name, s in spec.items()} == OBSERVATIONS
    timestep = env.reset()
    assert timestep.first() and set(timestep.observation) == set(spec)
    act = hold_still(policy)
    for _ in range(150):  # 0.3 s: the object settles on the table, the arm holds the plan's first configuration
        timestep = env.step(act(timestep))
        for name, s in spec.items():
            s.validate(timestep.observation[name])
    obs, data = timestep.observation, env.physics.data.ptr
    assert obs["time"][0] == pytest.approx(0.3)
    joints = [env.physics.model.ptr.joint(j).qposadr[0] for j in envs.JOINT_NAMES]
    np.testing.assert_array_equal(obs["joint_positions"], data.qpos[joints])
    np.testing.assert_array_equal(obs["joint_torques"], data.ctrl[1:8])  # within the limits: what was asked
    np.testing.assert_allclose(obs["object_pose"][:3], scene.start_pose[:3], atol=2e-3)
    tcp = compose(obs["object_pose"], obs["tcp_in_object"])
    np.testing.assert_allclose(tcp[:3], obs["tcp_pose"][:3], atol=1e-9)
    assert rotation_angle(tcp, obs["tcp_pose"]) < 1e-7
    # The object at rest, the pads 2 mm off it: the contact forces on it balance its weight, and the table
    # carries nearly all of it.
    hand, support = obs["contact_forces"]
    assert obs["contact_points"][1] >= 2
    np.testing.assert_allclose(hand + support, [0.0, 0.0, scene.object.weight], atol=0.02 * scene.object.weight)
    assert support[2] > 0.8 * scene.object.weight
    # The F/T sensor, less the gripper's weight, is the hand's force on the object: what the contacts say.
    hand_force = Measurements(scene, env.physics.model.ptr, plan).hand_wrench(obs)[2]
    np.testing.assert_allclose(hand_force, hand, atol=0.3)
    # In the hand: where the planner put the TCP, to the few mm the base leans under the arm's weight.
    np.testing.assert_allclose(obs["tcp_in_object"][:3], plan.grasp.tcp_in_object[:3], atol=5e-3)


@pytest.mark.parametrize("grasp", ["friction", "weld"])
def test_reset_is_deterministic(planned, policy, grasp):
    """The same actions from reset give the same observations and rewards, bit for bit, in the same
    environment (after another episode, and a weld made and let go) and in a new one."""
    scene, _ = planned
    env = envs.load(scene, grasp=grasp, initial_qpos=policy.initial_qpos)
    spec = env.action_spec()
    rng = np.random.default_rng(0)
    actions = rng.uniform(0.3 * spec.minimum, 0.3 * spec.maximum, size=(60, 9))  # random arm torques
    actions[:, 0] = policy.initial_qpos[scene.robot.base_qpos_adr]
    actions[:, 8] = np.where(np.arange(60) < 30, 0.0, 0.084)  # close, then open: a weld is made and let go

    def episode(environment):
        timestep = environment.reset()
        out = [timestep.observation]
        for action in actions:
            timestep = environment.step(action)
            out.append(dict(timestep.observation, reward=np.array([timestep.reward])))
        return out

    first = episode(env)
    assert not np.array_equal(first[0]["joint_positions"], first[-1]["joint_positions"])  # the actions did move it
    for other in (episode(env), episode(envs.load(scene, grasp=grasp, initial_qpos=policy.initial_qpos))):
        for a, b in zip(first, other):
            for name in a:
                np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.fixture(scope="module")
def episodes(planned):
    """Each grasp: PlanPolicy run in the environment by a plain dm_env loop, measured; and replay()."""
    scene, plan = planned
    out = {}
    for grasp in ("friction", "weld"):
        policy = envs.PlanPolicy(scene, plan, grasp=grasp)
        env = envs.load(scene, grasp=grasp, time_limit=policy.end_time, torque_limits="reported",
                        initial_qpos=policy.initial_qpos)
        measure = Measurements(scene, env.physics.model.ptr, plan)
        torques = []
        last, rewards = run_episode(env, policy, measure, torques)
        model = env.physics.model.ptr
        force = float(model.actuator_forcerange[model.actuator("gripper").id, 1]) if grasp == "friction" else float("nan")
        out[grasp] = (last, rewards, measure.report(last.observation, grasp=grasp, grip_force=force),
                      replay(scene, plan, grasp=grasp),
                      np.array(torques))
    return out


@pytest.mark.parametrize("grasp", ["friction", "weld"])
def test_peak_torques_are_over_every_physics_step_not_the_log_samples(episodes, grasp):
    """A peak between two of the log's 25 Hz samples counts: the report's peak is the largest |τ| of any
    step, and on this plan the 25 Hz samples alone miss it on some joint."""
    _, _, mine, _, torques = episodes[grasp]
    per_step = np.abs(torques).max(axis=0)
    np.testing.assert_array_equal(mine.peak_torque, per_step)
    sampled = np.abs(torques[::LOG_EVERY]).max(axis=0)
    assert np.any(sampled < per_step - 1e-3)


@pytest.mark.parametrize("grasp", ["friction", "weld"])
def test_plan_policy_in_the_environment_gives_the_replay_report(episodes, grasp):
    """replay() steps the task itself and reads MuJoCo's sensors in place (no time steps, no copied
    observations); a plain dm_env loop with the same policy and measurements gives the same report, bit
    for bit: it is the same controller and the same physics."""
    last, _, mine, reference, _ = episodes[grasp]
    assert last.last() and last.discount == 1.0  # the time limit, not a drop
    assert mine.verdict == reference.verdict
    assert_same_report(mine, reference)


def test_the_reward_pays_for_the_goal_and_charges_the_slip(episodes):
    """The supported task holds with both grasps: each episode earns the progress to the goal (at most 1 in
    all) less what its in-hand slip costs, so its rewards sum to more than nothing and at most 1."""
    for grasp in ("friction", "weld"):
        _, rewards, report, _, _ = episodes[grasp]
        assert report.ok, report.verdict
        assert np.all(np.isfinite(rewards))
        assert 0.0 < rewards.sum() <= 1.0 + 1e-9


def test_asking_twice_a_joints_limit_costs_the_excess_per_second(planned):
    scene, _ = planned
    env = envs.load(scene, time_limit=0.1)  # from the scene's start keyframe, the hand away from the object
    limits = scene.robot.torque_limits
    timestep = env.reset()
    total = 0.0
    while not timestep.last():
        action = np.zeros(9)
        action[0] = scene.start_qpos[scene.robot.base_qpos_adr]
        action[7] = 2.0 * limits[6]  # joint7 asked for twice its limit; the motor gives its limit
        action[8] = 0.084
        timestep = env.step(action)
        total += timestep.reward
        assert timestep.observation["joint_torques"][6] == pytest.approx(limits[6])
    assert timestep.discount == 1.0 and timestep.observation["time"][0] == pytest.approx(0.1)
    assert total == pytest.approx(-envs.TORQUE_PENALTY * 1.0 * 0.1, abs=2e-3)


def test_without_rewards_the_episode_is_the_same_and_every_reward_zero(planned, policy):
    """reward=False (what replay() asks for: it only measures): the same observations bit for bit, each reward
    0.0 where the rewarded environment pays and charges."""
    scene, _ = planned
    runs = []
    for reward in (True, False):
        env = envs.load(scene, time_limit=0.2, reward=reward, initial_qpos=policy.initial_qpos)
        timestep, out = env.reset(), []
        while not timestep.last():
            action = policy(timestep)
            action[4] *= 3.0  # joint4 over its limit: a torque penalty where rewarded
            timestep = env.step(action)
            out.append((timestep.reward, timestep.observation))
        runs.append(out)
    assert len(runs[0]) == len(runs[1]) == 100 and any(r != 0.0 for r, _ in runs[0])
    for (_, rewarded), (reward, unrewarded) in zip(*runs):
        assert reward == 0.0
        for name in rewarded:
            np.testing.assert_array_equal(rewarded[name], unrewarded[name], err_msg=name)


def test_a_zero_torque_policy_drops_the_object_and_ends_with_discount_zero(planned, policy):
    """Without the table the plan's grasp is all that holds the object; with no arm torque the arm falls
    and the object with it: the episode ends at once (10 cm of free fall take 0.14 s), discount 0."""
    scene, _ = planned
    env = envs.load(scene, remove=("table",), time_limit=5.0, initial_qpos=policy.initial_qpos)
    timestep = env.reset()
    base = timestep.observation["joint_positions"][0]
    while not timestep.last():
        timestep = env.step(np.array([base, 0, 0, 0, 0, 0, 0, 0, 0.0]))  # zero torques, the fingers squeezing
    assert timestep.step_type == dm_env.StepType.LAST and timestep.discount == 0.0
    obs = timestep.observation
    assert obs["time"][0] < 0.5
    assert obs["object_pose"][2] < min(scene.start_pose[2], scene.goal_pose[2]) - envs.DROP_HEIGHT
    assert env.step(np.zeros(9)).first()  # dm_env: the next step starts a new episode
    # The replay's way: the drop does not end it, the object lands on the floor.
    env = envs.load(scene, remove=("table",), time_limit=1.0, initial_qpos=policy.initial_qpos, drop_terminates=False)
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(np.array([base, 0, 0, 0, 0, 0, 0, 0, 0.0]))
    assert timestep.discount == 1.0 and timestep.observation["object_pose"][2] < 0.3  # on the floor, far below the 0.755 m table


def test_the_weld_holds_while_the_hand_is_told_to_close(planned):
    scene, plan = planned
    policy = envs.PlanPolicy(scene, plan, grasp="weld")
    env = envs.load(scene, grasp="weld", initial_qpos=policy.initial_qpos)
    weld = env.physics.model.ptr.equality("grasp").id
    timestep = env.reset()
    assert env.physics.data.ptr.eq_active[weld] == 0
    for command, attached in ((policy.grasp.width, 1), (policy.open_width, 0)):
        action = policy(timestep)
        action[8] = command
        timestep = env.step(action)
        assert env.physics.data.ptr.eq_active[weld] == attached and env.task.attached == bool(attached)


def test_bad_arguments(planned):
    scene, _ = planned
    with pytest.raises(mjcplan.ParameterError, match="cannot remove"):
        envs.load(scene, remove=("sofa",))
    with pytest.raises(mjcplan.ParameterError, match="grasp"):
        envs.load(scene, grasp="glue")
    with pytest.raises(mjcplan.ParameterError, match="time_limit"):
        envs.load(scene, time_limit=-1.0)
    with pytest.raises(mjcplan.ParameterError, match="initial_qpos"):
        envs.load(scene, initial_qpos=np.zeros(3))
    assert isinstance(envs.load(SCENES / "tatami_flip.xml").task, envs.ManipulationTask)  # a scene file will do


def test_import_mjcplan_does_not_load_dm_controls_mujoco_wrapper():
    code = "import sys, mjcplan; print('dm_control.mujoco' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert result.returncode == 0 and result.stdout.strip() == "False", result.stderr
