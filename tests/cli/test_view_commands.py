"""The commands that read and show (inspect, render, render-scenes, view) driven as a user would, on the
demo's logs and plan (conftest's demo): tables, plots, CSV, filmstrips, one-line errors."""

import os
import subprocess
import sys

from conftest import ROOT, SCENES, assert_one_line_error as _assert_one_line_error, run_cli as run


def test_view_without_a_display_says_so_in_one_line():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = subprocess.run([sys.executable, "-m", "mjcplan.cli", "view", str(SCENES / "tatami_flip.xml")],
                            capture_output=True, text=True, cwd=ROOT, env=env, timeout=120)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mjcplan: error:") and "no display" in lines[0], result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""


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


def test_render_filmstrip(demo, tmp_path):
    _, out = demo
    png = tmp_path / "film.png"
    result = run("render", str(out / "tatami_flip.plan.npz"), "--out", str(png), "--frames", "3")
    assert result.returncode == 0, result.stderr
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_non_mcap_log(tmp_path):
    fake = tmp_path / "fake.mcap"
    fake.write_text("not a log")
    _assert_one_line_error(run("inspect", str(fake), "--plot", str(tmp_path / "x.png")), tmp_path / "x.png")
    truncated = tmp_path / "cut.mcap"
    truncated.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 40)
    _assert_one_line_error(run("inspect", str(truncated)))


def test_render_scenes_writes_into_the_working_folder_not_the_checkout(tmp_path):
    images = ROOT / "mjcf" / "images"
    before = {p.name: p.stat().st_mtime_ns for p in images.glob("*.png")}
    result = run("render-scenes", "-q", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    from mjcplan.tasks import builtin_scenes

    names = sorted(p.name for p in (tmp_path / "scene_images").iterdir())
    assert names == sorted(f"{name}.png" for name in builtin_scenes())
    assert {p.name: p.stat().st_mtime_ns for p in images.glob("*.png")} == before
