"""The ``mjcplan`` command line.

    mjcplan demo                      run on tatami_flip with the defaults (the README's main job)
    mjcplan check SCENE [--out P.png] can the task be attempted? contact, rest, grasps by outcome, advice
    mjcplan run SCENE [--remove NAME|none]  plan, optimise, replay with and without the table, logs in logs/
    mjcplan plan SCENE --out P.npz    plan only, to a plan file
    mjcplan scenes                    the built-in tasks (SCENE is one of their names or an MJCF file)
    mjcplan replay P.npz [--remove table] [--torque-limits enforced|reported] [--log L.mcap]
    mjcplan inspect L.mcap [L2.mcap] [--plot out.png] [--csv out.csv]
    mjcplan render P.npz|L.mcap --out film.png
    mjcplan render-scenes [--out D]   start/goal pictures of the built-in tasks (mjcf/README.md's: --out mjcf/images)
    mjcplan bench thickness [--executor local|dask[://ADDRESS]|ray[://ADDRESS]] | components [...]
    mjcplan --version;  -v / -vv (the library's log, logger "mjcplan") and -q (errors only, no bars) anywhere

Errors a user can cause print one line (``mjcplan: error: ...``) and exit 2; no traceback. Every argument
is checked before any work starts (the scene loaded, then ``--remove`` against its bodies, the output
paths against directories), and a run takes an exclusive lock on each output it will write
(:class:`mjcplan.atomic.OutputLock`): a second run writing the same files is refused, in one line.
SIGTERM and SIGHUP end a run as Ctrl-C does (exit 128 + the signal's number), partial files removed. An
error writing a file (a full disk) is one line too.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from pathlib import Path

import numpy as np

from mjcplan.atomic import OutputLock, check_output, exit_code, signals_as_interrupt
from mjcplan.errors import MjcplanError, ParameterError
from mjcplan.tasks import builtin_scenes, mjcf_dir

ROOT = Path(__file__).resolve().parents[2]  # the source checkout, where there is one (benchmarks/)
DEFAULT_SCENE = "tatami_flip"
logger = logging.getLogger("mjcplan")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, not argparse's usage block
        raise ParameterError(f"{message} (see 'mjcplan {self.prog.split()[-1]} --help')" if " " in self.prog else message)


_QUIET = False  # -q: no progress bars


def _bar(total, desc, enabled, **options):
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=desc, file=sys.stderr, disable=not (enabled and not _QUIET and sys.stderr.isatty()),
                leave=False, **options)


class _LogLines(logging.Handler):
    """The library's log on stderr, written around any progress bar (tqdm.write) so neither breaks the other."""

    def emit(self, record):
        try:
            text = self.format(record)
            try:
                from tqdm import tqdm

                tqdm.write(text, file=sys.stderr)
            except ImportError:
                print(text, file=sys.stderr)
        except Exception:  # a log line must never end the run
            self.handleError(record)


class _Format(logging.Formatter):
    def format(self, record):
        level = "" if record.levelno < logging.WARNING else f"{record.levelname.lower()}: "
        return f"{record.name}: {level}{record.getMessage()}"


def _configure_logging(verbose: int, quiet: bool) -> None:
    """-q: errors only; default: warnings; -v: info (grasp loop, stages); -vv: debug (every grasp checked)."""
    global _QUIET
    _QUIET = quiet
    level = logging.ERROR if quiet else {0: logging.WARNING, 1: logging.INFO}.get(verbose, logging.DEBUG)
    for handler in [h for h in logger.handlers if isinstance(h, _LogLines)]:
        logger.removeHandler(handler)
    handler = _LogLines(level)
    handler.setFormatter(_Format())
    logger.addHandler(handler)
    logger.setLevel(logging.DEBUG)  # the planning bar follows the debug-level stage records too


