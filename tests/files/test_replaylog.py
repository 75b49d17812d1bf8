"""The replay's MCAP log as Foxglove reads it (a real replay of the supported task, conftest's task_log):
official foxglove.* messages, the robot's frames on /tf as MuJoCo has them, and the README's Foxglove section
naming what the log holds. The schemas, numbers and 3D entities are tests/files/test_schemas.py's,
test_logfile.py's and test_scene_entities.py's."""

import re

import jsonschema
import mujoco
import numpy as np
from foxglove import messages as fm
from scipy.spatial.transform import Rotation

from conftest import ROBOT_FRAMES, ROOT
from mjcplan.files.foxglove_schemas import FOXGLOVE_SCHEMAS
from mjcplan.files.schemas import TOPICS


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
