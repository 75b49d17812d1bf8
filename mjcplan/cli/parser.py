"""The ``mjcplan`` argument parser and entry point: one sub-command per task a user runs, errors as one
line and exit 2, signals as interrupts."""

from __future__ import annotations

import argparse
import os
import sys

from mjcplan.atomic import exit_code, signals_as_interrupt
from mjcplan.cli.arguments import add_grasp_args, add_planning_args
from mjcplan.cli.plan_commands import DEFAULT_SCENE, cmd_check, cmd_plan, cmd_replay, cmd_run, cmd_scenes
from mjcplan.cli.progress import configure_logging
from mjcplan.cli.verify_commands import add_uncertainty_args, add_verify_parser, cmd_verify
from mjcplan.cli.view_commands import cmd_bench, cmd_inspect, cmd_render, cmd_render_scenes, cmd_view
from mjcplan.errors import MjcplanError, ParameterError


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, not argparse's usage block
        raise ParameterError(f"{message} (see 'mjcplan {self.prog.split()[-1]} --help')" if " " in self.prog else message)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    from mjcplan import __version__

    try:
        return version("mjcplan")
    except PackageNotFoundError:  # run from a checkout that is not installed
        return __version__


class _VersionAction(argparse.Action):
    """``--version``: the installed version, looked up only when asked (importlib.metadata costs 20-30 ms)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="show the version and exit"):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"mjcplan {_version()}")
        parser.exit()


def _verbosity(parser, top=False):
    """-v/-q before or after the subcommand; a subcommand's default never hides the top level's."""
    default = 0 if top else argparse.SUPPRESS
    parser.add_argument("-v", "--verbose", action="count", default=default,
                        help="log the grasp loop and stages (-vv: every grasp checked)")
    parser.add_argument("-q", "--quiet", action="store_true", default=False if top else argparse.SUPPRESS,
                        help="errors only, no progress bars")


SCENE_HELP = "a built-in task (see 'mjcplan scenes') or an MJCF scene file"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="mjcplan", description="Plan and physically verify contact-rich manipulation of heavy objects.")
    parser.add_argument("--version", action=_VersionAction)
    _verbosity(parser, top=True)
    common = argparse.ArgumentParser(add_help=False)
    _verbosity(common)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    demo = sub.add_parser("demo", parents=[common], help="run on tatami_flip with the defaults")
    run = sub.add_parser("run", parents=[common], help="plan, optimise, replay with and without the table")
    run.add_argument("scene", help=SCENE_HELP)
    for p in (demo, run):
        add_planning_args(p)
        p.add_argument("--out", default="logs", help="folder for the plan file and the two logs (default logs/)")
        p.add_argument("--remove", default=None,
                       help="the supporting body the comparison removes (default: the body named table; a scene "
                            "without one must name it) or 'none': no comparison")
        p.add_argument("--torque-limits", default="reported", choices=["reported", "enforced"])
        add_grasp_args(p)
    plan = sub.add_parser("plan", parents=[common], help="plan only, to a plan file")
    plan.add_argument("scene", help=SCENE_HELP)
    add_planning_args(plan)
    plan.add_argument("--out", default=None, help="plan file to write (.npz; default logs/SCENE.plan.npz)")
    replay = sub.add_parser("replay", parents=[common], help="replay a plan file in physics")
    replay.add_argument("plan")
    replay.add_argument("--remove", action="append", help="environment body to remove (repeatable)")
    replay.add_argument("--torque-limits", default="reported", choices=["reported", "enforced"])
    replay.add_argument("--trajectory", default="optimised", choices=["optimised", "sequential"])
    add_grasp_args(replay)
    replay.add_argument("--log", default=None, help="MCAP log to write")
    replay.add_argument("--json", action="store_true")
    replay.add_argument("--perturb-seed", type=int, default=None, metavar="K",
                        help="replay trial K of 'mjcplan verify' (its drawn world and execution; torque limits enforced)")
    replay.add_argument("--seed", type=int, default=0, help="with --perturb-seed: the verification's --seed")
    add_uncertainty_args(replay)
    inspect = sub.add_parser("inspect", parents=[common], help="summarise MCAP logs, plot, export CSV")
    inspect.add_argument("logs", nargs="+")
    inspect.add_argument("--plot", default=None, help="PNG of hand force and joint torques (Fig. 8 style)")
    inspect.add_argument("--csv", default=None, help="CSV of the time series (one log)")
    inspect.add_argument("--json", action="store_true")
    render = sub.add_parser("render", parents=[common], help="filmstrip PNG of a plan file or a log")
    render.add_argument("source")
    render.add_argument("--out", required=True)
    render.add_argument("--frames", type=int, default=6)
    check = sub.add_parser("check", parents=[common], help="can the task be attempted? start, goal and grasps checked "
                           "before planning; exit 0 when it can")
    check.add_argument("scene", help=SCENE_HELP)
    check.add_argument("--out", default=None, help="PNG of start and goal with the grasps coloured by outcome")
    check.add_argument("--thickness", type=float, default=None, help="crust thickness for 'in contact', m (default 0.005)")
    check.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    add_verify_parser(sub, common, SCENE_HELP)
    listing = sub.add_parser("scenes", parents=[common], help="the built-in tasks, by name, with their files")
    listing.add_argument("--json", action="store_true")
    scenes = sub.add_parser("render-scenes", parents=[common], help="start/goal pictures of every built-in scene")
    scenes.add_argument("--out", default="scene_images", help="folder (default ./scene_images; the checkout's "
                        "pictures: --out mjcf/images)")
    scenes.add_argument("--grasps", action="store_true", help="also the annotated grasps at the start pose (Fig. 5b colours)")
    bench = sub.add_parser("bench", parents=[common], help="benchmarks: thickness (Table I, --executor local|dask[://ADDRESS]|ray[://ADDRESS]), "
                           "components, or planners (ours against OMPL's; needs mjcplan[ompl])")
    bench.add_argument("which", choices=["thickness", "components", "planners"])
    view = sub.add_parser("view", help="dm_control's viewer on a scene (planned first) or a plan file, the plan driving")
    view.add_argument("source", help="scene .xml or plan .npz")
    add_grasp_args(view)
    return parser


def _dispatch(argv) -> int:
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if args.command != "bench" and rest:
        parser.parse_args(argv)  # the one-line error for what is not understood
    configure_logging(args.verbose, args.quiet)
    if args.command == "bench":
        return cmd_bench(args, rest)
    if args.command == "demo":
        args.scene = DEFAULT_SCENE
        return cmd_run(args)
    return {"run": cmd_run, "plan": cmd_plan, "replay": cmd_replay, "inspect": cmd_inspect, "render": cmd_render,
            "render-scenes": cmd_render_scenes, "scenes": cmd_scenes, "view": cmd_view, "check": cmd_check,
            "verify": cmd_verify}[args.command](args)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        with signals_as_interrupt():  # SIGTERM, SIGHUP: the KeyboardInterrupt path below, cleanup included
            code = _dispatch(argv)
            sys.stdout.flush()  # a reader that left (`| head`) shows here, not at the interpreter's exit
            return code
    except MjcplanError as err:
        print(f"mjcplan: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as interrupt:
        name = getattr(interrupt, "signum", None)
        print("mjcplan: interrupted" + (f" ({interrupt})" if name else ""), file=sys.stderr)
        return exit_code(interrupt)
    except BrokenPipeError:  # `mjcplan scenes | head`: the reader left; say nothing more (Python's documented recipe)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as err:  # a full disk, a file vanished under us: what and where, in one line
        where = f" {err.filename}" if err.filename else ""
        print(f"mjcplan: error: cannot write or read{where}: {err.strerror or err}: free some space or choose "
              "another output", file=sys.stderr)
        return 2

