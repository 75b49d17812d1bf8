"""The crust contact model (paper Sec. IV.A, Fig. 3; docs/design.md §3).

M_o is the object model, M_e = M_o grown by the thickness t (the Minkowski sum with a ball of radius t).
For an object pose:

- ``collision`` when M_o overlaps the environment (penetration deeper than ``PENETRATION_TOLERANCE``);
- ``contact``   when M_e overlaps it and M_o does not, i.e. some environment geom lies within t;
- ``free``      otherwise.

The contact set lists every pair point within the crust: a point on the environment's surface, the normal
from the environment into the object, the signed distance and the environment geom. Both kinds of
features appear (object corners near a face, and environment edges near an object face), because the
force QP needs the support points wherever they are.

Two implementations, which the tests cross-check on thousands of poses:

- :class:`CrustModel` (fast path): MuJoCo's own collision pipeline on a planning model (the scene without
  the robot, the object a free body) with the object geoms' ``margin`` set to t: MuJoCo then reports
  exactly the pairs within t, with distance, point and normal (about 10 µs a pose for boxes).
- :class:`FclCrustModel` (reference): python-fcl on the object and environment geometry (boxes as exact
  boxes, meshes as BVH meshes, the floor as a thick slab). It gives one nearest-point contact per pair;
  use it for meshes MuJoCo would convexify.
"""

from __future__ import annotations

import ctypes
import math
import weakref
from dataclasses import dataclass

import fcl
import mujoco
import numpy as np
import trimesh

from mjcplan.bodies import body_geoms, environment_geoms, geom_mesh, robot_root, without_textures
from mjcplan.contact.contacts import ContactSet
from mjcplan.errors import ParameterError, SceneError, check_int, short
from mjcplan.modelcheck import matching_geoms
from mjcplan.outcomes import CrustStatus
from mjcplan.poses import UNIT_QUAT_TOLERANCE, as_pose, rotation
from mjcplan.scene import Scene, require_scene

FREE, CONTACT, COLLISION = CrustStatus.FREE, CrustStatus.CONTACT, CrustStatus.COLLISION
# Penetration shallower than this still counts as touching: poses resting exactly on a surface (the
# scenes' start and goal) come out of floating point a few nanometres inside it.
PENETRATION_TOLERANCE = 1e-4
# MuJoCo sizes its collision bounding volumes from the margins at compile time (mujoco 4.0: a margin raised
# at run time above the compiled one is ignored by box-box). The planning model is therefore compiled with
# this margin on the object geoms and each query lowers it to the thickness asked for.
COMPILED_MARGIN = 0.1


@dataclass(frozen=True, eq=False)
class CrustState:
    """Classification of one object pose for one thickness."""

    status: CrustStatus  # equal to "free" | "contact" | "collision"
    contacts: ContactSet
    thickness: float
    min_distance: float  # smallest signed object-environment distance found (inf if none within t)

    @property
    def in_contact(self) -> bool:
        return self.status == CONTACT


def check_thickness(thickness) -> float:
    try:
        value = float(thickness)
    except (TypeError, ValueError):
        raise ParameterError(f"crust thickness must be a finite number >= 0 m, got {short(thickness)}") from None
    if not math.isfinite(value) or value < 0:
        raise ParameterError(f"crust thickness must be a finite number >= 0 m, got {short(thickness)}")
    return value


def _checked_pose(pose) -> np.ndarray:
    """:func:`~mjcplan.poses.as_pose`, with a fast path for what callers pass most (a float (7,) array):
    the same checks in plain floats, a few µs instead of numpy's per-call overhead; anything else, and
    any pose that fails, goes through ``as_pose`` for its message."""
    if type(pose) is np.ndarray and pose.dtype == np.float64 and pose.shape == (7,):
        x, y, z, qw, qx, qy, qz = pose.tolist()
        norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if math.isfinite(x + y + z + norm) and abs(norm - 1.0) <= UNIT_QUAT_TOLERANCE:
            return pose
    return as_pose(pose)


def _status(min_distance: float, thickness: float) -> CrustStatus:
    if min_distance < -PENETRATION_TOLERANCE:
        return COLLISION
    if min_distance <= thickness:
        return CONTACT
    return FREE


def planning_spec(scene: Scene) -> mujoco.MjSpec:
    """The scene without the robot: environment + free object (an MjSpec edit, no XML strings)."""
    spec = mujoco.MjSpec.from_file(str(scene.path))
    root = mujoco.mj_id2name(scene.model, mujoco.mjtObj.mjOBJ_BODY, robot_root(scene.model))
    spec.delete(spec.body(root))
    for key in list(spec.keys):
        spec.delete(key)
    return spec


