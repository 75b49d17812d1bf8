"""The loader's checks of the compiled model: radians, one free body, finite numbers, the object's scale,
geoms matched by id (tests/cli/test_robustness.py tries the same through load_scene and the CLI)."""

import mujoco
import numpy as np
import pytest
from conftest import GOOD_OBJECT, SCENES, write_scene

import mjcplan
from mjcplan.bodies import mujoco_warnings
from mjcplan.keyframes import written_spec
from mjcplan.modelcheck import (
    check_angle_values,
    check_angles,
    check_finite,
    check_object_scale,
    check_one_free_body,
    check_options,
    check_robot_numbers,
    matching_geoms,
)


def _model(path):
    with mujoco_warnings():  # (a NaN's warning would write MUJOCO_LOG.TXT into the working folder)
        return mujoco.MjModel.from_xml_path(str(path))


def test_a_built_in_scene_passes_every_check():
    path = SCENES / "tatami_flip.xml"
    model = _model(path)
    check_angles(written_spec(path), path)
    check_one_free_body(model, path)
    check_finite(model, path)
    scene = mjcplan.load_scene(path)
    check_object_scale(scene.object.mesh.extents, scene.robot.tcp_reach, scene.robot.base_range, path)


def test_degrees_anywhere_are_refused(tmp_path):
    path = write_scene(tmp_path, GOOD_OBJECT)
    text = path.read_text()
    ahead = tmp_path / "ahead.xml"
    ahead.write_text(text.replace("<mujoco>", '<mujoco><compiler angle="degree"/>', 1))
    with pytest.raises(mjcplan.SceneError, match="angles must be radians: ahead.xml sets .* 30 rad"):
        check_angles(written_spec(ahead), ahead)  # compiled in radians, the robot's compiler coming last
    after = tmp_path / "after.xml"
    after.write_text(text.replace("<worldbody>", '<compiler angle="degree"/><worldbody>', 1))
    assert written_spec(after).compiler.degree
    with pytest.raises(mjcplan.SceneError, match="robot's angles .* read as degrees"):
        check_angles(written_spec(after), after)
    check_angles(written_spec(path), path)


@pytest.mark.parametrize("body, kind", [
    ('<body name="other" pos="1 1 0.5"><freejoint/><geom type="box" size="0.1 0.1 0.1" mass="1"/></body>', "free joint"),
    ('<body name="door" pos="1 1 0.5"><joint type="slide"/><geom type="box" size="0.1 0.1 0.1" mass="1"/></body>', "slide joint"),
    ('<body name="hand" mocap="true" pos="1 1 0.5"><geom type="box" size="0.1 0.1 0.1"/></body>', "mocap body"),
])
def test_a_second_moving_body_is_refused(tmp_path, body, kind):
    model = _model(write_scene(tmp_path, GOOD_OBJECT + body, keys=False))
    with pytest.raises(mjcplan.SceneError, match=f"has a {kind}|is a {kind}"):
        check_one_free_body(model, tmp_path / "bad.xml")
    check_one_free_body(_model(write_scene(tmp_path, GOOD_OBJECT, keys=False)), tmp_path / "bad.xml")


def test_a_nan_is_named_by_its_element(tmp_path):
    body = GOOD_OBJECT + '<geom name="post" type="box" size="0.1 0.1 0.1" pos="1 nan 0"/>'
    model = _model(write_scene(tmp_path, body, keys=False))
    with pytest.raises(mjcplan.SceneError, match="into geom_pos of geom 'post'"):
        check_finite(model, tmp_path / "bad.xml")
    model.geom_pos[:] = 0.0
    model.body_mass[1] = np.inf
    with pytest.raises(mjcplan.SceneError, match="into body_mass of body"):
        check_finite(model, tmp_path / "bad.xml")


def test_the_object_must_fit_the_robots_workspace(tmp_path):
    reach, slide = 0.944, np.array([-1.6, 1.6])  # the workspace spans 3.2 + 2 * 0.944 = 5.088 m
    check_object_scale(np.array([5.08, 0.1, 0.1]), reach, slide, tmp_path / "s.xml")
    with pytest.raises(mjcplan.SceneError, match="5.1 m across.*millimetres"):
        check_object_scale(np.array([0.1, 5.1, 0.1]), reach, slide, tmp_path / "s.xml")


