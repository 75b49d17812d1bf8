"""Foxglove's official schemas, embedded verbatim: valid JSON Schemas that accept a real message and
refuse a wrong one."""

import jsonschema
import pytest

from mjcplan.files.foxglove_schemas import FOXGLOVE_SCHEMAS

STAMP = {"sec": 1, "nsec": 5}
TRANSFORM = {"timestamp": STAMP, "parent_frame_id": "world", "child_frame_id": "object",
             "translation": {"x": 0.0, "y": 1.2, "z": 0.77}, "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def test_the_three_channels_schemas_are_there_and_are_json_schemas():
    assert set(FOXGLOVE_SCHEMAS) == {"foxglove.FrameTransforms", "foxglove.JointStates", "foxglove.SceneUpdate"}
    for name, schema in FOXGLOVE_SCHEMAS.items():
        assert schema["title"] == name
        jsonschema.validators.validator_for(schema).check_schema(schema)


@pytest.mark.parametrize("name, good, bad", [
    ("foxglove.FrameTransforms", {"transforms": [TRANSFORM]},
     {"transforms": [{**TRANSFORM, "rotation": {"x": 0, "y": 0, "z": 0}}]}),  # no w
    ("foxglove.JointStates", {"timestamp": STAMP, "joints": [{"name": "joint1", "position": 0.3, "effort": 1.5}]},
     {"timestamp": {"sec": 1, "nsec": 2_000_000_000}, "joints": []}),  # nsec out of range
    ("foxglove.SceneUpdate", {"deletions": [], "entities": []}, {"entities": []}),  # deletions required
])
def test_a_real_message_validates_and_a_broken_one_does_not(name, good, bad):
    schema = FOXGLOVE_SCHEMAS[name]
    jsonschema.validate(good, schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)
