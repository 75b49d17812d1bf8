"""Which bodies and geoms are the robot's, the object's and the environment's (on a real scene and on a model
without a robot), a geom as a mesh, the model's fingerprint, the texture-free spec and MuJoCo's warnings
collected."""

import mujoco
import numpy as np
import pytest

import mjcplan
from mjcplan.bodies import (
    OBJECT_BODY,
    body_geoms,
    environment_geoms,
    geom_mesh,
    model_fingerprint,
    mujoco_warnings,
    robot_bodies,
    robot_root,
    without_textures,
)


def _names(model, kind, ids):
    return {mujoco.mj_id2name(model, kind, int(i)) for i in ids}


def test_the_robot_is_the_subtree_of_the_base_x_joints_body(scenes):
    model = scenes["cabinet_upright"].model
    root = robot_root(model)
    assert model.body(root).id == model.jnt_bodyid[model.joint("base_x").id]
    bodies = _names(model, mujoco.mjtObj.mjOBJ_BODY, robot_bodies(model))
    assert {"gripper_base", "left_finger", "right_finger", *(f"link{i}" for i in range(1, 8))} <= bodies
    assert not {"world", OBJECT_BODY, "table"} & bodies
    for body in robot_bodies(model):  # closed under "child of": every robot body's parent is the robot's or the root's
        assert body == root or model.body_parentid[body] in robot_bodies(model)


def test_environment_geoms_are_neither_the_robots_nor_the_objects(scenes):
    scene = scenes["cabinet_upright"]
    model = scene.model
    environment = set(environment_geoms(model).tolist())
    robot = set(body_geoms(model, robot_bodies(model)).tolist())
    obj = set(body_geoms(model, [model.body(OBJECT_BODY).id]).tolist())
    assert not environment & robot and not environment & obj and not robot & obj
    assert environment | robot | obj == set(range(model.ngeom))  # nothing left over
    assert {"table_top", "left_pad", "right_pad"} & _names(model, mujoco.mjtObj.mjOBJ_GEOM, environment) == {"table_top"}
    assert obj == set(scene.object.geom_ids.tolist()) and environment == set(scene.environment_geom_ids.tolist())
    np.testing.assert_array_equal(body_geoms(model, [model.body(OBJECT_BODY).id]), sorted(obj))  # ascending


def test_a_model_without_a_robot_has_only_environment_and_object():
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    body = spec.worldbody.add_body(name=OBJECT_BODY, pos=[0, 0, 0.1])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.1])
    model = spec.compile()
    assert robot_root(model) == -1 and robot_bodies(model) == frozenset()
    np.testing.assert_array_equal(environment_geoms(model), [0])


def test_a_geom_as_a_mesh_in_its_bodys_frame():
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="thing", pos=[5, 5, 5])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.2, 0.3], pos=[1, 0, 0])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0, 0], pos=[0, 1, 0])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_ELLIPSOID, size=[0.1, 0.2, 0.3])
    model = spec.compile()
    box = geom_mesh(model, 0)
    np.testing.assert_allclose(box.bounds, [[0.9, -0.2, -0.3], [1.1, 0.2, 0.3]], atol=1e-12)  # not the body's world pose
    assert box.volume == pytest.approx(0.2 * 0.4 * 0.6)
    sphere = geom_mesh(model, 1)
    np.testing.assert_allclose(np.linalg.norm(sphere.vertices - [0, 1, 0], axis=1), 0.05, atol=1e-9)
    with pytest.raises(mjcplan.SceneError, match="unsupported type"):
        geom_mesh(model, 2)


def _small_model(mass=1.0, name="small"):
    spec = mujoco.MjSpec()
    spec.modelname = name
    body = spec.worldbody.add_body(name="thing", pos=[0, 0, 1])
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.1], mass=mass)
    return spec.compile()


def test_the_fingerprint_sees_a_physical_edit_and_not_the_models_name(scenes):
    fingerprint = model_fingerprint(_small_model())
    assert len(fingerprint) == 16 and int(fingerprint, 16) >= 0
    assert model_fingerprint(_small_model()) == fingerprint  # compiled again: the same
    assert model_fingerprint(_small_model(name="renamed")) == fingerprint
    assert model_fingerprint(_small_model(mass=1.001)) != fingerprint
    assert model_fingerprint(scenes["cabinet_upright"].model) == scenes["cabinet_upright"].fingerprint


def test_without_textures_leaves_a_model_with_no_texture_and_materials_pointing_at_none():
    spec = mujoco.MjSpec()
    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     width=64, height=64)
    material = spec.add_material(name="floor")
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1], material="floor")
    assert spec.compile().ntex == 1
    model = without_textures(spec).compile()
    assert model.ntex == 0 and model.nmat == 1 and (model.mat_texid == -1).all()


def test_mujoco_warnings_are_collected_and_the_previous_handler_comes_back():
    before = mujoco.get_mju_user_warning()
    with pytest.raises(RuntimeError), mujoco_warnings() as messages:
        mujoco.get_mju_user_warning()("a warning MuJoCo would have printed")
        raise RuntimeError("the body failed")
    assert messages == ["a warning MuJoCo would have printed"]
    assert mujoco.get_mju_user_warning() is before
