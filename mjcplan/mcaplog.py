"""MCAP logs of a replay (GUIDE §4): JSON messages, each channel with a JSON schema, Foxglove's schema
names where one fits so Foxglove's panels show them without set-up.

| topic | schema | content |
|---|---|---|
| ``/joint_states`` | ``foxglove.JointStates`` | name, position, velocity, effort of every robot joint |
| ``/joint_torques`` | ``mjcplan.JointTorques`` | arm actuator torques, their limits, their ratios |
| ``/hand_wrench`` | ``mjcplan.HandWrench`` | flange F/T sensor (world frame), the hand force on the object, the planner's prediction |
| ``/object_pose`` | ``mjcplan.ObjectPose`` | object pose, the planned pose, the tracking error |
| ``/contacts`` | ``mjcplan.Contacts`` | every environment-object contact: point, normal, force on the object |
| ``/tf`` | ``foxglove.FrameTransforms`` | world -> base, world -> object, world -> tcp |
| ``/scene`` | ``foxglove.SceneUpdate`` | the object and the tables as cubes, contact forces and the hand force as arrows (a fifth of the rate) |

Plan metadata (scene, seed, thickness mode, sampler, grasp, variant, versions) goes in a metadata record
``mjcplan``. :class:`LogWriter` writes to ``<name>.partial`` and renames on :meth:`LogWriter.close`, so an
interrupted run never leaves a file that looks whole; used as a context manager, an exception removes
the partial file.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from mcap.reader import make_reader
from mcap.writer import Writer

from .errors import MjcplanError
from .poses import rotation_angle

_TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
_NUMBERS = {"type": "array", "items": {"type": "number"}}

SCHEMAS = {
    "foxglove.JointStates": {
        "type": "object",
        "properties": {"timestamp": _TIME, "joints": {"type": "array", "items": {"type": "object", "properties": {
            "name": {"type": "string"}, "position": {"type": "number"}, "velocity": {"type": "number"},
            "effort": {"type": "number"}}}}},
    },
    "mjcplan.JointTorques": {
        "type": "object",
        "properties": {"timestamp": _TIME, "names": {"type": "array", "items": {"type": "string"}},
                       "torque": _NUMBERS, "limit": _NUMBERS, "ratio": _NUMBERS, "predicted": _NUMBERS},
    },
    "mjcplan.HandWrench": {
        "type": "object",
        "properties": {"timestamp": _TIME, "sensor_force": _VEC3, "sensor_torque": _VEC3, "hand_force": _VEC3,
                       "hand_force_norm": {"type": "number"}, "predicted_force": _VEC3,
                       "predicted_force_norm": {"type": "number"}, "payload_force": {"type": "number"}},
    },
    "mjcplan.ObjectPose": {
        "type": "object",
        "properties": {"timestamp": _TIME, "pose": _POSE, "planned": _POSE, "position_error": {"type": "number"},
                       "rotation_error": {"type": "number"}, "path_index": {"type": "integer"}},
    },
    "mjcplan.Contacts": {
        "type": "object",
        "properties": {"timestamp": _TIME, "contacts": {"type": "array", "items": {"type": "object", "properties": {
            "geom": {"type": "string"}, "point": _VEC3, "normal": _VEC3, "force": _VEC3}}},
            "total_force": _VEC3},
    },
    "foxglove.FrameTransforms": {
        "type": "object",
        "properties": {"transforms": {"type": "array", "items": {"type": "object", "properties": {
            "timestamp": _TIME, "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"},
            "translation": _VEC3, "rotation": _QUAT}}}},
    },
    "foxglove.SceneUpdate": {
        "type": "object",
        "properties": {
            "deletions": {"type": "array"},
            "entities": {"type": "array", "items": {"type": "object", "properties": {
                "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"},
                "lifetime": _TIME, "frame_locked": {"type": "boolean"},
                "cubes": {"type": "array", "items": {"type": "object", "properties": {
                    "pose": _POSE, "size": _VEC3, "color": _COLOR}}},
                "arrows": {"type": "array", "items": {"type": "object", "properties": {
                    "pose": _POSE, "shaft_length": {"type": "number"}, "shaft_diameter": {"type": "number"},
                    "head_length": {"type": "number"}, "head_diameter": {"type": "number"}, "color": _COLOR}}},
            }}},
        },
    },
}

TOPICS = {
    "/joint_states": "foxglove.JointStates",
    "/joint_torques": "mjcplan.JointTorques",
    "/hand_wrench": "mjcplan.HandWrench",
    "/object_pose": "mjcplan.ObjectPose",
    "/contacts": "mjcplan.Contacts",
    "/tf": "foxglove.FrameTransforms",
    "/scene": "foxglove.SceneUpdate",
}


def stamp(seconds: float) -> dict:
    ns = int(round(seconds * 1e9))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def vec3(v) -> dict:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def quat_wxyz(q) -> dict:
    return {"x": float(q[1]), "y": float(q[2]), "z": float(q[3]), "w": float(q[0])}


class LogWriter:
    """Write an MCAP log under a temporary name; :meth:`close` renames it into place."""

    def __init__(self, path, metadata: dict):
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + ".partial")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.partial, "wb")
        except OSError as err:
            raise MjcplanError(f"cannot write the log {self.path}: {err.strerror}: choose a writable folder") from None
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="mjcplan")
        self._channels = {}
        for topic, schema_name in TOPICS.items():
            schema_id = self._writer.register_schema(name=schema_name, encoding="jsonschema",
                                                     data=json.dumps(SCHEMAS[schema_name]).encode())
            self._channels[topic] = self._writer.register_channel(topic=topic, message_encoding="json", schema_id=schema_id)
        self._writer.add_metadata("mjcplan", {k: str(v) for k, v in metadata.items()})
        self.counts = {topic: 0 for topic in TOPICS}

    def write(self, topic: str, seconds: float, message: dict) -> None:
        ns = int(round(seconds * 1e9))
        self._writer.add_message(self._channels[topic], log_time=ns, publish_time=ns, data=json.dumps(message).encode())
        self.counts[topic] += 1

    def close(self, summary: dict | None = None) -> Path:
        """Finish the file (adding a ``mjcplan.report`` metadata record from ``summary``) and rename it."""
        if summary:
            self._writer.add_metadata("mjcplan.report", {k: str(v) for k, v in summary.items()})
        self._writer.finish()
        self._file.close()
        os.replace(self.partial, self.path)
        return self.path

    def abort(self) -> None:
        try:
            self._file.close()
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
    in_hand_slip: float  # m, TCP offset in the object frame from the planned grasp
    in_hand_rotation: float  # rad


def json_list(values) -> str:
    return "[" + ", ".join(f"{float(v):.4f}" for v in values) + "]"


SCENE_EVERY = 5  # log samples between /scene updates


class ReplayLogger:
    """Turns replay samples into the channels of the module docstring, written through :class:`LogWriter`."""

    def __init__(self, path, metadata: dict, model, scene):
        self.model = model
        robot = scene.robot
        obj_body = model.body("object").id
        self.obj_geoms = [int(g) for g in range(model.ngeom) if model.geom_bodyid[g] == obj_body]
        robot_bodies = set(robot.body_ids)
        self.env_geom_names = {}
        for g in range(model.ngeom):
            if model.geom_bodyid[g] != obj_body and model.geom_bodyid[g] not in robot_bodies:
                self.env_geom_names[g] = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
        self.tcp = robot.tcp_site
        self.writer = LogWriter(path, metadata)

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
        joints = []
        for j in range(model.njnt):
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                continue
            qa, va = model.jnt_qposadr[j], model.jnt_dofadr[j]
            joints.append({"name": model.joint(j).name, "position": float(data.qpos[qa]), "velocity": float(data.qvel[va]),
                           "effort": float(data.qfrc_actuator[va])})
        writer.write("/joint_states", t, {"timestamp": ts, "joints": joints})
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
                                          "pose": {"position": vec3(obj_pose[:3]), "orientation": quat_wxyz(obj_pose[3:])},
                                          "planned": {"position": vec3(planned[:3]), "orientation": quat_wxyz(planned[3:])},
                                          "position_error": float(np.linalg.norm(obj_pose[:3] - planned[:3])),
                                          "rotation_error": rotation_angle(obj_pose, planned),
                                          "path_index": int(sample.path_index),
                                          "in_hand_slip": float(sample.in_hand_slip),
                                          "in_hand_rotation": float(sample.in_hand_rotation)})
        contacts, arrows = [], []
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
            contacts.append({"geom": self.env_geom_names[env], "point": vec3(c.pos), "normal": vec3(normal), "force": vec3(force)})
            arrows.append(_arrow(c.pos, force, (0.1, 0.5, 1.0, 1.0)))
        writer.write("/contacts", t, {"timestamp": ts, "contacts": contacts, "total_force": vec3(total)})
        tcp_pos = data.site_xpos[self.tcp].copy()
        arrows.append(_arrow(tcp_pos, sample.hand_force, (1.0, 0.3, 0.1, 1.0)))
        tcp_quat = np.zeros(4)
        mujoco.mju_mat2Quat(tcp_quat, data.site_xmat[self.tcp])
        base = model.body("base").id
        writer.write("/tf", t, {"transforms": [
            {"timestamp": ts, "parent_frame_id": "world", "child_frame_id": "base", "translation": vec3(data.xpos[base]),
             "rotation": quat_wxyz(data.xquat[base])},
            {"timestamp": ts, "parent_frame_id": "world", "child_frame_id": "object", "translation": vec3(obj_pose[:3]),
             "rotation": quat_wxyz(obj_pose[3:])},
            {"timestamp": ts, "parent_frame_id": "world", "child_frame_id": "tcp", "translation": vec3(tcp_pos),
             "rotation": quat_wxyz(tcp_quat)},
        ]})
        if (writer.counts["/tf"] - 1) % SCENE_EVERY:
            return  # the 3D scene at a fifth of the log rate: Foxglove keeps the entities in between
        cubes = []
        static = [g for g in self.env_geom_names if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX] if writer.counts["/scene"] == 0 else []
        for g in list(self.obj_geoms) + static:
            if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
                continue
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, data.geom_xmat[g])
            colour = model.geom_rgba[g]
            cubes.append({"pose": {"position": vec3(data.geom_xpos[g]), "orientation": quat_wxyz(q)},
                          "size": vec3(2 * model.geom_size[g]),
                          "color": {"r": float(colour[0]), "g": float(colour[1]), "b": float(colour[2]), "a": float(colour[3])}})
        # Entities replace those of the same id; lifetime 0 keeps them: the environment is sent once.
        entities = [{"timestamp": ts, "frame_id": "world", "id": "object", "lifetime": {"sec": 0, "nsec": 0},
                     "frame_locked": False, "cubes": cubes[: len(self.obj_geoms)], "arrows": arrows}]
        if static:
            entities.append({"timestamp": ts, "frame_id": "world", "id": "environment", "lifetime": {"sec": 0, "nsec": 0},
                             "frame_locked": False, "cubes": cubes[len(self.obj_geoms):], "arrows": []})
        writer.write("/scene", t, {"deletions": [], "entities": entities})


def _arrow(origin, force, colour, scale=0.01):
    """A Foxglove arrow from ``origin`` along ``force`` (1 cm per N)."""
    length = float(np.linalg.norm(force))
    direction = force / length if length > 1e-9 else np.array([1.0, 0.0, 0.0])
    # Foxglove arrows point along their pose's +x: rotate x onto the direction.
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, direction)  # z onto direction ...
    turn = np.array([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0])  # ... after x onto z (+90 deg about y)
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, quat, turn)
    return {"pose": {"position": vec3(origin), "orientation": quat_wxyz(out)}, "shaft_length": max(length * scale, 1e-3),
            "shaft_diameter": 0.01, "head_length": 0.02, "head_diameter": 0.02,
            "color": {"r": colour[0], "g": colour[1], "b": colour[2], "a": colour[3]}}
