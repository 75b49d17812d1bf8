"""MCAP logs that open in Foxglove: official foxglove.* messages, parseable embedded schemas,
complete mjcplan.* schemas, arrows along their forces, the robot's frames and geometry, a clean summary."""

import io
import json
import math
import re
import struct
from pathlib import Path

import jsonschema
import mujoco
import numpy as np
import pytest
from foxglove import messages as fm
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import SummaryOffset
from mcap.stream_reader import StreamReader
from scipy.spatial.transform import Rotation

from mjcplan.files.foxglove_schemas import FOXGLOVE_SCHEMAS
from mjcplan.files.mcapinspect import format_summary, summarise
from mjcplan.files.scene_entities import FORCE_SCALE, MIN_ARROW_FORCE, geom_primitives, x_onto
from mjcplan.files.schemas import SCHEMAS, TOPICS
from mjcplan.files.logfile import LogWriter, read_log
from mjcplan.envs.replaying import replay

ROOT = Path(__file__).resolve().parents[1]
ROBOT_FRAMES = ("base", *(f"link{i}" for i in range(1, 8)), "gripper_base", "left_finger", "right_finger")


@pytest.fixture(scope="module")
def task_log(supported_plan, tmp_path_factory):
    scene, plan = supported_plan
    report = replay(scene, plan, torque_limits="reported", log_path=tmp_path_factory.mktemp("logs") / "task.mcap")
    metadata, messages, schemas = read_log(report.log_path)
    return scene, report, metadata, messages, schemas


def embedded_schemas(path) -> dict:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    return {topic: summary.schemas[c.schema_id] for topic, c in channels.items()}


# --- Foxglove's viewer: the rules of its JSON-schema parser -------------------------------------------------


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


# --- foxglove.* messages against Foxglove's official definitions --------------------------------------------

_PRIMITIVES = {"arrows": fm.ArrowPrimitive, "cubes": fm.CubePrimitive, "spheres": fm.SpherePrimitive,
               "cylinders": fm.CylinderPrimitive, "lines": fm.LinePrimitive, "triangles": fm.TriangleListPrimitive,
               "texts": fm.TextPrimitive, "models": fm.ModelPrimitive}
_FIELD_CLASSES = {"timestamp": fm.Timestamp, "lifetime": fm.Duration, "pose": fm.Pose, "position": fm.Vector3,
                  "orientation": fm.Quaternion, "translation": fm.Vector3, "rotation": fm.Quaternion,
                  "size": fm.Vector3, "scale": fm.Vector3, "color": fm.Color, "colors": fm.Color, "points": fm.Point3,
                  "metadata": fm.KeyValuePair, "entities": fm.SceneEntity, "deletions": fm.SceneEntityDeletion,
                  "transforms": fm.FrameTransform, "joints": fm.JointState, **_PRIMITIVES}
_ROOT_CLASSES = {"foxglove.JointStates": fm.JointStates, "foxglove.FrameTransforms": fm.FrameTransforms,
                 "foxglove.SceneUpdate": fm.SceneUpdate}


def as_sdk(cls, value: dict):
    """``value`` built as foxglove-sdk message objects: their constructors take only the official field
    names, each of its official type (TypeError otherwise)."""
    if cls in (fm.Timestamp, fm.Duration):
        return cls(value["sec"], value["nsec"])
    kwargs = {}
    for field, item in value.items():
        nested = _FIELD_CLASSES.get(field)
        if nested is None or not isinstance(item, (dict, list)):
            kwargs[field] = item
        elif isinstance(item, list):
            kwargs[field] = [as_sdk(nested, x) for x in item]
        else:
            kwargs[field] = as_sdk(nested, item)
    return cls(**kwargs)


