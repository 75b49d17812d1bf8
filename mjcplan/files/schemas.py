"""The log's channels and their schemas: the ``mjcplan.*`` JSON schemas (complete: every property
typed, required, no other keys; units in the descriptions), Foxglove's own schemas for ``foxglove.*``,
and the topic of each channel (docs/design.md §10)."""

from __future__ import annotations

from mjcplan.files.foxglove_schemas import FOXGLOVE_SCHEMAS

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

