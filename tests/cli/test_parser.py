"""The argument parser and entry point: what argparse refuses is one line naming the sub-command's help,
-v and -q go before or after the sub-command, and main() turns a library error into one line and exit 2."""

import json
import os
import subprocess
import sys

import pytest

from conftest import ROOT, assert_one_line_error as _assert_one_line_error, run_cli as run
from mjcplan.cli.parser import build_parser, main
from mjcplan.errors import ParameterError


def test_unknown_sampler(tmp_path):
    _assert_one_line_error(run("plan", "mjcf/scenes/tatami_flip.xml", "--sampler", "magic", "--out", str(tmp_path / "p.npz")), tmp_path / "p.npz")


def test_what_argparse_refuses_is_one_error_naming_the_help():
    parser = build_parser()
    with pytest.raises(ParameterError, match=r"the following arguments are required: scene \(see 'mjcplan plan --help'\)"):
        parser.parse_args(["plan"])
    with pytest.raises(ParameterError, match="invalid choice: 'frobnicate'") as top:
        parser.parse_args(["frobnicate"])
    assert "--help" not in str(top.value)  # the top level has no sub-command to point at


@pytest.mark.parametrize("argv, verbose, quiet", [
    (["scenes"], 0, False),
    (["-q", "scenes"], 0, True),
    (["scenes", "-q"], 0, True),
    (["-v", "scenes"], 1, False),
    (["scenes", "-vv"], 2, False),
])
def test_verbosity_goes_before_or_after_the_sub_command(argv, verbose, quiet):
    args = build_parser().parse_args(argv)
    assert (args.command, args.verbose, args.quiet) == ("scenes", verbose, quiet)


def test_main_says_a_library_error_in_one_line_and_exits_2(capsys):
    assert main(["plan", "tatami_flop", "-q"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.splitlines() == [captured.err.strip()] and captured.err.startswith("mjcplan: error: unknown scene 'tatami_flop'")
    assert main(["plan", "--max-time", "soon", "cabinet_upright"]) == 2
    assert "argument --max-time: invalid float value: 'soon' (see 'mjcplan plan --help')" in capsys.readouterr().err


# What the command line's quick answers may not load: each costs 0.1-1 s to import (mujoco 0.3 s, trimesh
# 0.7 s with scipy), and `mjcplan --help` or `scenes` should answer at once.
HEAVY = ("numpy", "scipy", "mujoco", "trimesh", "fcl", "mink", "qpsolvers", "dm_control", "matplotlib", "mcap")
_LOADED = """
import contextlib, io, json, sys

heavy = {heavy!r}
def loaded():
    return sorted(m for m in heavy if m in sys.modules)

out = {{}}
import mjcplan
out["import mjcplan"] = loaded()
from mjcplan.cli.parser import build_parser, main
build_parser().parse_args(["plan", "tatami_flip"])
out["the parser"] = loaded()
for argv in (["--help"], ["--version"], ["scenes"], ["scenes", "--json"], ["plan", "--help"]):
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        try:
            main(argv)
        except SystemExit:
            pass
    out[" ".join(argv)] = loaded()
from mjcplan import classify  # the probe sees a heavy import when there is one
out["from mjcplan import classify"] = loaded()
print(json.dumps(out))
"""


def test_import_mjcplan_and_the_quick_commands_load_nothing_heavy():
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    run = subprocess.run([sys.executable, "-c", _LOADED.format(heavy=HEAVY)], capture_output=True, text=True,
                         cwd=ROOT, env=env, timeout=120)
    assert run.returncode == 0, run.stderr
    loaded = json.loads(run.stdout.strip().splitlines()[-1])
    probe = loaded.pop("from mjcplan import classify")
    assert {"numpy", "mujoco", "trimesh"} <= set(probe), probe
    assert loaded == {step: [] for step in loaded}, f"import these where they are first used: {loaded}"
