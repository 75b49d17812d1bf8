"""The CLI driven as a user would: subprocesses, exit codes, files, one-line errors."""

import json
import os
import subprocess
import sys

import pytest

from conftest import ROOT

CLI = [sys.executable, "-m", "mjcplan.cli"]


def run(*args, cwd=None):
    # this checkout's package, whatever the working folder (a relative PYTHONPATH would not follow a cwd)
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    return subprocess.run(CLI + list(args), capture_output=True, text=True, cwd=cwd or ROOT, env=env, timeout=600)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    result = run("demo", "--out", str(out))
    return result, out


def test_demo_writes_two_logs_and_a_verdict(demo):
    """The demo's exit code is its verdict (0 = PASS with the friction grasp); the comparison without the
    table replays the same motion with the weld and exceeds the joint limits."""
    result, out = demo
    assert result.returncode in (0, 1), result.stderr
    logs = sorted(p.name for p in out.glob("*.mcap"))
    assert logs == ["tatami_flip_with_table.mcap", "tatami_flip_without_table.mcap"]
    assert (out / "tatami_flip.plan.npz").is_file()
    verdict = result.stdout.strip().splitlines()[-1]
    assert verdict.startswith("PASS" if result.returncode == 0 else "FAIL"), verdict
    assert "(friction grasp)" in verdict and "without it (same motion, weld grasp) over the torque limits" in verdict
    assert not list(out.glob("*.partial*"))


def test_inspect_prints_peak_torque_table_and_plots(demo, tmp_path):
    _, out = demo
    png = tmp_path / "fig8.png"
    result = run("inspect", str(out / "tatami_flip_with_table.mcap"), str(out / "tatami_flip_without_table.mcap"), "--plot", str(png))
    assert result.returncode == 0, result.stderr
    assert "joint    peak |tau| (N m)  limit (N m)  ratio" in result.stdout
    assert "OVER" in result.stdout  # the without-table log
    assert "grasp (friction): in-hand slip" in result.stdout and "grasp (weld): in-hand slip" in result.stdout
    assert "peak wrench at the TCP (gripper frame)" in result.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    csv = tmp_path / "series.csv"
    result = run("inspect", str(out / "tatami_flip_with_table.mcap"), "--csv", str(csv))
    assert result.returncode == 0 and csv.read_text().startswith("time,tau_joint1")


def test_json_outputs_parse(demo, tmp_path):
    _, out = demo
    summary = json.loads(run("inspect", str(out / "tatami_flip_with_table.mcap"), "--json").stdout)
    assert summary["within_limits"] is True and len(summary["joints"]) == 7
    plan = json.loads(run("plan", "mjcf/scenes/cabinet_upright.xml", "--out", str(tmp_path / "p.npz"), "--json").stdout)
    assert plan["success"] is True and plan["plan_file"].endswith("p.npz")
    replayed = json.loads(run("replay", str(tmp_path / "p.npz"), "--json").stdout)
    assert replayed["within_limits"] is True


def test_render_filmstrip(demo, tmp_path):
    _, out = demo
    png = tmp_path / "film.png"
    result = run("render", str(out / "tatami_flip.plan.npz"), "--out", str(png), "--frames", "3")
    assert result.returncode == 0, result.stderr
    assert png.read_bytes()[:4] == b"\x89PNG"


def _assert_one_line_error(result, *expect_missing):
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    lines = [l for l in result.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("mjcplan: error:"), result.stderr
    for path in expect_missing:
        assert not os.path.exists(path)


def test_missing_scene(tmp_path):
    _assert_one_line_error(run("plan", str(tmp_path / "nope.xml"), "--out", str(tmp_path / "p.npz")), tmp_path / "p.npz")


def test_scene_without_object(tmp_path):
    scene = tmp_path / "empty.xml"
    scene.write_text(f'<mujoco><include file="{ROOT}/mjcf/mobile_xarm7.xml"/><worldbody><geom type="plane" size="1 1 1"/></worldbody></mujoco>')
    _assert_one_line_error(run("plan", str(scene), "--out", str(tmp_path / "p.npz")), tmp_path / "p.npz")


def test_unknown_sampler(tmp_path):
    _assert_one_line_error(run("plan", "mjcf/scenes/tatami_flip.xml", "--sampler", "magic", "--out", str(tmp_path / "p.npz")), tmp_path / "p.npz")


def test_negative_thickness(tmp_path):
    _assert_one_line_error(run("plan", "mjcf/scenes/tatami_flip.xml", "--thickness", "-0.01", "--out", str(tmp_path / "p.npz")), tmp_path / "p.npz")


def test_non_mcap_log(tmp_path):
    fake = tmp_path / "fake.mcap"
    fake.write_text("not a log")
    _assert_one_line_error(run("inspect", str(fake), "--plot", str(tmp_path / "x.png")), tmp_path / "x.png")
    truncated = tmp_path / "cut.mcap"
    truncated.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 40)
    _assert_one_line_error(run("inspect", str(truncated)))


def test_write_protected_output_folder(tmp_path):
    if os.geteuid() == 0:
        locked = "/proc/mjcplan-no-write"  # root ignores permission bits; /proc refuses everyone
    else:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
    result = run("run", "mjcf/scenes/cabinet_upright.xml", "--out", str(locked))
    _assert_one_line_error(result)
    assert not os.path.exists(os.path.join(str(locked), "cabinet_upright_with_table.mcap"))


def test_render_scenes_writes_into_the_working_folder_not_the_checkout(tmp_path):
    images = ROOT / "mjcf" / "images"
    before = {p.name: p.stat().st_mtime_ns for p in images.glob("*.png")}
    result = run("render-scenes", "-q", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    from mjcplan.tasks import builtin_scenes

    names = sorted(p.name for p in (tmp_path / "scene_images").iterdir())
    assert names == sorted(f"{name}.png" for name in builtin_scenes())
    assert {p.name: p.stat().st_mtime_ns for p in images.glob("*.png")} == before
