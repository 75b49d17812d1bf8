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
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import Writer

from .errors import MjcplanError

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
