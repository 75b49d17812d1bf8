"""Robot motion: the joint-torque limit on a known load, and the trajectories of every scene's plan."""

import mink
import mujoco
import numpy as np
import pytest

import mjcplan
from mjcplan.robot.limits import JointTorqueLimit
from mjcplan.robot.motion import POSITION_TOLERANCE, ROTATION_TOLERANCE
from mjcplan.planning.rrt import RRTLimits
from conftest import SCENE_NAMES, STATIC_ONLY


def _pendulum():
    """One 0.5 m link (1 kg at its middle) on a hinge about y, hanging down at q = 0; a site at the tip."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    body = spec.worldbody.add_body(name="link", pos=[0, 0, 1])
    body.add_joint(name="hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0], range=[-3, 3])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, -0.5], size=[0.02, 0, 0], mass=0)
    body.add_site(name="tip", pos=[0, 0, -0.5])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=[0, 0, -0.25], size=[0.01, 0, 0], mass=1.0)
    spec.compiler.autolimits = True
    return spec.compile()


def solve_qp(model, limit=None, steps=200):
    configuration = mink.Configuration(model)
    configuration.update(np.zeros(1))
    task = mink.FrameTask("tip", "site", position_cost=1.0, orientation_cost=0.0)
    task.set_target(mink.SE3.from_translation(np.array([0.5, 0.0, 1.0])))  # the tip straight out: horizontal
    limits = [mink.ConfigurationLimit(model)] + ([limit] if limit else [])
    for _ in range(steps):
        dq = mink.solve_ik(configuration, [task], 1.0, "daqp", damping=1e-3, limits=limits)
        configuration.integrate_inplace(np.clip(dq, -0.05, 0.05), 1.0)
    return configuration.q.copy()


def test_torque_limit_holds_exactly_on_a_known_load():
    model = _pendulum()
    limit = JointTorqueLimit(model, "tip", [0], [2.0], safety=1.0)
    limit.set_wrench([0.0, 0.0, 2.0])  # the hand holds up a 2 N load: its weight hangs on the tip
    free = solve_qp(model)
    # Horizontal: gravity 1 kg * g * 0.25 m = 2.45 N m plus 2 N * 0.5 m = 1 N m: 3.45 N m > 2 N m.
    assert abs(limit.torques(free)[0]) == pytest.approx(9.80665 * 0.25 + 1.0, rel=1e-3)
    held = solve_qp(model, limit)
    tau = abs(limit.torques(held)[0])
    assert tau <= 2.0 + 1e-3  # the limit holds ...
    assert tau == pytest.approx(2.0, abs=2e-2)  # ... exactly: the arm stops where the torque reaches it
    # Closed form for where it stops: (m g 0.25 + 2 * 0.5) sin(q) = 2.
    assert abs(held[0]) == pytest.approx(np.arcsin(2.0 / 3.45166), abs=2e-2)


@pytest.fixture(scope="session")
def trajectories(scenes):
    out = {}
    for name in SCENE_NAMES:
        scene = scenes[name]
        plan = mjcplan.plan(scene, thickness="dynamic", seed=0, limits=RRTLimits(max_time=60.0),
                            friction="static" if name in STATIC_ONLY else "kinetic", baseline=True)
        # The baseline is the same path through sequential IK without the torque limit (None when the
        # scene does not plan: that fails its own test, not every scene's).
        out[name] = (plan, plan.baseline_trajectory)
    return out


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_trajectory_respects_limits(scenes, trajectories, name, record_property):
    scene = scenes[name]
    plan, baseline = trajectories[name]
    assert plan.success, plan.reason
    trajectory = plan.robot_trajectory
    assert trajectory.success and len(trajectory.qpos) == len(plan.object_path)
    assert trajectory.qpos.shape[1] == scene.model.nq
    assert np.all(np.abs(trajectory.predicted_torques) <= scene.robot.torque_limits + 1e-6)
    assert trajectory.position_errors.max() <= POSITION_TOLERANCE
    assert trajectory.rotation_errors.max() <= ROTATION_TOLERANCE
    base_x = trajectory.qpos[:, scene.robot.base_qpos_adr]
    assert np.abs(np.diff(base_x)).max() <= scene.robot.base_step + 1e-9
    assert np.all(trajectory.qpos[:, scene.robot.compliance_qpos_adr] == 0.0)
    # Physics agrees the arm stays out of the environment (1 mm tolerance for the 5 mm-clearance limit).
    model, data = scene.model, mujoco.MjData(scene.model)
    robot, env = set(scene.robot.geom_ids.tolist()), set(scene.environment_geom_ids.tolist())
    base_y = []
    for qpos in trajectory.qpos:
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        base_y.append(data.body("base").xpos[1:].copy())
        for contact in data.contact[: data.ncon]:
            pair = {contact.geom1, contact.geom2}
            if pair & robot and pair & env:
                assert contact.dist > -1e-3, f"{scene.geom_name(contact.geom1)} / {scene.geom_name(contact.geom2)}"
    assert np.ptp(np.array(base_y), axis=0).max() < 1e-12  # the base only moves along x
    # The paper's baseline (sequential IK, no torque limit) on the same path, reported beside ours.
    record_property("peak_ratio_optimised", trajectory.peak_torque_ratio.round(3).tolist())
    record_property("peak_ratio_sequential_ik", baseline.peak_torque_ratio.round(3).tolist())
    print(name, "optimised", trajectory.peak_torque_ratio.round(2), "sequential IK", baseline.peak_torque_ratio.round(2))
    assert len(baseline.qpos) > 0


def test_a_second_trajectory_of_the_same_plan_is_the_same(scenes):
    """The motion's model, task and limits are kept per scene and reused: a second call (after one with
    other limits) gives the same trajectory, bit for bit."""
    from mjcplan.robot.motion import optimise_robot_motion

    scene = scenes["cabinet_upright"]
    plan = mjcplan.plan(scene, thickness="dynamic", seed=0, optimise_motion=False)
    args = (scene, plan.candidate, plan.object_path, plan.hand_forces, plan.hand_torques)
    first = optimise_robot_motion(*args)
    optimise_robot_motion(*args, torque_limit=False, collision_avoidance=False)
    again = optimise_robot_motion(*args)
    assert first.success and np.array_equal(first.qpos, again.qpos)
    assert np.array_equal(first.predicted_torques, again.predicted_torques)


def test_a_missed_step_says_which_limit_held_the_arm_and_what_to_change():
    from mjcplan.robot.motion import missed_step_reason

    ranges = np.array([[-1.0, 1.0]] * 8)
    q = np.zeros(8)
    outrun = missed_step_reason(41, 0.0076, np.radians(0.4), 0.0157, 0.01, 0.01, q, ranges, None)
    assert outrun.startswith("step 41: TCP 7.6 mm / 0.4 deg from the hand pose (limits 5 mm / 2 deg)")
    assert "moved 15.7 mm this step, 5.7 mm more than the base can follow (base_step 10 mm" in outrun and "raise" in outrun
    lagging = missed_step_reason(3, 0.006, 0.0, 0.008, 0.01, 0.01, q, ranges, None)
    assert "the base moved its full base_step (10 mm)" in lagging
    q[3] = 1.0 - 1e-4
    assert "joint3 at the end of its range" in missed_step_reason(3, 0.006, 0.0, 0.002, 0.0, 0.01, q, ranges, None)
    q[3] = 0.0
    ratios = np.array([0.2, 1.0, 0.3, 0, 0, 0, 0])
    assert "joint2 at its torque bound" in missed_step_reason(3, 0.006, 0.0, 0.002, 0.0, 0.01, q, ranges, ratios)
    assert "not reached in the step's QPs" in missed_step_reason(3, 0.006, 0.0, 0.002, 0.0, 0.01, q, ranges, ratios * 0.5)
    assert all("\n" not in m and len(m) < 300 for m in (outrun, lagging))


def test_the_arm_keeps_clear_of_the_object_along_the_path():
    """panel_stand stands a panel on its edge: checked only at the grasp's start and goal IK, the motion
    once swung links 2-4 through the panel (78 mm deep; the replay's hand then met 1207 N), and without the
    object in the clearance link 3 still grazes it (0.02 mm). The motion stage keeps the arm's links 5 mm
    (its clearance) from the object at every path pose."""
    from mjcplan.robot.kinematics import GRIPPER_BODIES, ArmModel

    scene = mjcplan.load_scene("panel_stand")
    plan = mjcplan.plan(scene, seed=0)
    assert plan.success, plan.reason
    arm = ArmModel(scene)
    model, data = arm.model, arm.data
    arm.set_fingers(plan.grasp.width)
    gripper = {model.body(name).id for name in GRIPPER_BODIES} | {model.body("base").id}
    links = [int(g) for g in arm.robot_geoms if model.geom_bodyid[g] not in gripper]
    nearest = np.inf
    for q, pose in zip(plan.robot_trajectory.arm_q, plan.object_path):
        arm.set_object(pose)
        data.qpos[:] = arm.with_fingers(q)
        mujoco.mj_kinematics(model, data)
        nearest = min(nearest, min(mujoco.mj_geomDistance(model, data, g, int(o), 0.05, None)
                                   for g in links for o in arm.object_geoms))
    assert nearest > 0.004, f"an arm link comes {nearest * 1000:.2f} mm from the object"


def test_a_step_out_of_the_arms_reach_says_so_and_suggests_only_what_a_user_can_do():
    """box_tip_v3 (tests/scenes): the tip takes each of its three grasps out of reach (the wrist at its 649 mm from
    the shoulder, the TCP Jacobian singular); no finer cut reaches it. The reason once blamed "collision clearance,
    joint speed or the arm's stretch" and told the user to "cut the path finer", which no option does."""
    from conftest import BOX_TIP
    from mjcplan.robot.motion import missed_step_reason, wrist_reach
    from mjcplan.robot.kinematics import ArmModel

    scene = mjcplan.load_scene(BOX_TIP)
    assert wrist_reach(ArmModel(scene)) == pytest.approx(0.6488, abs=2e-4)
    plan = mjcplan.plan(scene, seed=0)
    assert not plan.success
    assert "the arm at full stretch (the wrist 649 mm from the shoulder, its reach 649 mm)" in plan.reason
    assert "cut the path finer" not in plan.reason and "--seed" in plan.reason
    ranges, q = np.array([[-1.0, 1.0]] * 8), np.zeros(8)
    free = missed_step_reason(3, 0.006, 0.0, 0.002, 0.0, 0.01, q, ranges, None, (0.60, 0.6488))
    assert "not reached in the step's QPs" in free and "cut the path finer" not in free and "--seed" in free
    assert "full stretch" in missed_step_reason(3, 0.006, 0.0, 0.002, 0.0, 0.01, q, ranges, None, (0.6485, 0.6488))
