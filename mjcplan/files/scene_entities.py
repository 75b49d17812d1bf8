"""MuJoCo geoms as Foxglove ``SceneEntity`` primitives (boxes, spheres, cylinders, capsules, planes,
meshes as triangle lists) and force arrows, for the log's ``/scene`` channel."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from mjcplan.files.logfile import colour, pose_dict, vec3

# --- The 3D scene: MuJoCo geoms as Foxglove primitives ------------------------------------------------------

PLANE_HALF_EXTENT = 3.0  # m: an infinite MuJoCo plane (size 0) is drawn as a 6 m square
PLANE_THICKNESS = 0.001  # m, drawn below the plane's surface
PLANE_COLOUR = (0.5, 0.5, 0.5, 0.4)  # a plane's look in MuJoCo is its texture; translucent grey here
FORCE_SCALE = 0.01  # m of arrow per N
MIN_ARROW_FORCE = 0.01  # N: smaller forces get no arrow (no meaningful direction)
SUPPORT_COLOUR = (0.1, 0.5, 1.0, 1.0)
HAND_COLOUR = (1.0, 0.3, 0.1, 1.0)
PRIMITIVES = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")
_G = mujoco.mjtGeom


def entity(ts: dict, frame_id: str, entity_id: str, frame_locked: bool, metadata: dict | None = None, **primitives) -> dict:
    """A ``foxglove.SceneEntity`` with every array the schema requires (lifetime 0: until replaced)."""
    unknown = set(primitives) - set(PRIMITIVES)
    if unknown:
        raise ValueError(f"not Foxglove primitives: {sorted(unknown)}")
    return {"timestamp": ts, "frame_id": frame_id, "id": entity_id, "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": frame_locked, "metadata": [{"key": k, "value": str(v)} for k, v in (metadata or {}).items()],
            **{kind: list(primitives.get(kind, ())) for kind in PRIMITIVES}}


def geom_colour(model, g) -> tuple:
    """The geom's rgba, or its material's when the geom's own is MuJoCo's default (as MuJoCo renders it)."""
    rgba = model.geom_rgba[g]
    if model.geom_matid[g] >= 0 and np.allclose(rgba, (0.5, 0.5, 0.5, 1.0)):
        rgba = model.mat_rgba[model.geom_matid[g]]
    return tuple(float(c) for c in rgba)


def geom_primitives(model, g) -> dict:
    """Foxglove primitives of geom ``g`` in its body's frame, as ``{"cubes": [...], ...}``; ``{}`` for a
    type that is not drawn (height field, SDF)."""
    kind, size = _G(int(model.geom_type[g])), model.geom_size[g]  # an enum: numpy ints fail `in (enums)`
    pos, quat = model.geom_pos[g], model.geom_quat[g]
    rgba = colour(geom_colour(model, g))
    pose = pose_dict(pos, quat)
    if kind == _G.mjGEOM_BOX:
        return {"cubes": [{"pose": pose, "size": vec3(2 * size), "color": rgba}]}
    if kind in (_G.mjGEOM_SPHERE, _G.mjGEOM_ELLIPSOID):
        diameters = 2 * (size[[0, 0, 0]] if kind == _G.mjGEOM_SPHERE else size)
        return {"spheres": [{"pose": pose, "size": vec3(diameters), "color": rgba}]}
    if kind in (_G.mjGEOM_CYLINDER, _G.mjGEOM_CAPSULE):
        radius, half = size[0], size[1]
        shapes = {"cylinders": [{"pose": pose, "size": vec3([2 * radius, 2 * radius, 2 * half]), "bottom_scale": 1.0,
                                 "top_scale": 1.0, "color": rgba}]}
        if kind == _G.mjGEOM_CAPSULE:  # Foxglove has no capsule: a cylinder with a sphere at each end
            shapes["spheres"] = [{"pose": pose_dict(pos + _rotate(quat, [0.0, 0.0, side * half]), quat),
                                  "size": vec3([2 * radius] * 3), "color": rgba} for side in (-1.0, 1.0)]
        return shapes
    if kind == _G.mjGEOM_PLANE:
        half_x = size[0] if size[0] > 0 else PLANE_HALF_EXTENT
        half_y = size[1] if size[1] > 0 else PLANE_HALF_EXTENT
        centre = pos + _rotate(quat, [0.0, 0.0, -PLANE_THICKNESS / 2])
        return {"cubes": [{"pose": pose_dict(centre, quat), "size": vec3([2 * half_x, 2 * half_y, PLANE_THICKNESS]),
                           "color": colour(PLANE_COLOUR)}]}
    if kind == _G.mjGEOM_MESH:
        mesh = model.geom_dataid[g]
        v0, nv = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        f0, nf = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        # MuJoCo stores mesh vertices in the geom's frame (it moved geom_pos/geom_quat to the mesh's centre).
        points = [{"x": x, "y": y, "z": z} for x, y, z in model.mesh_vert[v0 : v0 + nv].tolist()]
        return {"triangles": [{"pose": pose, "points": points, "color": rgba, "colors": [],
                               "indices": model.mesh_face[f0 : f0 + nf].ravel().tolist()}]}
    return {}


def _rotate(quat, vector) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vector, dtype=float), quat)
    return out


def x_onto(direction) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation taking +x onto the unit vector ``direction``: the rotation
    whose matrix has the columns ``direction``, a unit vector normal to it and their cross product."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(direction[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    normal = np.cross(helper, direction)
    normal /= np.linalg.norm(normal)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([direction, normal, np.cross(direction, normal)]).ravel())
    return quat


def force_arrow(origin, force, rgba, scale: float = FORCE_SCALE) -> dict | None:
    """A Foxglove arrow from ``origin`` along ``force`` (``scale`` m per N); None below :data:`MIN_ARROW_FORCE`."""
    force = np.asarray(force, dtype=float)
    magnitude = float(np.linalg.norm(force))
    if not MIN_ARROW_FORCE <= magnitude < math.inf:  # also False for NaN
        return None
    return {"pose": pose_dict(origin, x_onto(force / magnitude)), "shaft_length": magnitude * scale,
            "shaft_diameter": 0.01, "head_length": 0.02, "head_diameter": 0.02, "color": colour(rgba)}