def test_foxglove_messages_match_the_official_definitions(task_log):
    _, _, _, messages, schemas = task_log
    for topic, name in TOPICS.items():
        if not name.startswith("foxglove."):
            continue
        validator = jsonschema.Draft202012Validator(FOXGLOVE_SCHEMAS[name])
        assert messages[topic], topic
        for t, message in messages[topic]:
            errors = list(validator.iter_errors(message))
            assert not errors, f"{topic} at {t:.2f} s: {errors[0].message} at {list(errors[0].absolute_path)}"
            assert as_sdk(_ROOT_CLASSES[name], message).encode()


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


def test_no_nan_or_inf_in_the_log(task_log):
    _, report, _, _, _ = task_log
    with open(report.log_path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            json.loads(message.data, parse_constant=lambda c: pytest.fail(f"{channel.topic}: {c} in the log"))


def test_nonfinite_numbers_are_sanitised_and_counted(tmp_path):
    path = tmp_path / "nan.mcap"
    writer = LogWriter(path, {"scene": "test"})
    writer.write("/hand_wrench", 0.0, {"hand_force_norm": float("nan"), "predicted_force_norm": 2.0,
                                       "sensor_force": [np.inf, -np.inf, 1.0]})
    assert writer.nonfinite["/hand_wrench"] == 3
    writer.close({"peak_hand_force": "1.0"})
    metadata, messages, _ = read_log(path)
    message = messages["/hand_wrench"][0][1]
    assert message["hand_force_norm"] == 0.0
    assert message["sensor_force"] == [1.7976931348623157e308, -1.7976931348623157e308, 1.0]
    assert metadata["report.nonfinite_values"] == "3"
    assert "3 NaN or infinite values" in format_summary(summarise(path))


def test_summary_offsets_point_at_non_empty_groups(task_log):
    """Strict checkers flag a summary offset to an empty group (it was the attachment index): every offset
    must cover at least one record, all of the group's opcode."""
    _, report, _, _, _ = task_log
    with open(report.log_path, "rb") as f:
        raw = f.read()
    records = list(StreamReader(io.BytesIO(raw), validate_crcs=True).records)
    offsets = [r for r in records if isinstance(r, SummaryOffset)]
    assert {o.group_opcode for o in offsets} == {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.STATISTICS, Opcode.CHUNK_INDEX,
                                                  Opcode.METADATA_INDEX}
    for offset in offsets:
        assert offset.group_length > 0, f"empty summary group, opcode {offset.group_opcode:#x}"
        group = raw[offset.group_start : offset.group_start + offset.group_length]
        # the records as they lie in the file: opcode (1 byte), length (8 bytes), content
        opcodes, at = [], 0
        while at < len(group):
            opcodes.append(group[at])
            at += 9 + struct.unpack_from("<Q", group, at + 1)[0]
        assert at == len(group) and set(opcodes) == {offset.group_opcode}, f"{offset.group_opcode:#x}: {opcodes}"


# --- Arrows -------------------------------------------------------------------------------------------------


def _arrow_direction(arrow: dict) -> np.ndarray:
    q = arrow["pose"]["orientation"]
    return Rotation.from_quat([q["x"], q["y"], q["z"], q["w"]]).apply([1.0, 0.0, 0.0])


def _angle(a, b) -> float:
    return math.degrees(math.acos(np.clip(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0)))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 1e-3))
def test_x_onto_takes_x_to_the_direction(v):
    direction = np.asarray(v) / np.linalg.norm(v)
    quat = x_onto(direction)
    assert np.linalg.norm(quat) == pytest.approx(1.0)
    rotated = np.zeros(3)
    mujoco.mju_rotVecQuat(rotated, np.array([1.0, 0.0, 0.0]), quat)
    assert np.allclose(rotated, direction, atol=1e-9)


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


def _compose(transforms: list) -> dict:
    """World poses (position, scipy Rotation) of every frame from a FrameTransforms message."""
    world = {"world": (np.zeros(3), Rotation.identity())}
    for tf in transforms:  # parents come first
        p, r = world[tf["parent_frame_id"]]
        q = tf["rotation"]
        world[tf["child_frame_id"]] = (p + r.apply([tf["translation"][k] for k in "xyz"]),
                                       r * Rotation.from_quat([q["x"], q["y"], q["z"], q["w"]]))
    return world


