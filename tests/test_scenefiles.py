"""The files a scene is made of (includes, nested ones, assets) and the <compiler angle> each sets."""

import trimesh
from conftest import ROBOT_XML, SCENES

from mjcplan.scenefiles import compiler_angles, scene_files


def test_a_built_in_scene_lists_itself_first_then_every_include():
    files = [p.resolve() for p in scene_files(SCENES / "cabinet_upright.xml")]
    common = SCENES.parent / "common"
    assert files[0] == (SCENES / "cabinet_upright.xml").resolve()
    assert set(files) == {files[0], ROBOT_XML.resolve(), *(common / n for n in ("environment.xml", "work_table.xml", "cabinet.xml"))}
    assert len(files) == len(set(files))


def test_nested_includes_and_assets_are_found_where_mujoco_looks(tmp_path):
    (tmp_path / "parts" / "meshes").mkdir(parents=True)
    trimesh.creation.box().export(tmp_path / "parts" / "meshes" / "box.stl")
    trimesh.creation.box().export(tmp_path / "beside.stl")
    (tmp_path / "parts" / "inner.xml").write_text('<mujoco><asset><mesh name="b" file="beside.stl"/></asset></mujoco>')
    (tmp_path / "parts" / "outer.xml").write_text('<mujoco><include file="inner.xml"/>'  # beside the including file
                                                  '<asset><mesh name="a" file="box.stl"/></asset></mujoco>')
    (tmp_path / "scene.xml").write_text('<mujoco><compiler meshdir="parts/meshes" angle="radian"/>'
                                        '<include file="parts/outer.xml"/><include file="parts/outer.xml"/>'
                                        '<include file="gone.xml"/></mujoco>')
    files = scene_files(tmp_path / "scene.xml")
    assert [p.relative_to(tmp_path).as_posix() for p in files] == [
        "scene.xml", "parts/outer.xml", "parts/inner.xml", "beside.stl", "parts/meshes/box.stl"]


def test_compiler_angles_in_reading_order(tmp_path):
    (tmp_path / "part.xml").write_text('<mujoco><compiler angle="degree"/></mujoco>')
    (tmp_path / "scene.xml").write_text(f'<mujoco><compiler angle="degree"/><include file="{ROBOT_XML}"/>'
                                        '<include file="part.xml"/><compiler autolimits="true"/></mujoco>')
    assert [(p.name, value) for p, value in compiler_angles(tmp_path / "scene.xml")] == [
        ("scene.xml", "degree"), ("mobile_xarm7.xml", "radian"), ("part.xml", "degree")]


def test_a_file_that_does_not_parse_is_skipped(tmp_path):
    (tmp_path / "scene.xml").write_text("<mujoco><include file='broken.xml'/></mujoco>")
    (tmp_path / "broken.xml").write_text("<mujoco><unclosed></mujoco>")
    assert [p.name for p in scene_files(tmp_path / "scene.xml")] == ["scene.xml", "broken.xml"]
    assert compiler_angles(tmp_path / "scene.xml") == []
