"""MCAP logs of a replay (GUIDE §4): JSON messages, every channel with a complete JSON schema. The
``foxglove.*`` channels carry Foxglove's official schemas (:mod:`mjcplan.foxglove_schemas`, verbatim), so
Foxglove's panels show them without set-up.

| topic | schema | content |
|---|---|---|
| ``/joint_states`` | ``foxglove.JointStates`` | name, position, velocity, effort of every robot joint |
| ``/joint_torques`` | ``mjcplan.JointTorques`` | arm actuator torques, their limits, their ratios |
| ``/hand_wrench`` | ``mjcplan.HandWrench`` | flange F/T sensor (world frame), the hand force on the object, the planner's prediction |
| ``/object_pose`` | ``mjcplan.ObjectPose`` | replay phase, object pose, the planned pose, the tracking error |
| ``/contacts`` | ``mjcplan.Contacts`` | every environment-object contact: point, normal, force on the object |
| ``/tf`` | ``foxglove.FrameTransforms`` | every body (MJCF names) from its parent body, ``world`` the root; ``tcp`` from ``gripper_base`` |
| ``/scene`` | ``foxglove.SceneUpdate`` | every collision geom, frame-locked to its body; support forces at the contacts and the hand force at the TCP as arrows (a fifth of the rate) |

**3D scene.** Geometry is static in its body's frame, so each body with collision geoms is one entity
whose ``frame_id`` is the body's name and which follows ``/tf``; every ``/scene`` message carries all of
them again (a seek shows the whole scene at the next message) plus the two arrow entities. Boxes are
cubes, spheres and ellipsoids spheres, cylinders cylinders, capsules a cylinder and two spheres, meshes
triangle lists, planes a thin square; height fields and SDFs are not drawn. An arrow starts at its point
and points along its force (the pose's +x, as Foxglove draws arrows), 1 cm per N.

**Numbers.** No NaN or infinity is written: :meth:`LogWriter.write` writes a NaN as 0 and ±inf as the
largest finite float with its sign, counts them per topic (:attr:`LogWriter.nonfinite`) and records the
total as ``nonfinite_values`` in the ``mjcplan.report`` metadata. The summary carries no empty index
group (no attachment index: the logs have no attachments), which strict MCAP checkers flag.

Plan metadata (scene, seed, thickness mode, sampler, grasp, variant, versions) goes in a metadata record
``mjcplan``. :class:`LogWriter` writes to a temporary name unique to the writer beside the log
(:func:`mjcplan.atomic.temp_path`) and renames on :meth:`LogWriter.close`, so an interrupted run never
leaves a file that looks whole, and two writers of one log never share a file; used as a context manager,
an exception removes the partial file.
"""

from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from mcap.reader import make_reader
from mcap.writer import IndexType, Writer

from mjcplan.errors import MjcplanError, OutputError
from mjcplan.files.foxglove_schemas import FOXGLOVE_SCHEMAS
from mjcplan.poses import rotation_angle
from mjcplan.scene import OBJECT_BODY, body_geoms, environment_geoms, robot_bodies

PHASES = ("close", "move", "hold", "release", "rest")

# The mjcplan.* schemas: every object lists its properties, types, `required`, and no other keys; units in
# the descriptions. Only constructs Foxglove's JSON-schema parser supports (one type per field, `items` on
# every array, `properties` on every object).
_TIME = {"type": "object", "title": "time", "description": "log time of the sample, s since the replay's start",
         "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
         "required": ["sec", "nsec"], "additionalProperties": False}


def _object(description: str, properties: dict) -> dict:
    return {"type": "object", "description": description, "properties": properties, "required": list(properties),
            "additionalProperties": False}


def _number(description: str, **bounds) -> dict:
    return {"type": "number", "description": description, **bounds}


def _vec3(description: str) -> dict:
    return _object(description, {k: {"type": "number"} for k in "xyz"})