class CrustModel:
    """MuJoCo fast path: see the module docstring."""

    def __init__(self, scene: Scene, max_thickness: float = COMPILED_MARGIN):
        self.scene = scene
        self.max_thickness = max_thickness
        spec = without_textures(planning_spec(scene))  # never rendered
        for geom in spec.body("object").geoms:
            geom.margin = max_thickness
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        body = self.model.body("object").id
        self.object_geoms = body_geoms(self.model, [body])
        self.qpos_adr = int(self.model.jnt_qposadr[self.model.body_jntadr[body]])
        # Map planning-model geom ids back to the scene's (names are unique; unnamed geoms keep order).
        scene_env = list(scene.environment_geom_ids)
        planning_env = environment_geoms(self.model)  # no robot here: every geom but the object's
        if not matching_geoms(self.model, planning_env, scene.model, scene_env):  # by id: named or not
            raise SceneError(f"{scene.path}: its environment differs from the scene loaded: load the scene again")
        self.env_geom_to_scene = np.full(self.model.ngeom, -1, dtype=int)
        self.env_geom_to_scene[planning_env] = scene_env
        self.is_object_geom = np.zeros(self.model.ngeom, dtype=bool)
        self.is_object_geom[self.object_geoms] = True
        self.model.geom_gap[:] = 0.0
        self._thickness = None
        # Per geom pair (geom1, geom2) of a MuJoCo contact: the sign that turns its normal (from geom1 to
        # geom2) into ours (from the environment into the object), and the environment geom's scene id.
        ngeom = self.model.ngeom
        object_first = np.repeat(self.is_object_geom[:, None], ngeom, axis=1)
        self._pair_sign = np.where(object_first, -1.0, 1.0).reshape(-1, 1)
        to_scene = self.env_geom_to_scene
        self._pair_env = np.where(object_first, to_scene[None, :], to_scene[:, None]).ravel()
        self._ngeom = ngeom
        # Views into MjData, which never moves its buffers: the object's qpos, its geoms' margins (a body's
        # geoms are consecutive), and MuJoCo's contacts (made at the first contacts found).
        self._object_qpos = self.data.qpos[self.qpos_adr : self.qpos_adr + 7]
        first = int(self.model.body_geomadr[body])
        self._margins = self.model.geom_margin[first : first + int(self.model.body_geomnum[body])]
        assert np.array_equal(np.arange(first, first + len(self._margins)), self.object_geoms)
        self._contacts = None

    def classify(self, pose, thickness: float) -> CrustState:
        """Checked entry point: validates the pose and the thickness."""
        thickness = check_thickness(thickness)
        if thickness > self.max_thickness:
            raise ParameterError(
                f"crust thickness {thickness} m exceeds this model's {self.max_thickness} m: "
                "build CrustModel(scene, max_thickness=...) larger"
            )
        return self.classify_unchecked(_checked_pose(pose), thickness)

    def classify_unchecked(self, pose: np.ndarray, thickness: float) -> CrustState:
        """Hot path for the planner: ``pose`` and ``thickness`` are trusted. MuJoCo finds the contacts (a few
        µs); turning them into ours is a handful of whole-array operations, each about 1 µs of numpy's
        per-call cost whatever the number of contacts, so there are as few as the arithmetic allows."""
        model, data = self.model, self.data
        if thickness != self._thickness:
            self._margins[:] = thickness
            self._thickness = thickness
        self._object_qpos[:] = pose
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        n = data.ncon
        if n == 0:
            return CrustState(FREE, _NO_CONTACTS, thickness, np.inf)
        con = self._contacts or self._contact_views()
        dist = con.dist[:n].copy()
        pair = con.geom1[:n] * self._ngeom + con.geom2[:n]
        normal = con.normal[:n] * self._pair_sign.take(pair, axis=0)  # now from the environment into the object
        # MuJoCo's contact point is midway between the surfaces; move it onto the environment's surface.
        points = normal * (0.5 * dist)[:, None]
        np.subtract(con.pos[:n], points, out=points)
        contacts = ContactSet(points, normal, dist, self._pair_env.take(pair))
        distances = dist.tolist()
        min_distance = math.nan if math.isnan(sum(distances)) else min(distances)  # numpy's min, in floats
        return CrustState(_status(min_distance, thickness), contacts, thickness, min_distance)

    def _contact_views(self) -> "_ContactViews":
        self._contacts = _ContactViews(self.data)
        return self._contacts


