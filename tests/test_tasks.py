"""Built-in tasks found by name from any directory; a user's file as given; one-line errors otherwise."""

from pathlib import Path

import pytest

from conftest import EXAMPLE_SCENES, MORE_EXAMPLE_SCENES, SCENE_NAMES
from mjcplan.errors import SceneError
from mjcplan.tasks import ROBOT_FILE, builtin_scenes, mjcf_dir, scene_path
from mjcplan.scene import shared_scene

NAMES = sorted(SCENE_NAMES + EXAMPLE_SCENES + MORE_EXAMPLE_SCENES)  # the paper's four tasks and the examples


def test_the_tasks_are_built_in_and_found_from_another_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert builtin_scenes() == NAMES
    assert (mjcf_dir() / ROBOT_FILE).is_file() and (mjcf_dir() / "common").is_dir()
    for name in NAMES:
        path = scene_path(name)
        assert path.is_absolute() and path.is_file() and path.name == f"{name}.xml"


def test_an_existing_file_is_that_file_even_if_it_has_a_tasks_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tatami_flip").write_text("<mujoco/>")
    assert scene_path("tatami_flip") == Path("tatami_flip")  # the user's file here, not the built-in task


@pytest.mark.parametrize("name, words", [
    ("tatami_flop", f"unknown scene 'tatami_flop': built-in tasks are {', '.join(NAMES)}"),
    ("missing/task.xml", "scene file 'missing/task.xml' not found"),
])
def test_anything_else_is_a_one_line_error_listing_the_tasks(name, words):
    with pytest.raises(SceneError) as err:
        scene_path(name)
    assert str(err.value).startswith(words) and "\n" not in str(err.value)
    if "/" in name:  # a path was meant: where the names are listed, not all fourteen of them
        assert "built-in task name ('mjcplan scenes' lists them)" in str(err.value) and len(str(err.value)) < 150
    else:
        assert all(task in str(err.value) for task in NAMES)


def test_shared_scene_is_loaded_once():
    assert shared_scene("cabinet_upright") is shared_scene("cabinet_upright")
    assert shared_scene("cabinet_upright").name == "cabinet_upright"
