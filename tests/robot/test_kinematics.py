"""The planning-time arm model: its edits of the scene, which geom is whose, the TCP error, IK to a
reachable pose, static torques against finite differences of the TCP position."""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mjcplan
from mjcplan.robot.kinematics import ArmModel
from mjcplan.poses import make_pose
from mjcplan.bodies import environment_geoms


@pytest.fixture(scope="module")
def arm():
    return ArmModel(mjcplan.load_scene("cabinet_upright"))


def tcp_pose(arm, q):
    arm.data.qpos[:] = q
    mujoco.mj_kinematics(arm.model, arm.data)
    return make_pose(arm.data.site_xpos[arm.tcp_site].copy(), Rotation.from_matrix(arm.data.site_xmat[arm.tcp_site].reshape(3, 3)))


def test_the_planning_model_is_rigid_with_a_mocap_object(arm):
    model = arm.model
    assert model.nq == 10 and model.nu == 0 and model.nkey == 0
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "compliance_x") < 0
    assert model.body("object").mocapid[0] >= 0
    names = {model.geom(g).name for g in arm.robot_geoms}
    assert {"left_pad", "right_pad"} <= names
    assert set(arm.gripper_geoms) <= set(arm.robot_geoms)
    # Robot, object and environment split the geoms with nothing left over.
    parts = [set(arm.robot_geoms), set(arm.object_geoms), set(environment_geoms(model))]
    assert sum(map(len, parts)) == model.ngeom and set().union(*parts) == set(range(model.ngeom))


def test_tcp_error_is_zero_at_the_tcp_and_the_turn_away_from_it(arm):
    q = arm.q_rest
    here = tcp_pose(arm, q)
    assert arm.tcp_pose_error(q, here) == pytest.approx((0.0, 0.0), abs=1e-7)
    turned = make_pose(here[:3] + [0.03, 0.0, 0.04], Rotation.from_quat(np.roll(here[3:], -1)) * Rotation.from_rotvec([0, 0.2, 0]))
    position, angle = arm.tcp_pose_error(q, turned)
    assert position == pytest.approx(0.05, abs=1e-12) and angle == pytest.approx(0.2, abs=1e-9)


def test_ik_reaches_a_pose_the_arm_can_take(arm):
    q_goal = arm.q_rest.copy()
    q_goal[arm.arm_qpos] += [0.2, -0.15, 0.1, 0.2, -0.1, 0.15, 0.1]
    target = tcp_pose(arm, q_goal)
    result = arm.solve_tcp(target, arm.q_rest)
    assert result.success, (result.position_error, result.rotation_error)
    assert result.position_error < 5e-4 and result.rotation_error < np.radians(0.3)
    assert arm.tcp_pose_error(result.q, target)[0] < 5e-4
    low, high = arm.joint_range.T
    moved = result.q[[arm.base_qpos, *arm.arm_qpos]]
    assert (moved >= low - 1e-6).all() and (moved <= high + 1e-6).all()


def test_static_torques_are_gravity_plus_the_virtual_work_of_the_hand_force(arm):
    q = arm.q_rest.copy()
    q[arm.arm_qpos] += [0.1, 0.2, -0.1, 0.3, 0.1, -0.2, 0.1]
    force = np.array([5.0, -3.0, 20.0])
    gravity_only = arm.joint_torques(q, np.zeros(3))
    with_force = arm.joint_torques(q, force)
    # J^T F by finite differences of the TCP position: ∂p/∂q_i · F.
    eps = 1e-6
    expected = np.zeros(7)
    for i, adr in enumerate(arm.arm_qpos):
        plus, minus = q.copy(), q.copy()
        plus[adr] += eps
        minus[adr] -= eps
        expected[i] = (tcp_pose(arm, plus)[:3] - tcp_pose(arm, minus)[:3]) @ force / (2 * eps)
    np.testing.assert_allclose(with_force - gravity_only, expected, atol=1e-6)
    assert np.abs(gravity_only[1]) > 1.0  # the shoulder holds the arm's own weight


def test_the_rest_pose_touches_nothing(arm):
    assert arm.robot_collisions(arm.q_rest) == []


def test_each_arm_model_has_its_own_copy_of_the_planning_model(arm):
    """Compiled once per scene, copied per ArmModel: editing one arm's model leaves the next one's alone;
    the planning model carries no textures (never rendered)."""
    other = ArmModel(arm.scene)
    assert other.model is not arm.model and other.model.ntex == 0
    saved = other.model.geom_margin.copy()
    other.model.geom_margin[:] = 0.5
    assert np.array_equal(ArmModel(arm.scene).model.geom_margin, saved)


def test_the_cached_gripper_rest_pose_gives_the_distances_of_a_fresh_arm(arm):
    """gripper_distances_at reuses the rest pose's kinematics per finger opening: the same distances as
    a fresh arm's, also after other calls moved the arm and the fingers."""
    scene = arm.scene
    tcp = make_pose([0.2, 0.55, 0.765], Rotation.from_euler("x", np.pi))  # the fingertips at the table top
    arm.set_fingers(0.02)
    first = arm.gripper_distances_at(tcp)
    assert "table_top" in first
    arm.robot_collisions(arm.q_rest + 0.1)
    arm.set_fingers(0.05)
    arm.gripper_distances_at(tcp)
    arm.set_fingers(0.02)
    fresh = ArmModel(scene)
    fresh.set_fingers(0.02)
    assert arm.gripper_distances_at(tcp) == first == fresh.gripper_distances_at(tcp)