_NO_CONTACTS = ContactSet.empty()  # shared by every free pose: empty arrays hold nothing to change


class _ContactViews:
    """numpy views of the fields of MuJoCo's contact array the crust reads (distance, point, normal, geom
    pair), for as many contacts as the arena holds, made once.

    Each ``data.contact.<field>`` makes a new strided view in the bindings (0.3-1 µs; five a query).
    MuJoCo keeps the contacts at the start of its arena (``mj_clearEfc`` sets ``d->contact = d->arena``
    before each collision pass; google-deepmind/mujoco, src/engine/engine_memory.h) and MjData allocates
    the arena once, so views of it stay valid for the MjData's life. The layout (stride, offsets) is the
    bindings' own, read from their views of the first contacts and checked against them."""

    def __init__(self, data: mujoco.MjData):
        fields = {name: getattr(data.contact, name) for name in ("dist", "pos", "frame", "geom")}
        address = {name: array.__array_interface__["data"][0] for name, array in fields.items()}
        base, stride = address["dist"], fields["dist"].strides[0]
        capacity = data.narena // stride
        self._memory = (ctypes.c_char * (capacity * stride)).from_address(base)  # kept: the views' buffer

        def view(name, dtype, offset=0, width=None):
            shape, strides = ((capacity,), (stride,)) if width is None else ((capacity, width), (stride, 8))
            return np.ndarray(shape, dtype, buffer=self._memory, offset=address[name] - base + offset, strides=strides)

        self.dist, self.pos = view("dist", np.float64), view("pos", np.float64, width=3)
        self.normal = view("frame", np.float64, width=3)  # the frame's first row
        self.geom1, self.geom2 = view("geom", np.int32), view("geom", np.int32, offset=4)
        assert self.matches(data), "MuJoCo's contact layout is not the bindings' views"

    def matches(self, data: mujoco.MjData) -> bool:
        """Do the views show what the bindings show for the current contacts?"""
        n, con = data.ncon, data.contact
        return (np.array_equal(self.dist[:n], con.dist) and np.array_equal(self.pos[:n], con.pos)
                and np.array_equal(self.normal[:n], con.frame[:, :3]) and np.array_equal(self.geom1[:n], con.geom1)
                and np.array_equal(self.geom2[:n], con.geom2))


