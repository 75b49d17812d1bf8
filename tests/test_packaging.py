"""mjcplan installed and used like a library and a Python CLI: built-in scenes by name from any directory,
``python -m mjcplan``, ``--version``, ``-v``/``-q``, the library's log; and the wheel itself, built and
installed in a fresh venv (slow-marked; CI runs it)."""

import json
import logging
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import EXAMPLE_SCENES, MORE_EXAMPLE_SCENES, ROOT, SCENE_NAMES

import mjcplan
from mjcplan import tasks

BUILTIN = sorted(SCENE_NAMES + EXAMPLE_SCENES + MORE_EXAMPLE_SCENES)  # the paper's four tasks and the examples, as `mjcplan scenes` lists them


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return dict(env, MUJOCO_GL="egl", **extra)


def cli(*args, cwd, python=sys.executable, timeout=600):
    return subprocess.run([str(python), "-m", "mjcplan", *args], capture_output=True, text=True, cwd=cwd, env=_env(),
                          timeout=timeout)


def test_builtin_scenes_and_scene_path(tmp_path):
    assert tasks.builtin_scenes() == BUILTIN
    assert tasks.scene_path("tatami_flip") == tasks.mjcf_dir() / "scenes" / "tatami_flip.xml"
    own = tmp_path / "tatami_flip"  # a user's file wins over the built-in name
    own.write_text("<mujoco/>")
    assert tasks.scene_path(own) == own
    with pytest.raises(mjcplan.SceneError, match=f"built-in tasks are {', '.join(BUILTIN)}"):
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
    assert sorted(paths) == BUILTIN and all(Path(p).is_file() for p in paths.values())
    unknown = cli("plan", "tatami_flop", "--out", "p.npz", cwd=tmp_path)
    assert unknown.returncode == 2 and "Traceback" not in unknown.stderr
    assert unknown.stderr.strip().splitlines() == [
        f"mjcplan: error: unknown scene 'tatami_flop': built-in tasks are {', '.join(BUILTIN)} "
        "(see 'mjcplan scenes'), or pass an MJCF file"]
    assert not (tmp_path / "p.npz").exists()


def test_plan_by_name_logs_with_v_and_is_silent_with_q(tmp_path):
    verbose = cli("plan", "cabinet_upright", "--out", "p.npz", "-v", cwd=tmp_path)
    assert verbose.returncode == 0, verbose.stderr
    assert (tmp_path / "p.npz").is_file()
    log = verbose.stderr
    assert "mjcplan.grasping.ranking: cabinet_upright: candidate 1 is grasp #" in log and "feasible at start and goal" in log
    assert "mjcplan.planning.pipeline: grasp 1 (#" in log and "object motion (" in log and " of 100 s)" in log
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


def _copy_source(dest: Path) -> Path:
    """What a build needs, outside the checkout, so building writes nothing into it."""
    dest.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, dest / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "images")
    for name in ("mjcplan", "mjcf"):
        shutil.copytree(ROOT / name, dest / name, ignore=ignore)
    return dest


@pytest.mark.slow
def test_wheel_installs_in_a_fresh_venv_and_runs_from_an_empty_directory(tmp_path):
    """Build sdist and wheel (the wheel from the sdist), install the wheel with its dependencies in a new venv,
    and run the flip from an empty folder: only the installed package is there to find the scenes."""
    timings = {}
    start = time.perf_counter()
    source = _copy_source(tmp_path / "src")
    dist = tmp_path / "dist"
    build = subprocess.run([sys.executable, "-m", "build", "--outdir", str(dist), str(source)], capture_output=True,
                           text=True, env=_env(), timeout=600)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    wheel = next(dist.glob("mjcplan-*.whl"))
    timings["build"] = time.perf_counter() - start

    import zipfile

    names = set(zipfile.ZipFile(wheel).namelist())
    for name in ["mjcplan/py.typed", "mjcplan/mjcf/mobile_xarm7.xml", "mjcplan/mjcf/common/environment.xml",
                 *(f"mjcplan/mjcf/scenes/{s}.xml" for s in BUILTIN)]:
        assert name in names, name
    assert not any("/images/" in n for n in names)

    start = time.perf_counter()
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    install = subprocess.run([str(python), "-m", "pip", "install", "-q", str(wheel)], capture_output=True, text=True,
                             env=_env(), timeout=900)
    assert install.returncode == 0, install.stderr[-3000:]
    timings["install"] = time.perf_counter() - start

    empty = tmp_path / "empty"
    empty.mkdir()
    listing = cli("scenes", "--json", cwd=empty, python=python)
    assert listing.returncode == 0, listing.stderr
    paths = json.loads(listing.stdout)
    assert sorted(paths) == BUILTIN
    assert all(Path(p).is_relative_to(venv) and Path(p).is_file() for p in paths.values()), paths

    start = time.perf_counter()
    out = tmp_path / "out"
    env = _env(MJCPLAN_CACHE=str(tmp_path / "cache"))  # a fresh machine has no grasp cache either
    # The installed package doing the whole job (plan, optimise, two replays, logs, verdict) on the task
    # that holds with the friction grasp (with the kinetic edge checks the flip has no plan
    # until it is re-laid).
    run = subprocess.run([str(venv / "bin" / "mjcplan"), "run", "tatami_unload", "--out", str(out)],
                         capture_output=True, text=True, cwd=empty, env=env, timeout=900)
    timings["run"] = time.perf_counter() - start
    assert run.returncode == 0, run.stdout + run.stderr
    assert "PASS" in run.stdout
    assert (out / "tatami_unload.plan.npz").is_file()
    assert sorted(p.name for p in out.glob("*.mcap")) == ["tatami_unload_with_table.mcap", "tatami_unload_without_table.mcap"]
    assert list(empty.iterdir()) == []  # nothing written where it ran
    print("wheel test timings (s): " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items()))


def test_the_readmes_imports_import():
    """Every ``from mjcplan... import ...`` the README's code shows names a module and names that exist
    (a renamed module once left ``from mjcplan.replay import Measurements`` failing for every reader)."""
    import importlib
    import re

    readme = (ROOT / "README.md").read_text()
    found = re.findall(r"^from (mjcplan[\w.]*) import ([\w, ]+)", readme, flags=re.MULTILINE)
    assert len(found) >= 2
    for module, names in found:
        imported = importlib.import_module(module)
        for name in (n.strip() for n in names.split(",")):
            assert hasattr(imported, name), f"README: {module} has no {name}"


def test_every_public_name_is_its_modules_object_and_loads_on_first_use():
    """``mjcplan/__init__.py`` imports its names on first use (module ``__getattr__``): each is the very
    object its module defines, ``dir()`` lists them, a submodule is found as ``import`` would, and a
    name that is not there is an AttributeError."""
    import importlib

    for name in mjcplan.__all__:
        module = importlib.import_module(mjcplan._SOURCES[name])
        assert getattr(mjcplan, name) is (module if name == "envs" else getattr(module, name)), name
    assert set(mjcplan.__all__) <= set(dir(mjcplan))
    assert mjcplan.tasks is tasks
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        mjcplan.no_such_name  # noqa: B018
    from mjcplan import plan, replay

    assert plan is mjcplan.plan and replay is mjcplan.replay