def _pose(description: str) -> dict:
    return _object(description, {"position": _vec3("position, m, world frame"),
                                 "orientation": _object("orientation, unit quaternion", {k: {"type": "number"} for k in "xyzw"})})


def _arm(description: str) -> dict:
    return {"type": "array", "description": description + ", joint1..joint7", "items": {"type": "number"}, "minItems": 7, "maxItems": 7}


MJCPLAN_SCHEMAS = {
    "mjcplan.JointTorques": _object("Arm joint torques against their limits", {
        "timestamp": _TIME,
        "names": {"type": "array", "description": "arm joint names", "items": {"type": "string"}, "minItems": 7, "maxItems": 7},
        "torque": _arm("arm actuator torques, N m"),
        "limit": _arm("joint torque limits, N m"),
        "ratio": _arm("|torque| / limit, 1"),
        "predicted": _arm("the motion stage's torques g(q) + J(q)^T w, N m"),
    }),
    "mjcplan.HandWrench": _object("What the hand carries", {
        "timestamp": _TIME,
        "sensor_force": _vec3("flange F/T sensor force on the gripper subtree, N, world frame"),
        "sensor_torque": _vec3("flange F/T sensor torque, N m, world frame"),
        "hand_force": _vec3("the hand's force on the object (sensor force minus the gripper's weight), N, world frame"),
        "hand_force_norm": _number("|hand_force|, N", minimum=0),
        "predicted_force": _vec3("the planner's hand force, N, world frame"),
        "predicted_force_norm": _number("|predicted_force|, N", minimum=0),
        "payload_force": _number("the arm's payload times g, N", minimum=0),
        "grasp_force": _vec3("force the fingers apply to the object at the TCP, N, gripper frame"),
        "grasp_torque": _vec3("torque the fingers apply to the object about the TCP, N m, gripper frame"),
    }),
    "mjcplan.ObjectPose": _object("The object against its planned path", {
        "timestamp": _TIME,
        "phase": {"type": "string", "description": "replay phase", "enum": list(PHASES)},
        "pose": _pose("object pose, world frame"),
        "planned": _pose("the planned object pose at this time, world frame"),
        "position_error": _number("|position - planned position|, m", minimum=0),
        "rotation_error": _number("angle between orientation and planned orientation, rad", minimum=0),
        "path_index": {"type": "integer", "description": "index of the current object path step", "minimum": 0},
        "in_hand_slip": _number("TCP move in the object frame since the pads took hold (during close: from the planned grasp), m", minimum=0),
        "in_hand_rotation": _number("hand rotation relative to the object from the planned grasp, rad", minimum=0),
    }),
    "mjcplan.Contacts": _object("Environment-object contacts", {
        "timestamp": _TIME,
        "contacts": {"type": "array", "description": "one per MuJoCo contact between an environment geom and the object",
                     "items": _object("a contact", {
                         "geom": {"type": "string", "description": "the environment geom's name"},
                         "point": _vec3("contact point, m, world frame"),
                         "normal": _vec3("contact normal, unit, from the environment into the object, world frame"),
                         "force": _vec3("the environment's force on the object, N, world frame")})},
        "total_force": _vec3("sum of the contact forces, N, world frame"),
    }),
}
SCHEMAS = {**FOXGLOVE_SCHEMAS, **MJCPLAN_SCHEMAS}

TOPICS = {
    "/joint_states": "foxglove.JointStates",
    "/joint_torques": "mjcplan.JointTorques",
    "/hand_wrench": "mjcplan.HandWrench",
    "/object_pose": "mjcplan.ObjectPose",
    "/contacts": "mjcplan.Contacts",
    "/tf": "foxglove.FrameTransforms",
    "/scene": "foxglove.SceneUpdate",
}
# No attachment index: the writer would record an empty attachment-index group in the summary offsets.
INDEX_TYPES = IndexType.CHUNK | IndexType.MESSAGE | IndexType.METADATA


