"""The replay's physics model, an MjSpec edit of the scene: supports removed, the arm's torque limits kept
or lifted, the friction grip (its force, noslip, elliptic cones) or an inactive weld, and the sensors the
observations are read from; the weld's relative pose; the shared argument checks."""

import mujoco
import numpy as np
import pytest

import mjcplan
from mjcplan.bodies import ARM_JOINTS
from mjcplan.envs.model import (
    NOSLIP_ITERATIONS,
    OBSERVATION_SHAPES,
    as_slice,
    build_physics_model,
    check_grip_force,
    set_weld,
)
from mjcplan.poses import compose, inverse

LIMITS = [50, 50, 30, 30, 30, 20, 20]


@pytest.fixture(scope="module")
def scene(scenes):
    return scenes["cabinet_upright"]


def test_the_default_model_enforces_the_limits_and_grips_by_friction(scene):
    model = build_physics_model(scene)
    for joint, limit in zip(ARM_JOINTS, LIMITS):
        assert model.actuator_forcelimited[model.actuator(joint).id]
        np.testing.assert_array_equal(model.actuator(joint).forcerange, [-limit, limit])
    np.testing.assert_array_equal(model.actuator("gripper").forcerange, [-30.0, 30.0])  # the MJCF's grip force
    assert model.opt.noslip_iterations == NOSLIP_ITERATIONS and model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, "grasp") < 0
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "table") >= 0
    soft = build_physics_model(scene, grip_force=12.0)
    np.testing.assert_array_equal(soft.actuator("gripper").forcerange, [-12.0, 12.0])


def test_reported_limits_a_weld_and_a_support_removed(scene):
    model = build_physics_model(scene, remove=("table",), torque_limits="reported", grasp="weld")
    for joint in ARM_JOINTS:  # the motors apply whatever is asked
        actuator = model.actuator(joint).id
        assert not model.actuator_forcelimited[actuator] and not model.actuator_ctrllimited[actuator]
    assert model.actuator_forcelimited[model.actuator("gripper").id]
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "table") < 0
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object") >= 0
    assert model.nbody == scene.model.nbody - 1
    weld = model.equality("grasp")
    assert model.eq_type[weld.id] == mujoco.mjtEq.mjEQ_WELD and not model.eq_active0[weld.id]  # attached later
    assert model.body(model.eq_obj2id[weld.id]).name == "object"
    assert model.nexclude == 3  # gripper base and fingers do not collide with the object they are welded to
    assert model.opt.noslip_iterations == 0


def test_the_observation_sensors_fill_the_observations(scene):
    """Every observation but the flange F/T (the robot's own hand_force and hand_torque) is an obs_ sensor."""
    model = build_physics_model(scene)
    names = [model.sensor(i).name for i in range(model.nsensor)]
    assert names[:2] == ["hand_force", "hand_torque"]
    size = sum(int(model.sensor(n).dim[0]) for n in names if n.startswith("obs_"))
    # the two contact sensors give (points found, net force (3,)) each: contact_points and contact_forces
    assert size + 6 == sum(int(np.prod(shape)) for shape in OBSERVATION_SHAPES.values()) == 67
    assert [int(model.sensor(n).dim[0]) for n in ("obs_hand_contact", "obs_object_contact")] == [4, 4]


@pytest.mark.parametrize("changes, words", [
    ({"torque_limits": "sometimes"}, "torque_limits must be one of enforced, reported"),
    ({"grasp": "glue"}, "grasp must be one of friction, weld"),
    ({"remove": ("sofa",)}, "cannot remove 'sofa'"),
    ({"remove": ("object",)}, "cannot remove 'object'"),
], ids=["torque-limits", "grasp", "remove-sofa", "remove-object"])
def test_bad_arguments_are_one_error(scene, changes, words):
    with pytest.raises(mjcplan.ParameterError, match=words):
        build_physics_model(scene, **changes)


def test_set_weld_holds_the_object_where_it_lies_in_the_hand(scene):
    model = build_physics_model(scene, grasp="weld")
    data = mujoco.MjData(model)
    data.qpos[:] = scene.start_qpos
    mujoco.mj_kinematics(model, data)
    weld = model.equality("grasp").id
    set_weld(model, data, weld)
    gripper, obj = model.body("gripper_base").id, model.body("object").id
    expected = compose(inverse(np.r_[data.xpos[gripper], data.xquat[gripper]]), np.r_[data.xpos[obj], data.xquat[obj]])
    np.testing.assert_allclose(model.eq_data[weld, 3:10], expected, atol=1e-12)
    np.testing.assert_array_equal(model.eq_data[weld, [0, 1, 2, 10]], [0, 0, 0, 1])


