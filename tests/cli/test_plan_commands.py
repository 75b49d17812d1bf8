"""The planning commands driven as a user would (demo, run, plan, replay): subprocesses, exit codes, files,
one-line errors; run without a comparison."""

import json
import os

from conftest import ROOT, assert_one_line_error as _assert_one_line_error, run_cli as run
from mjcplan.cli.parser import main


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


def test_json_outputs_parse(demo, tmp_path):
    _, out = demo
    summary = json.loads(run("inspect", str(out / "tatami_flip_with_table.mcap"), "--json").stdout)
    assert summary["within_limits"] is True and len(summary["joints"]) == 7
    plan = json.loads(run("plan", "mjcf/scenes/cabinet_upright.xml", "--out", str(tmp_path / "p.npz"), "--json").stdout)
    assert plan["success"] is True and plan["plan_file"].endswith("p.npz")
    replayed = json.loads(run("replay", str(tmp_path / "p.npz"), "--json").stdout)
    assert replayed["within_limits"] is True


def test_missing_scene(tmp_path):
    _assert_one_line_error(run("plan", str(tmp_path / "nope.xml"), "--out", str(tmp_path / "p.npz")), tmp_path / "p.npz")


def test_scene_without_object(tmp_path):
    scene = tmp_path / "empty.xml"
    scene.write_text(f'<mujoco><include file="{ROOT}/mjcf/mobile_xarm7.xml"/><worldbody><geom type="plane" size="1 1 1"/></worldbody></mujoco>')
    _assert_one_line_error(run("plan", str(scene), "--out", str(tmp_path / "p.npz")), tmp_path / "p.npz")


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


def test_run_without_comparison_writes_one_log_named_for_the_scene(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["run", "cabinet_upright", "--out", str(out), "--remove", "none", "--json", "-q"])
    summary = json.loads(capsys.readouterr().out)
    assert code == (0 if summary["verdict"].startswith("PASS") else 1)
    assert sorted(p.name for p in out.iterdir()) == ["cabinet_upright.mcap", "cabinet_upright.plan.npz"]
    assert len(summary["replays"]) == 1 and summary["verdict"].endswith("no comparison (--remove none)")
