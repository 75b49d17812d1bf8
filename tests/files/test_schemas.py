"""The log's channel schemas: every embedded schema parses as Foxglove's viewer parses it (a broken one
drops the whole topic there), the foxglove.* ones are Foxglove's official schemas, and every mjcplan.*
schema requires and describes its fields (with units); a real replay's messages validate against them."""

import json
import re

import jsonschema
import pytest
from mcap.reader import make_reader

from mjcplan.files.foxglove_schemas import FOXGLOVE_SCHEMAS
from mjcplan.files.schemas import SCHEMAS, TOPICS


# --- Foxglove's viewer: the rules of its JSON-schema parser -------------------------------------------------


def embedded_schemas(path) -> dict:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    return {topic: summary.schemas[c.schema_id] for topic, c in channels.items()}


def parse_like_foxglove(schema: dict, type_name: str) -> dict:
    """The datatypes Foxglove's viewer derives from a channel's JSON schema, with the rules of its
    ``parseJsonSchema`` (foxglove/studio, packages/mcap-support/src/parseJsonSchema.ts): an object must say
    ``"type": "object"`` and list ``properties``; a field has one type of boolean, string (plain or base64),
    number, integer, object, array, or a ``oneOf`` of numeric constants; an array needs ``items`` whose type
    is one of those (no arrays of arrays). Anything else throws there, and the whole topic is dropped."""
    datatypes = {}

    def add(node: dict, name: str) -> None:
        if node.get("type") != "object":
            raise ValueError(f'{name}: expected "type": "object", got {node.get("type")!r}')
        if not isinstance(node.get("properties"), dict):
            raise ValueError(f"{name}: an object schema without properties")
        fields = []
        for field, sub in node["properties"].items():
            path = f"{name}.{field}"
            if isinstance(sub.get("oneOf"), list):
                if not all(isinstance(alt.get("const"), (int, float)) for alt in sub["oneOf"]):
                    raise ValueError(f"{path}: oneOf alternatives must have number values")
                fields.append((field, "uint32"))
                continue
            kind = sub.get("type")
            if kind in ("boolean", "number", "integer"):
                fields.append((field, kind))
            elif kind == "string":
                if sub.get("contentEncoding") not in (None, "base64"):
                    raise ValueError(f"{path}: unsupported contentEncoding")
                fields.append((field, "string"))
            elif kind == "object":
                add(sub, path)
                fields.append((field, path))
            elif kind == "array":
                if not isinstance(sub.get("items"), dict):
                    raise ValueError(f"{path}: an array without items")
                item = sub["items"].get("type")
                if item == "object":
                    add(sub["items"], path)
                elif item == "string" and sub["items"].get("contentEncoding") is not None:
                    raise ValueError(f"{path}: unsupported contentEncoding for array items")
                elif item not in ("boolean", "string", "number", "integer"):
                    raise ValueError(f"{path}: unsupported array item type {item!r}")
                fields.append((field, f"{item}[]"))
            else:
                raise ValueError(f"{path}: unsupported type {kind!r}")
        datatypes[name] = fields

    add(schema, type_name)
    return datatypes


def test_the_parser_rejects_what_foxglove_rejects():
    """A broken /scene schema (``deletions`` without ``items``) and other unsupported forms."""
    with pytest.raises(ValueError, match="without items"):
        parse_like_foxglove({"type": "object", "properties": {"deletions": {"type": "array"}}}, "foxglove.SceneUpdate")
    with pytest.raises(ValueError, match="unsupported type"):
        parse_like_foxglove({"type": "object", "properties": {"x": {"type": ["number", "null"]}}}, "t")
    with pytest.raises(ValueError, match="without properties"):
        parse_like_foxglove({"type": "object", "properties": {"x": {"type": "object"}}}, "t")
    parse_like_foxglove(FOXGLOVE_SCHEMAS["foxglove.SceneUpdate"], "foxglove.SceneUpdate")


def test_every_embedded_schema_parses_and_foxglove_ones_are_official(task_log):
    _, report, _, _, _ = task_log
    embedded = embedded_schemas(report.log_path)
    assert set(embedded) == set(TOPICS)
    for topic, schema in embedded.items():
        assert schema.name == TOPICS[topic] and schema.encoding == "jsonschema"
        document = json.loads(schema.data)
        datatypes = parse_like_foxglove(document, schema.name)
        assert datatypes[schema.name], topic
        if schema.name.startswith("foxglove."):
            assert document == FOXGLOVE_SCHEMAS[schema.name], f"{topic}: not Foxglove's official schema"
        jsonschema.Draft202012Validator.check_schema(document)


def test_mjcplan_messages_validate_and_their_schemas_require_fields(task_log):
    _, report, _, messages, _ = task_log
    embedded = embedded_schemas(report.log_path)
    for topic, name in TOPICS.items():
        if not name.startswith("mjcplan."):
            continue
        validator = jsonschema.Draft202012Validator(json.loads(embedded[topic].data))
        assert not validator.is_valid({}), f"{name} accepts {{}}"
        for t, message in messages[topic]:
            errors = list(validator.iter_errors(message))
            assert not errors, f"{topic} at {t:.2f} s: {errors[0].message} at {list(errors[0].absolute_path)}"
    for name, schema in SCHEMAS.items():
        if name.startswith("mjcplan."):
            _assert_described(schema, name)


def _assert_described(node: dict, path: str) -> None:
    """Every field of an mjcplan schema is required and described; every number says its unit."""
    assert node["required"] == list(node["properties"]) and node["additionalProperties"] is False, path
    for field, sub in node["properties"].items():
        where = f"{path}.{field}"
        if field in "xyzw":  # vector components: their parent says what and in which unit
            continue
        assert sub.get("description"), where
        if sub["type"] == "number" or (sub["type"] == "array" and sub["items"]["type"] == "number"):
            assert re.search(r"\b(N m|N|m|rad|s|1)\b", sub["description"]), where
        if sub["type"] == "object" and field != "timestamp":
            _assert_described(sub, where)
        if sub["type"] == "array" and sub["items"]["type"] == "object":
            _assert_described(sub["items"], where + "[]")
