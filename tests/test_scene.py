"""The robot model against the fact sheet, the four task scenes, and the loader's errors (the keyframes'
are tests/test_keyframes.py's)."""

import mujoco
import numpy as np
import pytest

import mjcplan
from mjcplan.bodies import ARM_JOINTS
from conftest import GOOD_OBJECT, ROBOT_XML, SCENE_NAMES
from conftest import one_line_scene_error as _one_line_error, write_scene as _write

# xarm7_facts.md §2.1 (URDF set xarm7_type7_HT_BR2): link masses, kg.
FACT_LINK_MASSES = {
    "link_base": 0.88556, "link1": 2.382, "link2": 1.869, "link3": 1.6383,
    "link4": 1.7269, "link5": 1.3203, "link6": 1.325, "link7": 0.17,
}


@pytest.fixture(scope="module")
def robot():
    model = mujoco.MjModel.from_xml_path(str(ROBOT_XML))
    return model, mujoco.MjData(model)


def _in_arm_base(model, data, point):
    base = data.body("link_base")
    return base.xmat.reshape(3, 3).T @ (point - base.xpos)


def test_zero_pose_flange_and_tcp_match_fact_sheet(robot):
    model, data = robot
    mujoco.mj_forward(model, data)
    flange = _in_arm_base(model, data, data.body("link7").xpos) * 1000
    tcp = _in_arm_base(model, data, data.site("tcp").xpos) * 1000
    np.testing.assert_allclose(flange, [206.0, 0.0, 120.5], atol=0.5)
    np.testing.assert_allclose(tcp, [206.0, 0.0, -51.5], atol=0.5)


def test_link_masses_match_fact_sheet(robot):
    model, _ = robot
    for name, mass in FACT_LINK_MASSES.items():
        assert model.body(name).mass[0] == pytest.approx(mass, abs=1e-6), name
    # Gripper: 0.802 kg spec (§3.1) as base + two fingers.
    gripper = model.body_subtreemass[model.body("gripper_base").id]
    assert gripper == pytest.approx(0.802, abs=1e-3)


def test_actuator_force_ranges_are_the_torque_limits(robot):
    model, _ = robot
    limits = [50, 50, 30, 30, 30, 20, 20]
    for joint, limit in zip(ARM_JOINTS, limits):
        act = model.actuator(joint)
        np.testing.assert_allclose(act.forcerange, [-limit, limit])
        assert model.actuator_forcelimited[act.id]


def test_compliance_hinge_ranges_are_the_papers():
    model = mujoco.MjModel.from_xml_path(str(ROBOT_XML))
    np.testing.assert_allclose(model.joint("compliance_x").range, np.radians([-0.5, 0.5]), rtol=1e-8)
    np.testing.assert_allclose(model.joint("compliance_y").range, np.radians([-0.859, 0.859]), rtol=1e-8)


@pytest.mark.parametrize(
    "arm_q",
    [
        [0, 0, 0, 0, 0, 0, 0],
        [0.3, -0.7, 0.4, 1.2, -0.5, 1.0, 0.2],
        [1.57, 0.9, -1.0, 2.5, 1.3, -0.8, 2.0],
    ],
)
def test_gravity_torques_rne_vs_jacobian_sum(robot, arm_q):
    """mj_rne at rest against an independent sum of J_com^T (m g) over every body."""
    model, data = robot
    data.qpos[:] = 0
    for name, q in zip(ARM_JOINTS, arm_q):
        data.qpos[model.joint(name).qposadr[0]] = q
    data.qvel[:] = 0
    mujoco.mj_forward(model, data)
    rne = np.zeros(model.nv)
    mujoco.mj_rne(model, data, 0, rne)
    expected = np.zeros(model.nv)
    jacp = np.zeros((3, model.nv))
    for body in range(1, model.nbody):
        mujoco.mj_jac(model, data, jacp, None, data.xipos[body], body)
        expected -= jacp.T @ (model.body_mass[body] * model.opt.gravity)
    dofs = [model.joint(name).dofadr[0] for name in ARM_JOINTS]
    np.testing.assert_allclose(rne[dofs], expected[dofs], atol=1e-6)
    assert np.abs(expected[dofs]).max() > 1.0  # the test means something: gravity loads the arm


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_scene_loads_with_contract(scenes, name):
    scene = scenes[name]
    assert scene.model.nq == 19
    np.testing.assert_allclose(scene.robot.torque_limits, [50, 50, 30, 30, 30, 20, 20])
    assert scene.robot.payload == pytest.approx(3.5)
    assert scene.robot.max_hand_force == pytest.approx(34.32, abs=0.01)
    expected_mass = 2.5 if name.startswith("tatami") else 5.5
    assert scene.object.mass == pytest.approx(expected_mass, abs=1e-3)
    assert scene.object.mesh.is_volume or scene.object.mesh.vertices.shape[0] > 0
    # No robot geom counts as environment, and the table is there.
    assert not set(scene.environment_geom_ids) & set(scene.robot.geom_ids)
    assert "table" in scene.environment_body_names


