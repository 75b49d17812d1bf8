"""mjcplan installed and used like a library and a Python CLI: built-in scenes by name from any directory,
``python -m mjcplan``, ``--version``, ``-v``/``-q``, the library's log."""

import json
import logging
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT, SCENE_NAMES

import mjcplan
from mjcplan import tasks


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return dict(env, MUJOCO_GL="egl", **extra)


def cli(*args, cwd, python=sys.executable, timeout=600):
    return subprocess.run([str(python), "-m", "mjcplan", *args], capture_output=True, text=True, cwd=cwd, env=_env(),
                          timeout=timeout)


def test_builtin_scenes_and_scene_path(tmp_path):
    assert tasks.builtin_scenes() == sorted(SCENE_NAMES)
    assert tasks.scene_path("tatami_flip") == tasks.mjcf_dir() / "scenes" / "tatami_flip.xml"
    own = tmp_path / "tatami_flip"  # a user's file wins over the built-in name
    own.write_text("<mujoco/>")
    assert tasks.scene_path(own) == own
    with pytest.raises(mjcplan.SceneError, match="built-in tasks are cabinet_lower_table, cabinet_upright, tatami_flip"):
        tasks.scene_path("tatami_flop")
    with pytest.raises(mjcplan.SceneError, match="not found.*built-in task"):
        tasks.scene_path(tmp_path / "missing.xml")
    assert mjcplan.load_scene("cabinet_upright").name == "cabinet_upright"


def test_cli_conventions_from_another_directory(tmp_path):
    version = cli("--version", cwd=tmp_path)
    assert version.returncode == 0 and version.stdout.strip() == f"mjcplan {mjcplan.__version__}"
    listing = cli("scenes", "--json", cwd=tmp_path)
    assert listing.returncode == 0
    paths = json.loads(listing.stdout)
    assert sorted(paths) == sorted(SCENE_NAMES) and all(Path(p).is_file() for p in paths.values())
    unknown = cli("plan", "tatami_flop", "--out", "p.npz", cwd=tmp_path)
    assert unknown.returncode == 2 and "Traceback" not in unknown.stderr
    assert unknown.stderr.strip().splitlines() == [
        "mjcplan: error: unknown scene 'tatami_flop': built-in tasks are cabinet_lower_table, cabinet_upright, "
        "tatami_flip, tatami_unload (see 'mjcplan scenes'), or pass an MJCF file"]
    assert not (tmp_path / "p.npz").exists()


def test_plan_by_name_logs_with_v_and_is_silent_with_q(tmp_path):
    verbose = cli("plan", "cabinet_upright", "--out", "p.npz", "-v", cwd=tmp_path)
    assert verbose.returncode == 0, verbose.stderr
    assert (tmp_path / "p.npz").is_file()
    log = verbose.stderr
    assert "mjcplan.grasps: cabinet_upright: " in log and "grasps feasible at start and goal" in log
    assert "mjcplan.pipeline: grasp 1/" in log and "object motion (" in log and " of 100 s)" in log
    assert "grasp filtering" not in log  # per-grasp lines are -vv
    quiet = cli("-q", "plan", "cabinet_upright", "--out", "q.npz", "--json", cwd=tmp_path)
    assert quiet.returncode == 0 and quiet.stderr == ""
    assert json.loads(quiet.stdout)["success"] is True


def test_library_logs_the_grasp_loop(caplog):
    scene = mjcplan.load_scene("cabinet_upright")  # a fresh scene: its grasp filtering runs and logs
    with caplog.at_level(logging.DEBUG, logger="mjcplan"):
        result = mjcplan.plan(scene, seed=0, optimise_motion=False)
    assert result.success
    stages = [r.getMessage() for r in caplog.records if getattr(r, "mjcplan_stage", False)]
    assert stages[0].startswith("grasp filtering 1/") and any("object motion" in s for s in stages)
    assert all(r.name.startswith("mjcplan.") for r in caplog.records)
