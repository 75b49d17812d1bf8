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
import json
import logging
from pathlib import Path
import numpy as np
from mjcplan.atomic import OutputLock, check_output
from mjcplan.errors import MjcplanError, ParameterError
from mjcplan.tasks import builtin_scenes, mjcf_dir
from mjcplan.cli.progress import _PlanningProgress, _bar
from mjcplan.cli.arguments import (
    _check_grip_force, _check_planning_args, _check_removable, _comparison_body,
    _parent, _plan_and_scene, _thickness, _writable_dir,
)

ROOT = Path(__file__).resolve().parents[2]  # the source checkout, where there is one (benchmarks/)
DEFAULT_SCENE = "tatami_flip"
logger = logging.getLogger("mjcplan")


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
    from mjcplan.planning.request import check_thickness_mode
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