@pytest.mark.parametrize("name", SCENE_NAMES)
@pytest.mark.parametrize("key", ["start", "goal"])
def test_object_rests_on_environment_without_penetration(scenes, name, key):
    scene = scenes[name]
    model = scene.model
    data = mujoco.MjData(model)
    pose = scene.start_pose if key == "start" else scene.goal_pose
    data.qpos[scene.object.qpos_adr : scene.object.qpos_adr + 7] = pose
    mujoco.mj_kinematics(model, data)
    fromto = np.zeros(6)
    distances = [
        mujoco.mj_geomDistance(model, data, int(g), int(e), 0.05, fromto)
        for g in scene.object.geom_ids
        for e in scene.environment_geom_ids
    ]
    assert min(distances) >= -1e-6, "object penetrates the environment"
    assert min(distances) <= 1e-3, "object is not within 1 mm of the environment"


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_robot_start_configuration_is_collision_free(scenes, name):
    scene = scenes[name]
    data = mujoco.MjData(scene.model)
    data.qpos[:] = scene.start_qpos
    mujoco.mj_forward(scene.model, data)
    robot_geoms = set(scene.robot.geom_ids.tolist())
    for contact in data.contact[: data.ncon]:
        assert not ({contact.geom1, contact.geom2} & robot_geoms), "robot touches something at start"


# ---------------------------------------------------------------- bad input


def test_good_minimal_scene_loads(tmp_path):
    scene = mjcplan.load_scene(_write(tmp_path, GOOD_OBJECT))
    assert scene.object.mass == pytest.approx(1.0)


def test_missing_file(tmp_path):
    _one_line_error(tmp_path / "nope.xml", "not found")


def test_malformed_xml_names_the_line(tmp_path):
    path = tmp_path / "broken.xml"
    path.write_text("<mujoco>\n  <worldbody>\n    <body name='object'>\n  </worldbody>\n</mujoco>\n")
    message = _one_line_error(path, "not valid MJCF")
    assert "line 3" in message or "line 4" in message


def test_no_object_body(tmp_path):
    body = '<body name="thing"><freejoint/><geom type="box" size="0.1 0.1 0.1" mass="1"/></body>'
    _one_line_error(_write(tmp_path, body), "no body named 'object'")


def test_object_without_free_joint(tmp_path):
    body = '<body name="object" pos="0 0 1"><geom type="box" size="0.1 0.1 0.1" mass="1"/></body>'
    _one_line_error(_write(tmp_path, body, keys=False), "free joint")


@pytest.mark.parametrize("mass", ["0", "-1"])
def test_non_positive_object_mass(tmp_path, mass):
    body = f'<body name="object"><freejoint/><geom type="box" size="0.1 0.1 0.1" mass="{mass}"/></body>'
    _one_line_error(_write(tmp_path, body), "non-positive mass")


def test_pad_numbers_come_from_the_pad_geoms(scenes):
    scene = scenes["tatami_flip"]
    model, robot = scene.model, scene.robot
    np.testing.assert_allclose(robot.pad_half_size, model.geom("left_pad").size[[0, 2]])  # 15 x 9.5 mm
    np.testing.assert_allclose(robot.pad_centre, [0.0, 0.0], atol=1e-12)
    assert robot.pad_friction == min(model.geom("left_pad").friction[0], model.geom("right_pad").friction[0])


def test_pad_faces_are_at_half_the_width_in_the_tcp_frame(scenes):
    """The MJCF convention the grasp model relies on: with each finger at q = w/2, the left pad's inner
    face is at TCP y = +w/2 (so it pushes the object along −y), the right pad's at −w/2, both centred on
    the TCP in x and z."""
    width = 0.03
    scene = scenes["tatami_flip"]
    model = scene.model
    data = mujoco.MjData(model)
    data.qpos[scene.robot.finger_qpos_adr] = width / 2
    mujoco.mj_kinematics(model, data)
    tcp = data.site(scene.robot.tcp_site)
    for name, side in (("left_pad", 1.0), ("right_pad", -1.0)):
        centre = tcp.xmat.reshape(3, 3).T @ (data.geom(name).xpos - tcp.xpos)
        inner = centre[1] - side * model.geom(name).size[1]
        assert inner == pytest.approx(side * width / 2, abs=1e-9)
        np.testing.assert_allclose(centre[[0, 2]], 0.0, atol=1e-9)