def stamp(seconds: float) -> dict:
    ns = int(round(seconds * 1e9))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def vec3(v) -> dict:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def quat_wxyz(q) -> dict:
    return {"x": float(q[1]), "y": float(q[2]), "z": float(q[3]), "w": float(q[0])}


def pose_dict(pos, quat) -> dict:
    """A Foxglove ``Pose`` from a position and a MuJoCo (w, x, y, z) quaternion."""
    return {"position": vec3(pos), "orientation": quat_wxyz(quat)}


def colour(rgba) -> dict:
    return {"r": float(rgba[0]), "g": float(rgba[1]), "b": float(rgba[2]), "a": float(rgba[3])}


def finite(value, counter: list):
    """``value`` with every NaN replaced by 0 and ±inf by ±the largest float; ``counter[0]`` counts them."""
    if isinstance(value, float):
        if math.isfinite(value):
            return value
        counter[0] += 1
        return 0.0 if math.isnan(value) else math.copysign(sys.float_info.max, value)
    if isinstance(value, dict):
        return {k: finite(v, counter) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v, counter) for v in value]
    return value


class LogWriter:
    """Write an MCAP log under a temporary name; :meth:`close` renames it into place."""

    def __init__(self, path, metadata: dict):
        from mjcplan.atomic import check_output, remove_stale_temps, temp_path

        self.path = check_output(Path(path), "log")
        self.partial = temp_path(self.path)  # unique: two writers of one log never share it
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            remove_stale_temps(self.path)
            self._file = open(self.partial, "wb")
        except OSError as err:
            raise MjcplanError(f"cannot write the log {self.path}: {err.strerror}: choose a writable folder") from None
        self._writer = Writer(self._file, index_types=INDEX_TYPES)
        self._writer.start(profile="", library="mjcplan")
        self._channels = {}
        for topic, schema_name in TOPICS.items():
            schema_id = self._writer.register_schema(name=schema_name, encoding="jsonschema",
                                                     data=json.dumps(SCHEMAS[schema_name], separators=(",", ":")).encode())
            self._channels[topic] = self._writer.register_channel(topic=topic, message_encoding="json", schema_id=schema_id)
        self._writer.add_metadata("mjcplan", {k: str(v) for k, v in metadata.items()})
        self.counts = {topic: 0 for topic in TOPICS}
        self.nonfinite = {topic: 0 for topic in TOPICS}

    def dumps(self, topic: str, message) -> str:
        """``message`` as JSON text, non-finite numbers replaced and counted under ``topic`` (see the module docstring)."""
        try:
            return json.dumps(message, allow_nan=False, separators=(",", ":"))
        except ValueError:  # a NaN or an infinity somewhere
            counter = [0]
            text = json.dumps(finite(message, counter), allow_nan=False, separators=(",", ":"))
            self.nonfinite[topic] += counter[0]
            return text

    def write(self, topic: str, seconds: float, message: dict) -> None:
        self.write_json(topic, seconds, self.dumps(topic, message))

    def write_json(self, topic: str, seconds: float, text: str) -> None:
        """Write a message already serialised by :meth:`dumps` (or assembled from such pieces)."""
        ns = int(round(seconds * 1e9))
        try:
            self._writer.add_message(self._channels[topic], log_time=ns, publish_time=ns, data=text.encode())
        except OSError as err:  # a full disk: say which file, in one line (the caller's abort removes it)
            raise OutputError(f"cannot write the log {self.path}: {err.strerror or err}: free some space or choose "
                              "another folder") from None
        self.counts[topic] += 1

    def close(self, summary: dict | None = None) -> Path:
        """Finish the file (adding a ``mjcplan.report`` metadata record from ``summary``) and rename it."""
        report = dict(summary or {})
        try:
            if report or any(self.nonfinite.values()):
                report["nonfinite_values"] = sum(self.nonfinite.values())
                self._writer.add_metadata("mjcplan.report", {k: str(v) for k, v in report.items()})
            self._writer.finish()
            self._file.close()
            os.replace(self.partial, self.path)
        except OSError as err:  # a full disk at the end: no partial file left, one line
            self.abort()
            raise OutputError(f"cannot write the log {self.path}: {err.strerror or err}: free some space or choose "
                              "another folder") from None
        except BaseException:  # Ctrl-C: no partial file left either
            self.abort()
            raise
        return self.path

    def abort(self) -> None:
        try:
            self._file.close()
        except OSError:
            pass  # flushing what is left fails on a full disk: the file goes anyway
        finally:
            self.partial.unlink(missing_ok=True)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False


