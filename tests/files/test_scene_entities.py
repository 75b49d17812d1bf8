"""The 3D scene's entities: arrows along their forces (x onto a direction), every collision geom drawn in
every /scene message of a real replay's log, meshes and capsules as primitives."""

import math

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from conftest import ROBOT_FRAMES
from mjcplan.files.scene_entities import FORCE_SCALE, MIN_ARROW_FORCE, geom_primitives, x_onto


# --- Arrows -------------------------------------------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 1e-3))
def test_x_onto_takes_x_to_the_direction(v):
    direction = np.asarray(v) / np.linalg.norm(v)
    quat = x_onto(direction)
    assert np.linalg.norm(quat) == pytest.approx(1.0)
    rotated = np.zeros(3)
    mujoco.mju_rotVecQuat(rotated, np.array([1.0, 0.0, 0.0]), quat)
    assert np.allclose(rotated, direction, atol=1e-9)


def _arrow_direction(arrow: dict) -> np.ndarray:
    q = arrow["pose"]["orientation"]
    return Rotation.from_quat([q["x"], q["y"], q["z"], q["w"]]).apply([1.0, 0.0, 0.0])


def _angle(a, b) -> float:
    return math.degrees(math.acos(np.clip(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0)))


def test_every_arrow_points_along_its_logged_force(task_log):
    scene, _, _, messages, _ = task_log
    contacts = {t: m["contacts"] for t, m in messages["/contacts"]}
    hand = {t: m["hand_force"] for t, m in messages["/hand_wrench"]}
    supports = hands = 0
    for t, update in messages["/scene"]:
        entities = {e["id"]: e for e in update["entities"]}
        logged = [c for c in contacts[t] if np.linalg.norm([c["force"][k] for k in "xyz"]) >= MIN_ARROW_FORCE]
        arrows = entities["support_forces"]["arrows"]
        assert len(arrows) == len(logged), t
        for arrow, contact in zip(arrows, logged):
            force = np.array([contact["force"][k] for k in "xyz"])
            assert [arrow["pose"]["position"][k] for k in "xyz"] == [contact["point"][k] for k in "xyz"]
            assert _angle(_arrow_direction(arrow), force) < 1.0, (t, force)
            assert arrow["shaft_length"] == pytest.approx(np.linalg.norm(force) * FORCE_SCALE)
            supports += 1
        force = np.array([hand[t][k] for k in "xyz"])
        for arrow in entities["hand_force"]["arrows"]:
            assert _angle(_arrow_direction(arrow), force) < 1.0, (t, force)
            hands += 1
    assert supports > 100 and hands > 50  # the tatami rests on the table, the hand pushes throughout


# --- The robot, object and environment in 3D ----------------------------------------------------------------


def test_scene_holds_robot_object_and_environment_geometry_in_every_message(task_log):
    scene, _, _, messages, _ = task_log
    model = scene.model
    for t, update in messages["/scene"]:
        entities = {e["id"]: e for e in update["entities"]}
        for frame in (*ROBOT_FRAMES, "object", "table", "world"):
            e = entities[frame]
            assert e["frame_id"] == frame and e["frame_locked"], (t, frame)
            assert e["cubes"] or e["cylinders"] or e["spheres"] or e["triangles"], (t, frame)
    last = {e["id"]: e for e in messages["/scene"][-1][1]["entities"]}
    # every collision geom is drawn: capsules as a cylinder and two spheres
    for b in range(model.nbody):
        name = model.body(b).name
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b and (model.geom_contype[g] or model.geom_conaffinity[g])]
        if not geoms:
            continue
        e = last[name]
        kinds = [mujoco.mjtGeom(int(model.geom_type[g])) for g in geoms]
        boxes = sum(k in (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_PLANE) for k in kinds)
        cylinders = sum(k in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE) for k in kinds)
        assert (len(e["cubes"]), len(e["cylinders"])) == (boxes, cylinders), name
        assert len(e["spheres"]) == 2 * kinds.count(mujoco.mjtGeom.mjGEOM_CAPSULE), name
        assert cylinders > 0 or name not in ROBOT_FRAMES[:8], name  # the arm's links are cylinders and capsules
    palm = last["gripper_base"]["cubes"][0]
    assert [palm["size"][k] for k in "xyz"] == pytest.approx([0.075, 0.1022, 0.104])
    assert [palm["pose"]["position"][k] for k in "xyz"] == pytest.approx([0.0, 0.0, 0.051])


def test_mesh_and_capsule_primitives():
    """A mesh's triangle list, placed by its pose, reproduces the vertices as written in the MJCF (MuJoCo
    re-centres meshes); a capsule is a cylinder between two end spheres."""
    vertices = np.array([[0.3, 0.1, 0.0], [0.5, 0.1, 0.0], [0.3, 0.4, 0.0], [0.3, 0.1, 0.2]])
    spec = mujoco.MjSpec()
    spec.add_mesh(name="tetra", uservert=vertices.ravel().tolist())
    body = spec.worldbody.add_body(name="thing", pos=[1, 2, 3])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="tetra")
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, 0.4], size=[0.05, 0, 0])
    model = spec.compile()
    mesh = geom_primitives(model, 0)["triangles"][0]
    p, q = mesh["pose"]["position"], mesh["pose"]["orientation"]
    rot = Rotation.from_quat([q["x"], q["y"], q["z"], q["w"]])
    points = rot.apply([[v["x"], v["y"], v["z"]] for v in mesh["points"]]) + [p["x"], p["y"], p["z"]]
    distances = np.linalg.norm(points[:, None, :] - vertices[None, :, :], axis=2)  # MuJoCo stores float32
    assert len(points) == len(vertices) and np.all(distances.min(axis=0) < 1e-6)
    assert len(mesh["indices"]) == 12 and mesh["colors"] == []
    capsule = geom_primitives(model, 1)
    assert [capsule["cylinders"][0]["size"][k] for k in "xyz"] == pytest.approx([0.1, 0.1, 0.4])
    ends = sorted(s["pose"]["position"]["z"] for s in capsule["spheres"])
    assert ends == pytest.approx([0.0, 0.4])