class FclCrustModel:
    """python-fcl reference: see the module docstring."""

    def __init__(self, scene: Scene):
        self.scene = scene
        model = scene.model
        self.env = []
        for g in scene.environment_geom_ids:
            geometry, transform = self._fcl_geometry(model, int(g), world=True)
            self.env.append((int(g), fcl.CollisionObject(geometry, transform)))
        self.object_parts = [self._fcl_geometry(model, int(g), world=False) for g in scene.object.geom_ids]
        self.object = [fcl.CollisionObject(geometry, fcl.Transform()) for geometry, _ in self.object_parts]

    @staticmethod
    def _fcl_geometry(model: mujoco.MjModel, geom: int, world: bool):
        gtype = model.geom_type[geom]
        size = model.geom_size[geom]
        if world:
            data = mujoco.MjData(model)
            mujoco.mj_kinematics(model, data)
            pos, mat = data.geom_xpos[geom].copy(), data.geom_xmat[geom].reshape(3, 3).copy()
        else:
            mat = np.zeros(9)
            mujoco.mju_quat2Mat(mat, model.geom_quat[geom])
            pos, mat = model.geom_pos[geom].copy(), mat.reshape(3, 3)
        if gtype == mujoco.mjtGeom.mjGEOM_PLANE:
            # fcl's Halfspace crashes in distance queries (python-fcl 0.7): a 100 m x 100 m x 10 m slab
            # under the plane is the same thing for any object near the scene.
            centre = pos - 5.0 * mat[:, 2]
            return fcl.Box(100.0, 100.0, 10.0), fcl.Transform(mat, centre)
        if gtype == mujoco.mjtGeom.mjGEOM_BOX:
            return fcl.Box(*(2 * size)), fcl.Transform(mat, pos)
        if gtype == mujoco.mjtGeom.mjGEOM_MESH:
            mesh_id = model.geom_dataid[geom]
            v0, nv = model.mesh_vertadr[mesh_id], model.mesh_vertnum[mesh_id]
            f0, nf = model.mesh_faceadr[mesh_id], model.mesh_facenum[mesh_id]
            bvh = fcl.BVHModel()
            bvh.beginModel(nv, nf)
            bvh.addSubModel(model.mesh_vert[v0 : v0 + nv].astype(float), model.mesh_face[f0 : f0 + nf].astype(int))
            bvh.endModel()
            return bvh, fcl.Transform(mat, pos)
        if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
            return fcl.Sphere(size[0]), fcl.Transform(mat, pos)
        if gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
            return fcl.Cylinder(size[0], 2 * size[1]), fcl.Transform(mat, pos)
        if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
            return fcl.Capsule(size[0], 2 * size[1]), fcl.Transform(mat, pos)
        raise ParameterError(f"geom {geom} has a type FCL is not set up for ({gtype})")

    def classify(self, pose, thickness: float) -> CrustState:
        pose = as_pose(pose)
        thickness = check_thickness(thickness)
        rot = rotation(pose)
        for (_, local), obj in zip(self.object_parts, self.object):
            # world <- object <- geom
            obj.setTransform(fcl.Transform(rot.as_matrix() @ local.getRotation(), rot.apply(local.getTranslation()) + pose[:3]))
        min_distance = np.inf
        points, normals, distances, geoms = [], [], [], []
        for obj in self.object:
            for geom, env in self.env:
                request = fcl.CollisionRequest(num_max_contacts=8, enable_contact=True)
                result = fcl.CollisionResult()
                if fcl.collide(obj, env, request, result):
                    depth = max(c.penetration_depth for c in result.contacts) if result.contacts else 0.0
                    for c in result.contacts:
                        # fcl's normal points from the first object (ours) to the second (environment).
                        points.append(c.pos)
                        normals.append(-np.asarray(c.normal))
                        distances.append(-c.penetration_depth)
                        geoms.append(geom)
                    min_distance = min(min_distance, -depth)
                    continue
                dreq = fcl.DistanceRequest(enable_nearest_points=True)
                dres = fcl.DistanceResult()
                dist = fcl.distance(obj, env, dreq, dres)
                if dist <= thickness:
                    p_obj, p_env = np.asarray(dres.nearest_points[0]), np.asarray(dres.nearest_points[1])
                    gap = p_obj - p_env
                    norm = np.linalg.norm(gap)
                    points.append(p_env)
                    normals.append(gap / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0]))
                    distances.append(dist)
                    geoms.append(geom)
                min_distance = min(min_distance, dist)
        contacts = ContactSet.from_points(points, normals, distances, geoms) if points else ContactSet.empty()
        return CrustState(_status(min_distance, thickness), contacts, thickness, float(min_distance))


_MODELS: "weakref.WeakKeyDictionary[Scene, CrustModel]" = weakref.WeakKeyDictionary()


def crust_model(scene: Scene) -> CrustModel:
    """The scene's MuJoCo crust model, built once and cached."""
    model = _MODELS.get(scene)
    if model is None:
        model = _MODELS[scene] = CrustModel(scene)
    return model


def classify(scene: Scene, pose, thickness: float = 0.01) -> CrustState:
    """Classify an object pose as free, contact or collision for a crust ``thickness`` (m)."""
    return crust_model(require_scene(scene, "classify()")).classify(pose, thickness)


def expanded_mesh(scene: Scene, thickness: float, pose=None, sphere_subdivisions: int = 1) -> trimesh.Trimesh:
    """M_e as a mesh: each (convex) object geom grown by ``thickness`` (Minkowski sum with an
    icosphere), in the object frame, or in the world frame when ``pose`` is given. ``.export("me.stl")``."""
    require_scene(scene, "expanded_mesh()")
    thickness = check_thickness(thickness)
    if thickness > COMPILED_MARGIN or not 0 <= check_int(sphere_subdivisions, "sphere_subdivisions", 0) <= 5:
        raise ParameterError(f"expanded_mesh takes a thickness up to {COMPILED_MARGIN} m and 0-5 sphere subdivisions "
                             f"(each quadruples the faces), got {thickness} m and {sphere_subdivisions}")
    sphere = trimesh.creation.icosphere(subdivisions=sphere_subdivisions, radius=max(thickness, 1e-9)).vertices
    parts = []
    for geom in scene.object.geom_ids:
        vertices = geom_mesh(scene.model, int(geom)).vertices
        grown = (vertices[:, None, :] + sphere[None, :, :]).reshape(-1, 3)
        parts.append(trimesh.convex.convex_hull(grown))
    mesh = trimesh.util.concatenate(parts)
    if pose is not None:
        pose = as_pose(pose)
        transform = np.eye(4)
        transform[:3, :3] = rotation(pose).as_matrix()
        transform[:3, 3] = pose[:3]
        mesh.apply_transform(transform)
    return mesh