class _PlanningProgress(logging.Handler):
    """The planning bar: the time budget used (s of --max-time), the stage in its text (grasp filtering k/n,
    grasp i/n object motion or robot motion, from the library's records marked ``mjcplan_stage``) and the
    RRT's iterations and nodes."""

    def __init__(self, budget: float, enabled: bool):
        super().__init__(logging.DEBUG)
        self.start = time.perf_counter()
        self.bar = _bar(budget, "planning", enabled, bar_format="{desc}: {bar} {n:.1f}/{total:.0f} s{postfix}")
        if self.bar is not None and not self.bar.disable:
            logger.addHandler(self)
        else:
            self.bar = None

    def emit(self, record):
        if getattr(record, "mjcplan_stage", False):
            self.show(stage=record.getMessage().rsplit(" (", 1)[0])  # the bar shows the time itself

    def rrt(self, iteration, nodes):
        self.show(postfix=f"iteration {iteration}, {nodes} nodes")

    def show(self, stage=None, postfix=None):
        if self.bar is None:
            return
        if stage is not None:
            self.bar.set_description_str(stage, refresh=False)
            self.bar.set_postfix_str("", refresh=False)
        if postfix is not None:
            self.bar.set_postfix_str(postfix, refresh=False)
        self.bar.n = min(time.perf_counter() - self.start, self.bar.total)
        self.bar.refresh()

    def close(self):
        logger.removeHandler(self)
        if self.bar is not None:
            self.bar.close()
        super().close()


def _thickness(args):
    if args.thickness_cm is not None:
        from mjcplan.contact.crust import COMPILED_MARGIN

        if not (np.isfinite(args.thickness_cm) and 0 < args.thickness_cm <= 100 * COMPILED_MARGIN):
            raise ParameterError(f"--thickness-cm must be in (0, {100 * COMPILED_MARGIN:g}] cm, got {args.thickness_cm:g}")
        return args.thickness_cm / 100.0
    if args.thickness == "dynamic":
        return "dynamic"
    try:
        return float(args.thickness)
    except ValueError:
        raise ParameterError(f"--thickness must be 'dynamic' or metres (e.g. 0.015), got {args.thickness!r}") from None


def _check_planning_args(args) -> None:
    """Every planning argument, before any work (argparse has made them ints and floats already)."""
    if args.seed < 0:
        raise ParameterError(f"--seed must be an integer >= 0, got {args.seed}")
    if args.max_iterations < 1:
        raise ParameterError(f"--max-iterations must be >= 1, got {args.max_iterations}")
    if not (np.isfinite(args.max_time) and args.max_time > 0):
        raise ParameterError(f"--max-time must be a finite number of seconds > 0, got {args.max_time}")
    from mjcplan.planning.pipeline import check_thickness_mode

    check_thickness_mode(_thickness(args))


def _check_grip_force(args) -> None:
    if args.grip_force is not None and not (np.isfinite(args.grip_force) and args.grip_force > 0):
        raise ParameterError(f"--grip-force must be a positive force in N, got {args.grip_force}")


NO_COMPARISON = "none"  # run --remove none: no replay without a support


def _comparison_body(scene, name) -> str | None:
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
    _check_removable(scene, [name])
    return name


def _check_removable(scene, names) -> None:
    for name in names:
        if name not in scene.removable_bodies:
            raise ParameterError(f"--remove {name}: not an environment body of {scene.name}; its environment bodies "
                                 f"are {', '.join(scene.removable_bodies) or 'none'}")