def test_tf_has_every_body_and_matches_the_logged_state(task_log):
    """Rebuild MuJoCo's state from /joint_states and /object_pose: every body's world pose from the /tf
    chain is MuJoCo's, and the TCP frame is the site's."""
    scene, _, _, messages, _ = task_log
    model = scene.model
    data = mujoco.MjData(model)
    bodies = [model.body(b).name for b in range(1, model.nbody)]
    assert set(ROBOT_FRAMES) <= set(bodies)
    for i in (0, len(messages["/tf"]) // 2, -1):
        t, message = messages["/tf"][i]
        children = [tf["child_frame_id"] for tf in message["transforms"]]
        assert sorted(children) == sorted(bodies + ["tcp"])
        world = _compose(message["transforms"])
        data.qpos[:] = scene.start_qpos
        for joint in messages["/joint_states"][i][1]["joints"]:
            data.qpos[model.joint(joint["name"]).qposadr[0]] = joint["position"]
        pose = messages["/object_pose"][i][1]["pose"]
        adr = scene.object.qpos_adr
        data.qpos[adr : adr + 7] = [*(pose["position"][k] for k in "xyz"), *(pose["orientation"][k] for k in "wxyz")]
        mujoco.mj_kinematics(model, data)
        for b, name in enumerate(bodies, start=1):
            position, rot = world[name]
            assert np.allclose(position, data.xpos[b], atol=1e-9), (t, name)
            assert np.allclose(rot.as_matrix(), data.xmat[b].reshape(3, 3), atol=1e-9), (t, name)
        assert np.allclose(world["tcp"][0], data.site_xpos[scene.robot.tcp_site], atol=1e-9)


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


# --- The README's Foxglove section stays true ---------------------------------------------------------------

_PATH_TOKEN = re.compile(r'\.(?P<field>\w+)|\[(?P<index>\d+)\]|\[:\]\{(?P<key>\w+)=="(?P<value>[^"]*)"\}')


def resolve_message_path(messages: dict, path: str):
    """The value a Foxglove message path (``/topic.field[3]``, ``/topic.list[:]{name=="x"}.field``) picks
    from the topic's last message."""
    topic, dot, rest = path.partition(".")
    value = messages[topic][-1][1]
    rest = dot + rest
    at = 0
    while at < len(rest):
        token = _PATH_TOKEN.match(rest, at)
        assert token, f"cannot parse {path!r} at {rest[at:]!r}"
        if token["field"]:
            value = value[token["field"]]
        elif token["index"]:
            value = value[int(token["index"])]
        else:
            matches = [item for item in value if str(item[token["key"]]) == token["value"]]
            assert matches, f"{path}: no item with {token['key']} == {token['value']}"
            value = matches[0]
        at = token.end()
    return value


def test_readme_foxglove_section_names_what_the_log_holds(task_log):
    _, _, _, messages, _ = task_log
    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("## Reading the logs in Foxglove") :]
    section = section[: section.index("\n## ", 1)]
    rows = [line for line in section.splitlines() if line.startswith("| **")]
    assert {row.split("**")[1] for row in rows} >= {"3D", "Plot", "State Transitions", "Raw Messages"}
    last_tf = messages["/tf"][-1][1]["transforms"]
    names = {"world"} | {tf["child_frame_id"] for tf in last_tf} | {e["id"] for e in messages["/scene"][-1][1]["entities"]}
    for row in rows:
        panel, paths, _ = (cell.strip() for cell in row.strip("|").split("|"))
        for path in re.findall(r"`([^`]+)`", paths):
            value = resolve_message_path(messages, path)
            if panel == "**Plot**":
                assert isinstance(value, (int, float)), path
        if panel.startswith("**3D"):
            for name in re.findall(r"`(\w+)`", row.split("|")[3]):
                assert name in names, f"README names {name!r}, not a frame or entity in the log"
        if panel == "**State Transitions**":
            for phase in ("close", "move", "hold", "release", "rest"):
                assert phase in row