def test_as_slice_and_the_grip_force_check():
    assert as_slice([3, 4, 5]) == slice(3, 6)
    np.testing.assert_array_equal(as_slice([3, 5, 6]), [3, 5, 6])
    assert check_grip_force(None) is None and check_grip_force(12) == 12.0
    for bad in (0, -5, float("nan"), float("inf")):
        with pytest.raises(mjcplan.ParameterError, match="grip_force"):
            check_grip_force(bad)


def test_the_free_fingers_settle_where_the_gripper_is_commanded(scene):
    """Holding nothing, the finger servo drives the opening to its command and rests there. With kv = 100 it
    did not at the 2 ms step: its force flipped between -30 and +30 N every step, the fingers chattered at
    0.47 m/s and stayed wherever they were (31 mm of a 34 mm command), and at release they hammered the
    pipe of pipe_roll into rolling."""
    model = build_physics_model(scene, remove=("table",))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("start").id)
    fingers = [model.jnt_qposadr[model.joint(name).id] for name in ("left_finger", "right_finger")]
    speeds = [model.jnt_dofadr[model.joint(name).id] for name in ("left_finger", "right_finger")]
    arm = [model.actuator(joint).id for joint in ARM_JOINTS]
    arm_dofs = [model.jnt_dofadr[model.joint(joint).id] for joint in ARM_JOINTS]
    gripper = model.actuator("gripper").id
    data.qpos[fingers] = 0.015
    mujoco.mj_forward(model, data)
    for command in (0.06, 0.068, 0.02):  # a step, a small step, a closing step
        for _ in range(250):  # 0.5 s
            data.ctrl[gripper] = command
            data.ctrl[arm] = data.qfrc_bias[arm_dofs]  # the arm holds itself up
            mujoco.mj_step(model, data)
        assert np.sum(data.qpos[fingers]) == pytest.approx(command, abs=2e-4)
        assert np.max(np.abs(data.qvel[speeds])) < 1e-3
        assert abs(data.actuator_force[gripper]) < 1.0



def test_a_replay_model_is_a_copy_of_one_compiled_per_scene_and_settings():
    """build_physics_model compiles a scene's MJCF once per removal, torque mode, grasp and grip force and
    hands out copies: the same numbers, but the caller's own (a perturbation changes only its copy)."""
    import mjcplan
    from mjcplan.envs.model import build_physics_model
    from mjcplan.envs.uncertainty import Uncertainty, draw

    scene = mjcplan.load_scene("crate_push")
    a, b = build_physics_model(scene), build_physics_model(scene)
    assert a is not b and np.array_equal(a.geom_friction, b.geom_friction) and np.array_equal(a.body_mass, b.body_mass)
    perturbed = build_physics_model(scene, perturbation=draw(Uncertainty(), 0, 1))
    assert not np.array_equal(perturbed.body_mass, a.body_mass)
    assert np.array_equal(build_physics_model(scene).body_mass, a.body_mass)  # the nominal one untouched
    without = build_physics_model(scene, remove=("table",))
    assert without.ngeom < a.ngeom


def test_one_f_t_reading_gives_the_batched_numbers_bit_for_bit():
    """The controller's per-step reading (hand_force, hand_force_torque) and the measurements' batched one
    (wrenches) do the same operations: the same bits on random readings."""
    import mjcplan
    from mjcplan.envs.model import HandSensor, build_physics_model

    scene = mjcplan.load_scene("tatami_flip")
    sensor = HandSensor(build_physics_model(scene), scene.robot)
    rng = np.random.default_rng(3)
    quats = rng.normal(size=(200, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    readings = rng.normal(size=(200, 6)) * 30.0
    _, _, forces, torques, _ = sensor.wrenches(quats, readings)
    for quat, reading, force, torque in zip(quats, readings, forces, torques):
        one_force, one_torque = sensor.hand_force_torque(quat, reading)
        assert np.array_equal(sensor.hand_force(quat, reading), force)
        assert np.array_equal(one_force, force) and np.array_equal(one_torque, torque)
