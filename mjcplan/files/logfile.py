"""An MCAP file written whole or not at all (a temporary name, renamed when complete), JSON messages on
schema'd channels, and its reader; the small converters to Foxglove's message shapes."""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import IndexType, Writer

from mjcplan.errors import MjcplanError, OutputError
from mjcplan.files.schemas import SCHEMAS, TOPICS

# No attachment index: the writer would record an empty attachment-index group in the summary offsets.
INDEX_TYPES = IndexType.CHUNK | IndexType.MESSAGE | IndexType.METADATA

# One encoder for every message (json.dumps with options builds one a call); the messages are trees of
# dicts, lists and numbers made here, never cyclic, so the cycle check is skipped.
_ENCODER = json.JSONEncoder(allow_nan=False, separators=(",", ":"), check_circular=False)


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
            return _ENCODER.encode(message)
        except ValueError:  # a NaN or an infinity somewhere
            counter = [0]
            text = _ENCODER.encode(finite(message, counter))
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
                try:
                    data = json.loads(message.data)
                except ValueError:  # not JSON (nor UTF-8): another program's encoding
                    raise MjcplanError(f"'{path}' is not an mjcplan log: its {channel.topic} messages are not JSON "
                                       f"({channel.message_encoding or 'no'} encoding)") from None
                messages.setdefault(channel.topic, []).append((message.log_time / 1e9, data))
                schemas[channel.topic] = schema.name if schema else ""
    except MjcplanError:
        raise
    except Exception as err:  # the mcap reader raises several types for damaged files
        raise MjcplanError(f"'{path}' is truncated or damaged MCAP: {type(err).__name__}: {err}".splitlines()[0]) from None
    return metadata, messages, schemas