def _parent(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def _writable_dir(folder: Path) -> Path:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".mjcplan-{os.getpid()}.probe"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise MjcplanError(f"cannot write to '{folder}': {err.strerror or err}: choose a writable output folder") from None
    return folder


def _planning_args(p):
    p.add_argument("--thickness", default="dynamic", help="crust thickness in m, or 'dynamic' (default)")
    p.add_argument("--thickness-cm", type=float, default=None, help="crust thickness in cm (overrides --thickness)")
    p.add_argument("--sampler", default="project", choices=["project", "uniform"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-iterations", type=int, default=10000)
    p.add_argument("--max-time", type=float, default=100.0, help="s, for the whole planning")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")


def _plan(args, scene):
    from mjcplan.planning.pipeline import plan
    from mjcplan.planning.rrt import RRTLimits

    _check_planning_args(args)
    bar = _PlanningProgress(args.max_time, not args.json)
    try:
        bar.show(stage="grasp filtering")
        result = plan(scene, thickness=_thickness(args), sampler=args.sampler, seed=args.seed,
                      limits=RRTLimits(args.max_iterations, 350, args.max_time), progress=bar.rrt, baseline=True)
    finally:
        bar.close()
    logger.info("%s: %s in %.1f s, %s grasp(s) tried", scene.name, "planned" if result.success else "failed",
                result.stats.get("time_total", 0.0), result.stats.get("grasps_tried"))
    return result


def _plan_summary(result) -> dict:
    out = {"success": result.success, "reason": result.reason, "scene": result.scene_name, "thickness": result.thickness_mode,
           "sampler": result.sampler, "seed": result.seed,
           "planning_time": result.stats.get("time_total"), "rrt_time": result.stats.get("time_rrt"),
           "grasp": None if result.grasp is None else {"index": result.grasp.index, "tcp_in_object": result.grasp.tcp_in_object.tolist()},
           "path_steps": len(result.object_path), "grasps_tried": result.stats.get("grasps_tried")}
    if result.failure is not None:  # the structured breakdown: where it stopped, rejections by kind
        out["failure"] = {"stage": str(result.failure.stage), "grasps_tried": result.failure.grasps_tried,
                          "causes": {str(k): int(n) for k, n in result.failure.causes.items()},
                          "summary": result.failure.summary()}
    if result.robot_trajectory is not None:
        out["predicted_peak_torque_ratio"] = result.robot_trajectory.peak_torque_ratio.round(4).tolist()
    if result.baseline_trajectory is not None and len(result.baseline_trajectory.qpos):
        out["sequential_ik_peak_torque_ratio"] = result.baseline_trajectory.peak_torque_ratio.round(4).tolist()
    return out


def _report_dict(report) -> dict:
    return {"variant": report.variant, "torque_limits": report.torque_limits_mode, "grasp_model": report.grasp_model,
            "grip_force": None if np.isnan(report.grip_force) else report.grip_force, "verdict": report.verdict,
            "ok": report.ok, "failures": list(report.failures),
            "within_limits": report.within_limits, "peak_torque_ratio": report.peak_torque_ratio.round(4).tolist(),
            "peak_torque": report.peak_torque.round(3).tolist(), "peak_hand_force": round(report.peak_hand_force, 3),
            "peak_hand_force_predicted": round(report.peak_hand_force_predicted, 3),
            "goal_position_error": round(report.goal_position_error, 5), "goal_rotation_error": round(report.goal_rotation_error, 5),
            "rest_position_error": round(report.rest_position_error, 5), "rest_rotation_error": round(report.rest_rotation_error, 5),
            "hand_force_after_release": round(report.hand_force_after_release, 3),
            "in_hand_slip": round(report.in_hand_slip, 5), "in_hand_rotation": round(report.in_hand_rotation, 5),
            "grasp_offset": round(report.grasp_offset, 5), "grasp_offset_rotation": round(report.grasp_offset_rotation, 5),
            "peak_grasp_wrench": report.peak_grasp_wrench.round(3).tolist(),
            "realtime_factor": round(report.realtime_factor, 1), "log": report.log_path}


def _saved_scene(scene_path, scene_name):
    """The scene of a plan file or a log: its recorded path, or the built-in task of that name when the
    file was written on another machine or by another install (the path is then gone)."""
    from mjcplan.scene import load_scene

    if scene_path and Path(scene_path).is_file():
        return load_scene(scene_path)
    if scene_name in builtin_scenes():
        return load_scene(scene_name)
    return load_scene(scene_path or scene_name)


def cmd_scenes(args) -> int:
    names = builtin_scenes()
    paths = {name: str(mjcf_dir() / "scenes" / f"{name}.xml") for name in names}
    if args.json:
        print(json.dumps(paths))
    else:
        width = max(len(n) for n in names)
        print("\n".join(f"{name:<{width}}  {paths[name]}" for name in names))
    return 0


def cmd_check(args) -> int:
    from mjcplan.planning.check import DEFAULT_THICKNESS, check_scene, format_check, render_check
    from mjcplan.planning.pipeline import check_thickness_mode
    from mjcplan.scene import load_scene

    thickness = check_thickness_mode(DEFAULT_THICKNESS if args.thickness is None else args.thickness)
    out = check_output(Path(args.out), "--out") if args.out else None
    if out is not None and out.suffix.lower() != ".png":
        raise ParameterError(f"--out must end in .png, got {out.name}")
    scene = load_scene(args.scene)
    if out is not None:
        _writable_dir(_parent(out))
    with OutputLock([out] if out is not None else []):
        result = check_scene(scene, thickness)
        if out is not None:
            from mjcplan.files.render import save_png

            save_png(render_check(scene, result), out)
    if args.json:
        print(json.dumps(dict(result.to_dict(), picture=str(out) if out else None)))
    else:
        if out is not None:
            print(f"picture written to {out}")
        print(format_check(result))  # its last line is the verdict, OK or FAIL
    return 0 if result.ok else 1


def cmd_plan(args) -> int:
    from mjcplan.scene import load_scene

    _check_planning_args(args)
    out = check_output(Path(args.out), "--out") if args.out is not None else None
    scene = load_scene(args.scene)
    if out is None:  # logs/<scene>.plan.npz, as `run` names it: plans of two scenes never overwrite each other
        out = check_output(Path("logs") / f"{scene.name}.plan.npz", "--out")
    _writable_dir(_parent(out))
    with OutputLock([out]):
        result = _plan(args, scene)
        from mjcplan.files.planfile import save_plan

        summary = _plan_summary(result)
        if result.success:
            save_plan(result, scene, out)
            summary["plan_file"] = str(out)
    if args.json:
        print(json.dumps(summary))
    else:
        print(_format_plan(summary))
        if result.success:
            print(f"plan written to {out}")
    return 0 if result.success else 1


def _format_plan(summary) -> str:
    if not summary["success"]:
        return f"{summary['scene']}: planning failed: {summary['reason']}"
    lines = [f"{summary['scene']}: planned in {summary['planning_time']:.2f} s (object RRT {summary['rrt_time']:.2f} s), "
             f"grasp #{summary['grasp']['index']} ({summary['grasps_tried']} tried), {summary['path_steps']} steps, "
             f"thickness {summary['thickness']}, sampler {summary['sampler']}, seed {summary['seed']}"]
    if "predicted_peak_torque_ratio" in summary:
        lines.append("predicted peak |tau|/limit, optimised:     " + " ".join(f"{r:.2f}" for r in summary["predicted_peak_torque_ratio"]))
    if "sequential_ik_peak_torque_ratio" in summary:
        lines.append("predicted peak |tau|/limit, sequential IK: " + " ".join(f"{r:.2f}" for r in summary["sequential_ik_peak_torque_ratio"]))
    return "\n".join(lines)


def _replay(scene, result, remove, torque_limits, log_path, json_mode, trajectory=None, grasp="friction", grip_force=None):
    from mjcplan.envs.replaying import replay

    bar = _bar(100, f"replay {'without ' + ', '.join(remove) if remove else 'with everything'} ({grasp} grasp)", not json_mode)

    def progress(t, end):
        if bar is not None:
            bar.n = int(100 * t / end)
            bar.refresh()

    try:
        return replay(scene, result, remove=remove, torque_limits=torque_limits, log_path=log_path, progress=progress,
                      trajectory=trajectory, grasp=grasp, grip_force=grip_force,
                      metadata={"scene_fingerprint": scene.fingerprint})
    finally:
        if bar is not None:
            bar.close()


def cmd_run(args) -> int:
    from mjcplan.scene import load_scene

    _check_planning_args(args)
    _check_grip_force(args)
    folder = Path(args.out)
    if folder.exists() and not folder.is_dir():
        raise ParameterError(f"--out '{folder}' is a file: give a folder for the plan file and the two logs")
    scene = load_scene(args.scene)
    removed = _comparison_body(scene, args.remove)
    # The logs say what was removed: <scene>_with_<body>.mcap and <scene>_without_<body>.mcap; <scene>.mcap alone
    # without a comparison.
    outputs = [folder / f"{scene.name}.plan.npz"]
    outputs += ([folder / f"{scene.name}_with_{removed}.mcap", folder / f"{scene.name}_without_{removed}.mcap"]
                if removed else [folder / f"{scene.name}.mcap", None])
    for output in filter(None, outputs):
        check_output(output)
    _writable_dir(folder)
    with OutputLock(filter(None, outputs)):
        return _run(args, scene, removed, *outputs)


def _run(args, scene, removed, plan_path, with_log, without_log) -> int:
    result = _plan(args, scene)
    summary = _plan_summary(result)
    if not result.success:
        print(json.dumps(summary) if args.json else _format_plan(summary))
        return 1
    from mjcplan.files.planfile import save_plan

    save_plan(result, scene, plan_path)
    # With the support, the grasp the user asked for (the real one by default); without it, the paper's
    # comparison: "the robot followed the same motion", held rigidly (weld), so only the torques differ.
    with_table = _replay(scene, result, (), args.torque_limits, with_log, args.json, grasp=args.grasp,
                         grip_force=args.grip_force)
    reports = [with_table]
    supported = with_table.ok
    verdict = f"{'PASS' if supported else 'FAIL'}: "
    if removed is None:
        summary["verdict"] = verdict + f"({with_table.grasp_model} grasp) {with_table.verdict}; no comparison (--remove none)"
    else:
        without = _replay(scene, result, (removed,), args.torque_limits, without_log, args.json, grasp="weld")
        reports.append(without)
        # "not r <= 1": a NaN peak (physics that blew up) counts as over, never as within the limits
        over = [f"joint{j + 1} {r:.2f}x" for j, r in enumerate(without.peak_torque_ratio) if not r <= 1.0]
        summary["verdict"] = verdict + (
            f"with the {removed} ({with_table.grasp_model} grasp) {with_table.verdict}; without it (same motion, weld "
            "grasp) " + ("over the torque limits: " + ", ".join(over) if over else "torques within limits"))
    summary["replays"] = [_report_dict(r) for r in reports]
    summary["plan_file"] = str(plan_path)
    if args.json:
        print(json.dumps(summary))
    else:
        print(_format_plan(summary))
        print(f"plan written to {plan_path}")
        for r in reports:
            print(f"replay {r.variant:<18} {r.grasp_model:<8} peak |tau|/limit " + " ".join(f"{x:.2f}" for x in r.peak_torque_ratio)
                  + f"  hand {r.peak_hand_force:.1f} N  in-hand slip {r.in_hand_slip * 1000:.1f} mm"
                  + f"  ({r.realtime_factor:.0f}x real time)  log {r.log_path}")
        print(summary["verdict"])
    return 0 if supported else 1


def _plan_and_scene(path):
    """A plan file and the scene it was planned in (checked: see mjcplan.files.planfile.check_scene)."""
    from mjcplan.files.planfile import check_scene, load_plan

    result, scene_path = load_plan(path)
    scene = _saved_scene(scene_path, result.scene_name)
    check_scene(result, scene, path)
    return result, scene


def cmd_replay(args) -> int:
    _check_grip_force(args)
    log = check_output(Path(args.log), "--log") if args.log else None
    result, scene = _plan_and_scene(args.plan)
    remove = tuple(dict.fromkeys(args.remove or ()))  # --remove table --remove table: once
    _check_removable(scene, remove)
    trajectory = result.baseline_trajectory if args.trajectory == "sequential" else result.robot_trajectory
    if trajectory is None:
        raise MjcplanError(f"the plan file has no {args.trajectory} trajectory")
    if log is not None:
        _writable_dir(_parent(log))
    with OutputLock([log] if log is not None else []):
        report = _replay(scene, result, remove, args.torque_limits, log, args.json, trajectory,
                         grasp=args.grasp, grip_force=args.grip_force)
    print(json.dumps(_report_dict(report)) if args.json else
          f"{report.verdict}\npeak |tau|/limit " + " ".join(f"{x:.2f}" for x in report.peak_torque_ratio)
          + (f"\nlog written to {report.log_path}" if report.log_path else ""))
    return 0 if report.ok else 1


def cmd_inspect(args) -> int:
    from mjcplan.files import mcapinspect as inspection

    if args.csv and len(args.logs) != 1:
        raise ParameterError("--csv exports one log at a time")
    outputs = [check_output(Path(output), flag) for output, flag in ((args.plot, "--plot"), (args.csv, "--csv")) if output]
    summaries = [inspection.summarise(p) for p in args.logs]
    for output in outputs:
        _writable_dir(_parent(output))
    if args.plot:
        inspection.plot(args.logs, args.plot)
    if args.csv:
        inspection.export_csv(args.logs[0], args.csv)
    if args.json:
        print(json.dumps(summaries if len(summaries) > 1 else summaries[0]))
    else:
        print("\n\n".join(inspection.format_summary(s) for s in summaries))
        if args.plot:
            print(f"plot written to {args.plot}")
        if args.csv:
            print(f"series written to {args.csv}")
    return 0


def cmd_render(args) -> int:
    from mjcplan.files.render import filmstrip, render_qpos, save_png

    source = Path(args.source)
    out = check_output(Path(args.out), "--out")
    video = out.suffix.lower() == ".mp4"
    if out.suffix.lower() not in (".png", ".mp4"):
        raise ParameterError(f"--out must end in .png (filmstrip) or .mp4 (video), got {out.name}")
    if args.frames < 1:
        raise ParameterError(f"--frames must be >= 1, got {args.frames}")
    if video:
        try:
            import imageio  # noqa: F401
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise MjcplanError("an .mp4 needs the video extra: pip install -e '.[video]' (or write a .png filmstrip)") from None
    _writable_dir(out.parent if str(out.parent) else Path("."))
    if source.suffix == ".mcap":
        from mjcplan.files.mcaplog import read_log

        metadata, messages, _ = read_log(source)
        scene = _saved_scene(metadata.get("scene_path"), metadata.get("scene"))
        if metadata.get("scene_fingerprint", scene.fingerprint) != scene.fingerprint:
            raise MjcplanError(f"{source} was replayed in another scene than {scene.path} (edited since?): replay the plan again")
        qpos_list = []
        for (_, joints), (_, pose) in zip(messages["/joint_states"], messages["/object_pose"]):
            qpos = scene.start_qpos.copy()
            for joint in joints["joints"]:
                qpos[scene.model.joint(joint["name"]).qposadr[0]] = joint["position"]
            p, o = pose["pose"]["position"], pose["pose"]["orientation"]
            qpos[scene.object.qpos_adr : scene.object.qpos_adr + 7] = [p["x"], p["y"], p["z"], o["w"], o["x"], o["y"], o["z"]]
            qpos_list.append(qpos)
    else:
        result, scene = _plan_and_scene(source)
        if result.robot_trajectory is None:
            raise MjcplanError("the plan file has no robot trajectory to render")
        qpos_list = list(result.robot_trajectory.qpos)
    count = len(qpos_list) if video else args.frames
    picks = np.linspace(0, len(qpos_list) - 1, count).round().astype(int)
    frames = [qpos_list[i] for i in picks]
    poses = np.array([q[scene.object.qpos_adr : scene.object.qpos_adr + 3] for q in frames])
    lookat = poses.mean(axis=0)
    lookat[1] *= 0.6
    images = render_qpos(scene.model, frames, lookat, width=640 if video else 480, height=480 if video else 360,
                         distance=2.8, azimuth=65, elevation=-20)
    if video:
        import imageio

        from mjcplan.atomic import atomic_write

        with atomic_write(out) as tmp, imageio.get_writer(tmp, fps=25, codec="libx264", quality=7) as writer:
            for image in images:
                writer.append_data(image)
        print(f"video of {len(images)} frames written to {out}")
        return 0
    save_png(filmstrip(images, columns=min(args.frames, 3)), out)
    print(f"filmstrip of {args.frames} frames written to {out}")
    return 0


def cmd_render_scenes(args) -> int:
    from mjcplan.files.render import filmstrip, render_qpos, save_png
    from mjcplan.scene import load_scene

    folder = _writable_dir(Path(args.out))  # never into the checkout unless asked: --out mjcf/images
    for name in builtin_scenes():
        scene = load_scene(name)
        qs = []
        for pose in (scene.start_pose, scene.goal_pose):
            q = scene.start_qpos.copy()
            q[scene.object.qpos_adr : scene.object.qpos_adr + 7] = pose
            qs.append(q)
        look = 0.5 * (scene.start_pose[:3] + scene.goal_pose[:3])
        look[1] *= 0.6
        distance = 3.4 if scene.object.mass < 3 else 2.4
        save_png(filmstrip(render_qpos(scene.model, qs, look, width=480, height=360, distance=distance, azimuth=65)),
                 folder / f"{scene.name}.png")
        print(f"{folder / (scene.name + '.png')}")
        if args.grasps:
            from mjcplan.grasping.grasps import filter_grasps
            from mjcplan.files.render import render_grasps

            report = filter_grasps(scene)
            checks = [(c.grasp, "feasible") for c in report.candidates]
            checks += [(g, check.status if where == "start" else "feasible") for g, where, check in report.rejected]
            look = scene.start_pose[:3].copy()
            look[1] -= 0.3
            image = render_grasps(scene, checks, scene.start_pose, scene.start_qpos, look,
                                  distance=2.2 if scene.object.mass < 3 else 1.4, azimuth=60, elevation=-35)
            save_png(image, folder / f"grasps_{scene.name}.png")
            print(f"{folder / ('grasps_' + scene.name + '.png')}: {len(report.candidates)} candidates")
    return 0


def cmd_bench(args, rest) -> int:
    if not (ROOT / "benchmarks" / "thickness_table.py").is_file():
        raise MjcplanError("mjcplan bench needs the source checkout (its benchmarks/ folder; cluster workers need only "
                           "the package): run it from a clone installed with pip install -e .")
    sys.path.insert(0, str(ROOT))
    if args.which == "thickness":
        from benchmarks.thickness_table import main as bench_main
    else:
        from benchmarks.components import main as bench_main
    return bench_main(rest)


def cmd_view(args) -> int:
    """dm_control's viewer on the task of a scene (planned first, seed 0) or of a plan file, the plan as its policy."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise MjcplanError("no display to open the viewer on (DISPLAY is not set): 'mjcplan render' draws pictures without one")
    if os.environ.get("MUJOCO_GL") != "glfw" or "PYOPENGL_PLATFORM" in os.environ:
        # ``import mjcplan`` chose EGL (headless rendering) for OpenGL in this process; the window needs GLFW's.
        env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
        argv = ["view", args.source, "--grasp", args.grasp] + (["--grip-force", str(args.grip_force)] if args.grip_force is not None else [])
        sys.stdout.flush()
        sys.stderr.flush()
        os.execve(sys.executable, [sys.executable, "-m", "mjcplan.cli", *argv], dict(env, MUJOCO_GL="glfw"))
    from mjcplan import envs
    from mjcplan.scene import load_scene

    source = Path(args.source)
    if source.suffix == ".npz":
        from mjcplan.files.planfile import load_plan

        result, scene_path = load_plan(source)
        scene = load_scene(scene_path)
    else:
        from mjcplan.planning.pipeline import plan

        scene = load_scene(source)
        result = plan(scene, seed=0)
        if not result.success:
            raise MjcplanError(f"{scene.name}: planning failed: {result.reason}")
    policy = envs.PlanPolicy(scene, result, grasp=args.grasp)
    import warnings

    warnings.filterwarnings("ignore", module="glfw")  # GLFW warns as well as failing (and again at exit): one line says it
    try:
        from dm_control.viewer import application

        app = application.Application(title=f"mjcplan view: {scene.name}", width=1280, height=800)
    except Exception as err:
        raise MjcplanError(f"no display the viewer can open a window on (DISPLAY={os.environ.get('DISPLAY')}): {err}") from None
    app.launch(lambda: envs.load(scene, grasp=args.grasp, time_limit=policy.end_time, grip_force=args.grip_force,
                                 initial_qpos=policy.initial_qpos), policy=policy)
    return 0


def _grasp_args(p):
    p.add_argument("--grasp", default="friction", choices=["friction", "weld"],
                   help="how the hand holds the object in the replay: the fingers by friction (default) or a weld (idealisation)")
    p.add_argument("--grip-force", type=float, default=None, help="grip force per pad in N (default: the robot MJCF's, 30 N)")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    from mjcplan import __version__

    try:
        return version("mjcplan")
    except PackageNotFoundError:  # run from a checkout that is not installed
        return __version__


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
    parser.add_argument("--version", action="version", version=f"mjcplan {_version()}")
    _verbosity(parser, top=True)
    common = argparse.ArgumentParser(add_help=False)
    _verbosity(common)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    demo = sub.add_parser("demo", parents=[common], help="run on tatami_flip with the defaults")
    run = sub.add_parser("run", parents=[common], help="plan, optimise, replay with and without the table")
    run.add_argument("scene", help=SCENE_HELP)
    for p in (demo, run):
        _planning_args(p)
        p.add_argument("--out", default="logs", help="folder for the plan file and the two logs (default logs/)")
        p.add_argument("--remove", default=None,
                       help="the supporting body the comparison removes (default: the body named table; a scene "
                            "without one must name it) or 'none': no comparison")
        p.add_argument("--torque-limits", default="reported", choices=["reported", "enforced"])
        _grasp_args(p)
    plan = sub.add_parser("plan", parents=[common], help="plan only, to a plan file")
    plan.add_argument("scene", help=SCENE_HELP)
    _planning_args(plan)
    plan.add_argument("--out", default=None, help="plan file to write (.npz; default logs/SCENE.plan.npz)")
    replay = sub.add_parser("replay", parents=[common], help="replay a plan file in physics")
    replay.add_argument("plan")
    replay.add_argument("--remove", action="append", help="environment body to remove (repeatable)")
    replay.add_argument("--torque-limits", default="reported", choices=["reported", "enforced"])
    replay.add_argument("--trajectory", default="optimised", choices=["optimised", "sequential"])
    _grasp_args(replay)
    replay.add_argument("--log", default=None, help="MCAP log to write")
    replay.add_argument("--json", action="store_true")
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
    listing = sub.add_parser("scenes", parents=[common], help="the built-in tasks, by name, with their files")
    listing.add_argument("--json", action="store_true")
    scenes = sub.add_parser("render-scenes", parents=[common], help="start/goal pictures of every built-in scene")
    scenes.add_argument("--out", default="scene_images", help="folder (default ./scene_images; the checkout's "
                        "pictures: --out mjcf/images)")
    scenes.add_argument("--grasps", action="store_true", help="also the annotated grasps at the start pose (Fig. 5b colours)")
    bench = sub.add_parser("bench", parents=[common], help="benchmarks: thickness (Table I, --executor local|dask[://ADDRESS]|ray[://ADDRESS]) or components")
    bench.add_argument("which", choices=["thickness", "components"])
    view = sub.add_parser("view", help="dm_control's viewer on a scene (planned first) or a plan file, the plan driving")
    view.add_argument("source", help="scene .xml or plan .npz")
    _grasp_args(view)
    return parser


def _dispatch(argv) -> int:
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if args.command != "bench" and rest:
        parser.parse_args(argv)  # the one-line error for what is not understood
    _configure_logging(args.verbose, args.quiet)
    if args.command == "bench":
        return cmd_bench(args, rest)
    if args.command == "demo":
        args.scene = DEFAULT_SCENE
        return cmd_run(args)
    return {"run": cmd_run, "plan": cmd_plan, "replay": cmd_replay, "inspect": cmd_inspect, "render": cmd_render,
            "render-scenes": cmd_render_scenes, "scenes": cmd_scenes, "view": cmd_view, "check": cmd_check}[args.command](args)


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


if __name__ == "__main__":
    sys.exit(main())
