"""The commands' argument checks, before any work: the thickness in m or cm, the planning limits, the grip
force, the body run's comparison removes, output folders, and the scene of a plan file from another machine."""

import argparse

import pytest

import mjcplan
from conftest import BOARD, assert_one_line_error as _assert_one_line_error, run_cli as run
from mjcplan import tasks
from mjcplan.cli.arguments import (
    NO_COMPARISON,
    check_grip_force,
    check_planning_args,
    comparison_body,
    parent_folder,
    thickness_argument,
    writable_dir,
)
from mjcplan.cli.parser import main


def test_negative_thickness(tmp_path):
    _assert_one_line_error(run("plan", "mjcf/scenes/tatami_flip.xml", "--thickness", "-0.01", "--out", str(tmp_path / "p.npz")), tmp_path / "p.npz")


def test_run_without_a_table_refuses_before_planning(tmp_path, capsys):
    """A scene without a body named table: run must be told what the comparison removes."""
    out = tmp_path / "out"
    assert main(["run", str(BOARD), "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "no body named 'table'" in err and "--remove NAME" in err and "--remove none" in err
    assert not out.exists()


def test_a_plan_from_another_machine_finds_its_builtin_scene(tmp_path):
    from mjcplan.cli.arguments import saved_scene

    gone = tmp_path / "elsewhere" / "tatami_flip.xml"  # the absolute path a plan file or log recorded there
    assert saved_scene(str(gone), "tatami_flip").path == tasks.scene_path("tatami_flip")
    with pytest.raises(mjcplan.SceneError, match="not found"):
        saved_scene(str(tmp_path / "mine.xml"), "mine")


def _args(**changes):
    base = dict(thickness="dynamic", thickness_cm=None, seed=0, max_iterations=10000, max_time=100.0)
    return argparse.Namespace(**{**base, **changes})


def test_the_thickness_is_dynamic_metres_or_centimetres():
    assert thickness_argument(_args()) == "dynamic"
    assert thickness_argument(_args(thickness="0.015")) == 0.015
    assert thickness_argument(_args(thickness="0.015", thickness_cm=2.5)) == pytest.approx(0.025)  # cm wins
    with pytest.raises(mjcplan.ParameterError, match="--thickness must be 'dynamic' or metres"):
        thickness_argument(_args(thickness="thick"))
    for bad in (0.0, -1.0, float("nan"), 10.5):  # the crust lives in the compiled 10 cm margin
        with pytest.raises(mjcplan.ParameterError, match=r"--thickness-cm must be in \(0, 10\] cm"):
            thickness_argument(_args(thickness_cm=bad))


@pytest.mark.parametrize("changes, words", [
    ({"seed": -1}, "--seed must be an integer >= 0, got -1"),
    ({"max_iterations": 0}, "--max-iterations must be >= 1"),
    ({"max_time": float("inf")}, "--max-time must be a finite number of seconds > 0"),
    ({"max_time": 0.0}, "--max-time must be a finite number of seconds > 0"),
    ({"thickness": "2"}, "is it in cm"),
    ({"grip_margin": 0.0}, r"--grip-margin is a share of the grip force in \(0, 1\], got 0"),
    ({"grip_margin": 1.5}, r"--grip-margin is a share of the grip force in \(0, 1\], got 1.5"),
], ids=["seed", "max-iterations", "max-time-inf", "max-time-0", "thickness-2-m", "grip-margin-0", "grip-margin-1.5"])
def test_a_bad_planning_argument_is_refused_naming_its_option(changes, words):
    check_planning_args(_args())  # the defaults pass
    with pytest.raises(mjcplan.ParameterError, match=words):
        check_planning_args(_args(**changes))


def test_the_grip_force_is_a_positive_number_of_newtons():
    check_grip_force(argparse.Namespace(grip_force=None))
    check_grip_force(argparse.Namespace(grip_force=12.5))
    for bad in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(mjcplan.ParameterError, match="--grip-force must be a positive force in N"):
            check_grip_force(argparse.Namespace(grip_force=bad))


def test_the_comparison_removes_the_table_a_named_body_or_nothing(scenes):
    scene = scenes["cabinet_upright"]
    assert comparison_body(scene, None) == "table"
    assert comparison_body(scene, "table") == "table"
    assert comparison_body(scene, NO_COMPARISON) is None
    with pytest.raises(mjcplan.ParameterError, match="--remove sofa: not an environment body of cabinet_upright; its "
                                                     "environment bodies are table"):
        comparison_body(scene, "sofa")
    with pytest.raises(mjcplan.ParameterError, match="has no body named 'table'"):
        comparison_body(mjcplan.load_scene(BOARD), None)


def test_an_output_folder_is_made_and_probed_and_an_unwritable_one_refused(tmp_path):
    from pathlib import Path

    folder = writable_dir(tmp_path / "a" / "b")
    assert folder.is_dir() and list(folder.iterdir()) == []  # the probe file is gone
    (tmp_path / "file").write_text("")
    with pytest.raises(mjcplan.MjcplanError, match="cannot write to .*choose a writable output folder"):
        writable_dir(tmp_path / "file" / "sub")
    assert parent_folder(Path("plan.npz")) == Path(".") and parent_folder(tmp_path / "x.npz") == tmp_path
