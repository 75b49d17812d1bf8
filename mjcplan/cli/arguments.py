"""Argument checks shared by the commands, done before any work starts: thickness, planning limits,
grip force, the body to remove, every output (:func:`check_outputs`: never one of the command's inputs)
and its folder. A bad argument is one :class:`~mjcplan.errors.ParameterError` line."""

from __future__ import annotations

import math
from pathlib import Path

from mjcplan.atomic import check_output, probe_writable, refuse_inputs
from mjcplan.errors import MjcplanError, ParameterError
from mjcplan.tasks import builtin_scenes


def thickness_argument(args):
    if args.thickness_cm is not None:
        from mjcplan.contact.crust import COMPILED_MARGIN

        if not (math.isfinite(args.thickness_cm) and 0 < args.thickness_cm <= 100 * COMPILED_MARGIN):
            raise ParameterError(f"--thickness-cm must be in (0, {100 * COMPILED_MARGIN:g}] cm, got {args.thickness_cm:g}")
        return args.thickness_cm / 100.0
    if args.thickness == "dynamic":
        return "dynamic"
    try:
        return float(args.thickness)
    except ValueError:
        raise ParameterError(f"--thickness must be 'dynamic' or metres (e.g. 0.015), got {args.thickness!r}") from None


def check_planning_args(args) -> None:
    """Every planning argument, before any work (argparse has made them ints and floats already)."""
    if args.seed < 0:
        raise ParameterError(f"--seed must be an integer >= 0, got {args.seed}")
    if args.max_iterations < 1:
        raise ParameterError(f"--max-iterations must be >= 1, got {args.max_iterations}")
    if not (math.isfinite(args.max_time) and args.max_time > 0):
        raise ParameterError(f"--max-time must be a finite number of seconds > 0, got {args.max_time}")
    from mjcplan.planning.request import check_thickness_mode

    check_thickness_mode(thickness_argument(args))
    margin = getattr(args, "grip_margin", 1.0)
    if not (math.isfinite(margin) and 0 < margin <= 1):
        raise ParameterError(f"--grip-margin is a share of the grip force in (0, 1], got {margin:g}")


def check_grip_force(args) -> None:
    from mjcplan.envs.model import check_grip_force as check

    check(args.grip_force, "--grip-force")


NO_COMPARISON = "none"  # run --remove none: no replay without a support


def comparison_body(scene, name) -> str | None:
    """The body run's comparison removes: ``name``, or the body named ``table`` when none was given; None
    for ``--remove none``. Checked before any planning."""
    if name is None:
        if "table" not in scene.removable_bodies:
            raise ParameterError(f"{scene.name} has no body named 'table' for the comparison without the support: name "
                                 f"the supporting body with --remove NAME (its environment bodies: "
                                 f"{', '.join(scene.removable_bodies) or 'none'}) or skip it with --remove none")
        return "table"
    if name == NO_COMPARISON and NO_COMPARISON not in scene.removable_bodies:
        return None
    check_removable(scene, [name])
    return name


def check_removable(scene, names) -> None:
    for name in names:
        if name not in scene.removable_bodies:
            raise ParameterError(f"--remove {name}: not an environment body of {scene.name}; its environment bodies "
                                 f"are {', '.join(scene.removable_bodies) or 'none'}")


def check_outputs(outputs, inputs=()) -> list:
    """Every output of a command, checked before any work, in this one place: each can be a file
    (:func:`~mjcplan.atomic.check_output`: not a folder, not below a file, names the file system takes) and
    none is one of the command's ``inputs`` (by name, symbolic link or hard link) or another output
    (:func:`~mjcplan.atomic.refuse_inputs`). ``outputs``: (path or None, option) pairs; returns the paths
    (None kept)."""
    paths = [None if path is None else check_output(Path(path), what) for path, what in outputs]
    refuse_inputs(list(zip(paths, (what for _, what in outputs))), list(inputs))
    return paths


def scene_inputs(scene) -> list:
    """The files of a loaded scene a command reads: the scene file, its includes and its assets."""
    from mjcplan.scenefiles import scene_files

    return scene_files(scene.path)


def parent_folder(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def writable_dir(folder: Path) -> Path:
    try:
        probe_writable(folder)
    except OSError as err:
        raise MjcplanError(f"cannot write to '{folder}': {err.strerror or err}: choose a writable output folder") from None
    return folder


def add_planning_args(p):
    p.add_argument("--thickness", default="dynamic", help="crust thickness in m, or 'dynamic' (default)")
    p.add_argument("--thickness-cm", type=float, default=None, help="crust thickness in cm (overrides --thickness)")
    p.add_argument("--sampler", default="project", choices=["project", "uniform"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-iterations", type=int, default=10000)
    p.add_argument("--max-time", type=float, default=100.0, help="s, for the whole planning")
    p.add_argument("--grip-margin", type=float, default=1.0, metavar="SHARE",
                   help="plan first with the pads' limit at this share of the grip force (e.g. 0.6), then at the full grip (default 1)")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")


def saved_scene(scene_path, scene_name):
    """The scene of a plan file or a log: its recorded path, or the built-in task of that name when the
    file was written on another machine or by another install (the path is then gone)."""
    from mjcplan.scene import load_scene

    if scene_path and Path(scene_path).is_file():
        return load_scene(scene_path)
    if scene_name in builtin_scenes():
        return load_scene(scene_name)
    return load_scene(scene_path or scene_name)


def plan_and_scene(path):
    """A plan file and the scene it was planned in (checked: see mjcplan.files.planfile.check_scene)."""
    from mjcplan.files.planfile import check_scene, load_plan

    result, scene_path = load_plan(path)
    scene = saved_scene(scene_path, result.scene_name)
    check_scene(result, scene, path)
    return result, scene


def add_grasp_args(p):
    p.add_argument("--grasp", default="friction", choices=["friction", "weld"],
                   help="how the hand holds the object in the replay: the fingers by friction (default) or a weld (idealisation)")
    p.add_argument("--grip-force", type=float, default=None, help="grip force per pad in N (default: the robot MJCF's, 30 N)")