def test_geoms_match_by_id_named_or_not(tmp_path):
    base = GOOD_OBJECT + '<geom type="box" size="0.1 0.1 0.1" pos="1 1 0"/><geom name="b" type="sphere" size="0.1" pos="2 1 0"/>'
    a = _model(write_scene(tmp_path, base, keys=False, name="a.xml"))
    b = _model(write_scene(tmp_path, base.replace('size="0.1" pos="2', 'size="0.2" pos="2'), keys=False, name="b.xml"))
    ids = [1, 2]  # after the floor, before the robot's and the object's (world geoms come first)
    assert matching_geoms(a, ids, a, ids)
    assert not matching_geoms(a, ids, b, ids)  # the sphere's size differs
    assert not matching_geoms(a, ids, a, ids[::-1])
    assert not matching_geoms(a, ids, a, ids[:1])


@pytest.mark.parametrize("option, match", [('<option gravity="0 0 -1.62"/>', "gravity> is 0 0 -1.62"),
                                           ('<option gravity="0.5 0 -9.81"/>', "straight down"),
                                           ('<option><flag contact="disable"/></option>', "flag contact"),
                                           ('<option><flag constraint="disable"/></option>', "flag constraint")])
def test_options_the_planner_does_not_model_are_refused(tmp_path, option, match):
    path = write_scene(tmp_path, GOOD_OBJECT, keys=False)
    path.write_text(path.read_text().replace("<worldbody>", option + "<worldbody>", 1))
    with pytest.raises(mjcplan.SceneError, match=match):
        check_options(_model(path), path, 9.80665)
    check_options(_model(write_scene(tmp_path, GOOD_OBJECT, keys=False)), path, 9.80665)  # MuJoCo's 9.81: within 1 %


def test_robot_numbers_must_be_positive(tmp_path):
    good = {"payload": 3.5, "compliance_range_x": 0.0, "tcp_reach": 0.944}
    check_robot_numbers(good, tmp_path / "s.xml")
    for name, value in (("payload", 0.0), ("tcp_reach", -1.0), ("compliance_range_x", -0.01), ("payload", float("nan"))):
        with pytest.raises(mjcplan.SceneError, match=f"'{name}'"):
            check_robot_numbers({**good, name: value}, tmp_path / "s.xml")


@pytest.mark.parametrize("body, match", [
    ('<body name="post" pos="1 1 0" euler="0 0 30"><geom type="box" size="0.1 0.1 0.1"/></body>', "body 'post' has euler \"0 0 30\""),
    ('<geom name="g" type="box" size="0.1 0.1 0.1" pos="1 1 0" axisangle="0 0 1 -90"/>', "geom 'g' has axisangle"),
    ('<frame euler="7 0 0"><geom type="box" size="0.1 0.1 0.1" pos="1 1 0"/></frame>', "an unnamed frame"),
])
def test_an_angle_of_more_than_a_full_turn_is_refused(tmp_path, body, match):
    path = write_scene(tmp_path, GOOD_OBJECT + body, keys=False)
    with pytest.raises(mjcplan.SceneError, match=f"angles must be radians: {match}"):
        check_angle_values(written_spec(path), _model(path), path)
    fine = write_scene(tmp_path, GOOD_OBJECT + body.replace("30", "0.5").replace("-90", "-1.5").replace("7 0", "6.28 0"),
                       keys=False, name="fine.xml")
    check_angle_values(written_spec(fine), _model(fine), fine)


def test_an_object_compensated_for_gravity_is_refused(tmp_path):
    model = _model(write_scene(tmp_path, GOOD_OBJECT.replace('<body name="object"', '<body name="object" gravcomp="1"'),
                               keys=False))
    with pytest.raises(mjcplan.SceneError, match="gravcomp"):
        check_one_free_body(model, tmp_path / "bad.xml")