def read_log(path):
    """(metadata dict, {topic: [(log_time_s, message dict), ...]}, {topic: schema name}) of an MCAP log.

    Raises :class:`MjcplanError` with one line when the file is missing, truncated or not MCAP."""
    path = Path(path)
    if not path.is_file():
        raise MjcplanError(f"log '{path}' not found")
    try:
        with open(path, "rb") as f:
            if f.read(8) != b"\x89MCAP0\r\n":
                raise MjcplanError(f"'{path}' is not an MCAP file (no MCAP magic bytes)")
            f.seek(0)
            reader = make_reader(f)
            metadata = {}
            for record in reader.iter_metadata():
                prefix = "" if record.name == "mjcplan" else record.name.split(".")[-1] + "."
                metadata.update({prefix + k: v for k, v in record.metadata.items()})
            messages: dict = {}
            schemas = {}
            for schema, channel, message in reader.iter_messages():
                messages.setdefault(channel.topic, []).append((message.log_time / 1e9, json.loads(message.data)))
                schemas[channel.topic] = schema.name if schema else ""
    except MjcplanError:
        raise
    except Exception as err:  # the mcap reader raises several types for damaged files
        raise MjcplanError(f"'{path}' is truncated or damaged MCAP: {type(err).__name__}: {err}".splitlines()[0]) from None
    return metadata, messages, schemas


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


def _arrow(origin, force, rgba, scale: float = FORCE_SCALE) -> dict | None:
    """A Foxglove arrow from ``origin`` along ``force`` (``scale`` m per N); None below :data:`MIN_ARROW_FORCE`."""
    force = np.asarray(force, dtype=float)
    magnitude = float(np.linalg.norm(force))
    if not MIN_ARROW_FORCE <= magnitude < math.inf:  # also False for NaN
        return None
    return {"pose": pose_dict(origin, x_onto(force / magnitude)), "shaft_length": magnitude * scale,
            "shaft_diameter": 0.01, "head_length": 0.02, "head_diameter": 0.02, "color": colour(rgba)}


# --- The replay's channels --------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ReplaySample:
    """What the replay measured at one log instant (world frame unless named otherwise)."""

    time: float  # s
    phase: str  # close | move | hold | release | rest
    torque: np.ndarray  # (7,) arm actuator torques, N m
    torque_limits: np.ndarray  # (7,) N m
    predicted_torque: np.ndarray  # (7,) the motion stage's τ = g + Jᵀ w, N m
    sensor_force: np.ndarray  # (3,) flange F/T force, world frame, N
    sensor_torque: np.ndarray  # (3,) flange F/T torque, world frame, N m
    hand_force: np.ndarray  # (3,) the hand's force on the object, N
    predicted_force: np.ndarray  # (3,) the planner's hand force, N
    payload_force: float  # N
    object_pose: np.ndarray  # (7,)
    planned_pose: np.ndarray  # (7,)
    path_index: int
    grasp_wrench: np.ndarray  # (6,) force, torque the fingers apply to the object at the TCP, gripper frame
    in_hand_slip: float  # m, TCP move in the object frame since the pads took hold (close: from the planned grasp)
    in_hand_rotation: float  # rad


def json_list(values) -> str:
    return "[" + ", ".join(f"{float(v):.4f}" for v in values) + "]"


