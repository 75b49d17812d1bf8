"""The argument parser and entry point: what argparse refuses is one line naming the sub-command's help,
-v and -q go before or after the sub-command, and main() turns a library error into one line and exit 2."""

import pytest

from conftest import assert_one_line_error as _assert_one_line_error, run_cli as run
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
