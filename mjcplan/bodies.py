"""The names a scene's model must have (docs/design.md §2) and which of its bodies and geoms are the
robot's, the object's and the environment's; geom meshes and the model's fingerprint (the grasp
cache's key). Everything here reads a compiled :class:`mujoco.MjModel`."""

from __future__ import annotations

import contextlib
import hashlib

import mujoco
import numpy as np
import trimesh

from mjcplan.errors import SceneError

OBJECT_BODY = "object"
ROBOT_ROOT_JOINT = "base_x"  # the robot's root body is the one this joint moves
ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
COMPLIANCE_JOINTS = ("compliance_x", "compliance_y")
FINGER_JOINTS = ("left_finger", "right_finger")
PAD_GEOMS = ("left_pad", "right_pad")


_FINGERPRINT_FIELDS = (
    "body_parentid", "body_pos", "body_quat", "body_mass", "body_ipos", "body_inertia",
    "jnt_type", "jnt_bodyid", "jnt_pos", "jnt_axis", "jnt_range", "jnt_limited", "jnt_stiffness", "dof_damping",
    "geom_type", "geom_bodyid", "geom_size", "geom_pos", "geom_quat", "geom_friction", "geom_contype",
    "geom_conaffinity", "geom_condim", "geom_priority", "geom_solref", "geom_solimp", "geom_margin", "geom_dataid",
    "mesh_vert", "mesh_face", "site_pos", "site_quat", "site_bodyid",
    "actuator_trntype", "actuator_trnid", "actuator_gear", "actuator_forcerange", "actuator_ctrlrange",
    "actuator_gainprm", "actuator_biasprm", "key_qpos", "numeric_data", "eq_type", "eq_data",
)


def model_fingerprint(model: mujoco.MjModel) -> str:
    """16 hex digits of SHA-256 over the model's physical arrays, floats rounded to 1e-9 (so the same file
    compiled on another machine gives the same digest) and its element names (not the model's name)."""
    digest = hashlib.sha256()
    digest.update(np.array([model.nq, model.nv, model.nu, model.nbody, model.njnt, model.ngeom, model.nkey]).tobytes())
    digest.update(np.round(np.concatenate([model.opt.gravity, [model.opt.timestep]]), 9).tobytes())
    for name in _FINGERPRINT_FIELDS:
        values = np.asarray(getattr(model, name, np.zeros(0)))
        if values.dtype.kind == "f":
            values = np.round(values.astype(np.float64), 9) + 0.0  # + 0.0: -0.0 and 0.0 alike
        digest.update(name.encode() + values.tobytes())
    digest.update(bytes(model.names).split(b"\0", 1)[-1])  # element names; not the model's own name
    return digest.hexdigest()[:16]


def geom_mesh(model: mujoco.MjModel, geom_id: int) -> trimesh.Trimesh:
    """One geom as a mesh in its body's frame (boxes exactly; meshes as stored; other primitives tessellated)."""
    gtype = model.geom_type[geom_id]
    size = model.geom_size[geom_id]
    if gtype == mujoco.mjtGeom.mjGEOM_BOX:
        mesh = trimesh.creation.box(extents=2 * size)
    elif gtype == mujoco.mjtGeom.mjGEOM_MESH:
        mesh_id = model.geom_dataid[geom_id]
        v0, nv = model.mesh_vertadr[mesh_id], model.mesh_vertnum[mesh_id]
        f0, nf = model.mesh_faceadr[mesh_id], model.mesh_facenum[mesh_id]
        mesh = trimesh.Trimesh(model.mesh_vert[v0 : v0 + nv].copy(), model.mesh_face[f0 : f0 + nf].copy())
    elif gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    elif gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
        mesh = trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=32)
    elif gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
        mesh = trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[16, 16])
    else:
        raise SceneError(f"object geom {geom_id} has an unsupported type {gtype}: use boxes, meshes or primitives")
    transform = np.eye(4)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[geom_id])
    transform[:3, :3] = rot.reshape(3, 3)
    transform[:3, 3] = model.geom_pos[geom_id]
    mesh.apply_transform(transform)
    return mesh


def without_textures(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """``spec`` with no texture (and its materials pointing at none): for a model that is only asked for
    kinematics, collisions and dynamics, never rendered. Generating the shared environment's textures (a
    512 x 3072 gradient skybox, a checker) is most of a scene's compile time (about 14 of 15 ms)."""
    for texture in list(spec.textures):
        spec.delete(texture)
    for material in spec.materials:
        material.textures = [""] * len(material.textures)
    return spec


# ---------------------------------------------------------------------- which geom is whose
# One rule each, for every model built from a scene (the scene as written, the planning models, the replay
# model with bodies removed): they go by name, because an edited model renumbers its bodies.


def robot_root(model: mujoco.MjModel) -> int:
    """Body id of the robot's root, the body carrying joint ``base_x`` (the whole robot hangs from it);
    -1 when the model has no robot (the crust's planning model)."""
    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, ROBOT_ROOT_JOINT)
    return int(model.jnt_bodyid[joint]) if joint >= 0 else -1


def robot_bodies(model: mujoco.MjModel) -> frozenset:
    """Body ids of the robot: the subtree of :func:`robot_root` (bodies are numbered parents first)."""
    root = robot_root(model)
    if root < 0:
        return frozenset()
    bodies = {root}
    for body in range(root + 1, model.nbody):
        if model.body_parentid[body] in bodies:
            bodies.add(body)
    return frozenset(bodies)


def body_geoms(model: mujoco.MjModel, bodies) -> np.ndarray:
    """Ids of the geoms attached to any of ``bodies`` (ids), ascending."""
    return np.flatnonzero(np.isin(model.geom_bodyid, np.fromiter(bodies, dtype=int))).astype(int)


def environment_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the environment's geoms: every geom that belongs neither to the robot nor to body ``object``."""
    others = set(robot_bodies(model))
    obj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
    if obj >= 0:
        others.add(obj)
    return np.flatnonzero(~np.isin(model.geom_bodyid, np.fromiter(others, dtype=int))).astype(int)


@contextlib.contextmanager
def mujoco_warnings():
    """Collect MuJoCo's warnings (instead of its printing them and writing MUJOCO_LOG.TXT into the user's
    folder); the previous handler comes back after."""
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        yield messages
    finally:
        mujoco.set_mju_user_warning(previous)