SCENE_EVERY = 5  # log samples between /scene updates


class ReplayLogger:
    """Turns replay samples into the channels of the module docstring, written through :class:`LogWriter`."""

    def __init__(self, path, metadata: dict, model, scene):
        self.model = model
        robot = scene.robot
        obj_body = model.body(OBJECT_BODY).id
        self.obj_geoms = [int(g) for g in body_geoms(model, [obj_body])]
        robot_parts = robot_bodies(model)
        self.env_geom_names = {int(g): mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
                               for g in environment_geoms(model)}
        self.tcp = robot.tcp_site
        self.joints = [(model.joint(j).name, int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])) for j in range(model.njnt)
                       if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE]
        # /tf: every body from its parent (body ids are ordered parents first), the TCP from its body.
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in range(model.nbody)]
        self.bodies = np.arange(1, model.nbody)
        self.parents = model.body_parentid[1:].copy()
        self.frame_pairs = [(names[p], names[b]) for b, p in zip(self.bodies, self.parents)]
        self.tcp_frame = (names[model.site_bodyid[self.tcp]], "tcp", vec3(model.site_pos[self.tcp]), quat_wxyz(model.site_quat[self.tcp]))
        # /scene: one entity per body with collision geoms, in the body's frame. Static: serialised once,
        # without its timestamp, which each /scene message puts in front.
        bodies = []
        for b in range(model.nbody):
            geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b and (model.geom_contype[g] or model.geom_conaffinity[g])]
            shapes: dict = {}
            for g in geoms:
                for kind, items in geom_primitives(model, g).items():
                    shapes.setdefault(kind, []).extend(items)
            if shapes:
                part = "robot" if b in robot_parts else "object" if b == obj_body else "environment"
                geom_names = ", ".join(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}" for g in geoms)
                body_entity = entity(None, names[b], names[b], True, {"part": part, "geoms": geom_names}, **shapes)
                del body_entity["timestamp"]
                bodies.append(body_entity)
        self.writer = LogWriter(path, metadata)
        self.geometry = [self.writer.dumps("/scene", body_entity)[1:] for body_entity in bodies]  # '"frame_id":...}'
        self._quats = np.zeros((len(self.bodies), 4))
        self.samples = 0

    @property
    def counts(self) -> dict:
        return self.writer.counts

    def close(self, summary: dict | None = None) -> Path:
        return self.writer.close(summary)

    def abort(self) -> None:
        self.writer.abort()

    def log(self, data, sample: ReplaySample) -> None:
        model, writer, t = self.model, self.writer, sample.time
        ts = stamp(t)
        qpos, qvel, effort = data.qpos.tolist(), data.qvel.tolist(), data.qfrc_actuator.tolist()
        writer.write("/joint_states", t, {"timestamp": ts, "joints": [
            {"name": name, "position": qpos[qa], "velocity": qvel[va], "effort": effort[va]} for name, qa, va in self.joints]})
        limits = np.asarray(sample.torque_limits)
        writer.write("/joint_torques", t, {"timestamp": ts, "names": [f"joint{i}" for i in range(1, 8)],
                                            "torque": np.asarray(sample.torque).tolist(), "limit": limits.tolist(),
                                            "ratio": (np.abs(sample.torque) / limits).tolist(),
                                            "predicted": np.asarray(sample.predicted_torque).tolist()})
        writer.write("/hand_wrench", t, {"timestamp": ts, "sensor_force": vec3(sample.sensor_force),
                                          "sensor_torque": vec3(sample.sensor_torque), "hand_force": vec3(sample.hand_force),
                                          "hand_force_norm": float(np.linalg.norm(sample.hand_force)),
                                          "predicted_force": vec3(sample.predicted_force),
                                          "predicted_force_norm": float(np.linalg.norm(sample.predicted_force)),
                                          "payload_force": float(sample.payload_force),
                                          "grasp_force": vec3(sample.grasp_wrench[:3]),
                                          "grasp_torque": vec3(sample.grasp_wrench[3:])})
        obj_pose, planned = sample.object_pose, sample.planned_pose
        writer.write("/object_pose", t, {"timestamp": ts, "phase": sample.phase,
                                          "pose": pose_dict(obj_pose[:3], obj_pose[3:]),
                                          "planned": pose_dict(planned[:3], planned[3:]),
                                          "position_error": float(np.linalg.norm(obj_pose[:3] - planned[:3])),
                                          "rotation_error": rotation_angle(obj_pose, planned),
                                          "path_index": int(sample.path_index),
                                          "in_hand_slip": float(sample.in_hand_slip),
                                          "in_hand_rotation": float(sample.in_hand_rotation)})
        contacts, points, forces = [], [], []
        total = np.zeros(3)
        wrench = np.zeros(6)
        obj_geoms = set(self.obj_geoms)
        for i in range(data.ncon):
            c = data.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if g1 in obj_geoms and g2 in self.env_geom_names:
                env, sign = g2, -1.0
            elif g2 in obj_geoms and g1 in self.env_geom_names:
                env, sign = g1, 1.0
            else:
                continue
            mujoco.mj_contactForce(model, data, i, wrench)
            frame = c.frame.reshape(3, 3)
            force = sign * (frame.T @ wrench[:3])  # environment on object
            normal = sign * frame[0]
            total += force
            points.append(c.pos.copy())
            forces.append(force)
            contacts.append({"geom": self.env_geom_names[env], "point": vec3(c.pos), "normal": vec3(normal), "force": vec3(force)})
        writer.write("/contacts", t, {"timestamp": ts, "contacts": contacts, "total_force": vec3(total)})
        writer.write("/tf", t, {"transforms": self.transforms(data, ts)})
        self.samples += 1
        if (self.samples - 1) % SCENE_EVERY:
            return  # the 3D scene at a fifth of the log rate: the geometry follows /tf in between
        support = [a for a in (_arrow(p, f, SUPPORT_COLOUR) for p, f in zip(points, forces)) if a is not None]
        hand = _arrow(data.site_xpos[self.tcp], sample.hand_force, HAND_COLOUR)
        arrows = writer.dumps("/scene", [
            entity(ts, "world", "support_forces", False, {"scale": f"{FORCE_SCALE} m/N"}, arrows=support),
            entity(ts, "world", "hand_force", False, {"scale": f"{FORCE_SCALE} m/N"}, arrows=[hand] if hand else [])])
        head = '{"timestamp":' + json.dumps(ts, separators=(",", ":")) + ","
        entities = [head + geometry for geometry in self.geometry] + [arrows[1:-1]]
        writer.write_json("/scene", t, '{"deletions":[],"entities":[' + ",".join(entities) + "]}")

    def transforms(self, data, ts: dict) -> list:
        """``foxglove.FrameTransform`` dicts: every body in its parent's frame, then the TCP in its body's."""
        parent_rot = data.xmat[self.parents].reshape(-1, 3, 3)
        translation = np.einsum("nji,nj->ni", parent_rot, data.xpos[self.bodies] - data.xpos[self.parents]).tolist()
        relative = np.einsum("nji,njk->nik", parent_rot, data.xmat[self.bodies].reshape(-1, 3, 3)).reshape(-1, 9)
        for quat, matrix in zip(self._quats, relative):
            mujoco.mju_mat2Quat(quat, matrix)
        frames = [{"timestamp": ts, "parent_frame_id": parent, "child_frame_id": child,
                   "translation": {"x": p[0], "y": p[1], "z": p[2]}, "rotation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]}}
                  for (parent, child), p, q in zip(self.frame_pairs, translation, self._quats.tolist())]
        parent, child, translation, rotation = self.tcp_frame
        frames.append({"timestamp": ts, "parent_frame_id": parent, "child_frame_id": child, "translation": translation,
                       "rotation": rotation})
        return frames
