"""Commands that plan and replay: ``scenes``, ``check``, ``plan``, ``run`` (and ``demo``), ``replay``."""

from __future__ import annotations

import functools
import json
import logging
from pathlib import Path

from mjcplan.atomic import OutputLock
from mjcplan.cli.arguments import (
    check_grip_force,
    check_outputs,
    check_planning_args,
    check_removable,
    comparison_body,
    parent_folder,
    plan_and_scene,
    scene_inputs,
    thickness_argument,
    writable_dir,
)
from mjcplan.cli.progress import PlanningProgress, progress_bar
from mjcplan.errors import MjcplanError, ParameterError
from mjcplan.tasks import builtin_scenes, mjcf_dir

ROOT = Path(__file__).resolve().parents[2]  # the source checkout, where there is one (benchmarks/)
DEFAULT_SCENE = "tatami_flip"
logger = logging.getLogger("mjcplan")


def _plan(args, scene):
    from mjcplan.planning.pipeline import plan
    from mjcplan.planning.rrt import RRTLimits

    check_planning_args(args)
    bar = PlanningProgress(args.max_time, not args.json)
    try:
        bar.show(stage="grasp filtering")
        result = plan(scene, thickness=thickness_argument(args), sampler=args.sampler, seed=args.seed,
                      limits=RRTLimits(args.max_iterations, 350, args.max_time), progress=bar.rrt, baseline=True,
                      grip_margin=args.grip_margin)
    finally:
        bar.close()
    logger.info("%s: %s in %.1f s, %s grasp(s) tried", scene.name, "planned" if result.success else "failed",
                result.stats.get("time_total", 0.0), result.stats.get("grasps_tried"))
    return result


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
    from mjcplan.files.render import render_check
    from mjcplan.planning.check import DEFAULT_THICKNESS, check_scene, format_check
    from mjcplan.planning.constraints import DYNAMIC
    from mjcplan.planning.request import check_thickness_mode
    from mjcplan.scene import load_scene

    thickness = check_thickness_mode(DEFAULT_THICKNESS if args.thickness is None else args.thickness)
    out = Path(args.out) if args.out else None
    if out is not None and out.suffix.lower() != ".png":
        raise ParameterError(f"--out must end in .png, got {out.name}")
    scene = load_scene(args.scene)
    (out,) = check_outputs([(out, "--out")], scene_inputs(scene))
    if out is not None:
        writable_dir(parent_folder(out))
    with OutputLock([out] if out is not None else []):
        # the probe asks the planner's questions with its crust: the one given, else the planner's default
        result = check_scene(scene, thickness, probe_thickness=DYNAMIC if args.thickness is None else thickness)
        if out is not None:
            from mjcplan.files.render import save_png

            save_png(render_check(scene, result), out)
    if args.json:
        print(json.dumps(dict(result.to_dict(), picture=str(out) if out else None)))
    else:
        if out is not None:
            print(f"picture written to {out}")
        print(format_check(result))  # its last line is the verdict, OK, WARN (exit 0: may plan) or FAIL
    return 0 if result.ok else 1


def cmd_plan(args) -> int:
    from mjcplan.scene import load_scene

    check_planning_args(args)
    scene = load_scene(args.scene)
    # default logs/<scene>.plan.npz, as `run` names it: plans of two scenes never overwrite each other
    out = Path(args.out) if args.out is not None else Path("logs") / f"{scene.name}.plan.npz"
    (out,) = check_outputs([(out, "--out")], scene_inputs(scene))
    writable_dir(parent_folder(out))
    with OutputLock([out]):
        result = _plan(args, scene)
        from mjcplan.files.planfile import save_plan

        summary = result.to_dict()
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
             f"thickness {summary['thickness']}, sampler {summary['sampler']}, seed {summary['seed']}"
             + (f", grip margin {summary['grip_margin']:g}" if summary.get("grip_margin", 1.0) < 1.0 else "")]
    if "margin_search" in summary:
        lines.append(f"no plan with the grip margin ({summary['margin_search']}): planned at the full grip")
    if "predicted_peak_torque_ratio" in summary:
        lines.append("predicted peak |tau|/limit, optimised:     " + " ".join(f"{r:.2f}" for r in summary["predicted_peak_torque_ratio"]))
    if "sequential_ik_peak_torque_ratio" in summary:
        lines.append("predicted peak |tau|/limit, sequential IK: " + " ".join(f"{r:.2f}" for r in summary["sequential_ik_peak_torque_ratio"]))
    return "\n".join(lines)


def _replay(scene, result, remove=(), torque_limits="reported", log_path=None, json_mode=False, trajectory=None,
            grasp="friction", grip_force=None, metadata=None):
    """:func:`mjcplan.replay` with a progress bar (on a terminal, not under ``--json``)."""
    from mjcplan.envs.replaying import replay

    bar = progress_bar(100, f"replay {'without ' + ', '.join(remove) if remove else 'with everything'} ({grasp} grasp)", not json_mode)

    def progress(t, end):
        if bar is not None:
            bar.n = int(100 * t / end)
            bar.refresh()

    try:
        return replay(scene, result, remove=remove, torque_limits=torque_limits, log_path=log_path, progress=progress,
                      trajectory=trajectory, grasp=grasp, grip_force=grip_force,
                      metadata={"scene_fingerprint": scene.fingerprint} if metadata is None else metadata)
    finally:
        if bar is not None:
            bar.close()


def cmd_run(args) -> int:
    from mjcplan.scene import load_scene

    check_planning_args(args)
    check_grip_force(args)
    folder = Path(args.out)
    if folder.exists() and not folder.is_dir():
        raise ParameterError(f"--out '{folder}' is a file: give a folder for the plan file and the two logs")
    scene = load_scene(args.scene)
    removed = comparison_body(scene, args.remove)
    # The logs say what was removed: <scene>_with_<body>.mcap and <scene>_without_<body>.mcap; <scene>.mcap alone
    # without a comparison.
    outputs = [folder / f"{scene.name}.plan.npz"]
    outputs += ([folder / f"{scene.name}_with_{removed}.mcap", folder / f"{scene.name}_without_{removed}.mcap"]
                if removed else [folder / f"{scene.name}.mcap", None])
    check_outputs([(output, "--out") for output in outputs], scene_inputs(scene))
    writable_dir(folder)
    with OutputLock(filter(None, outputs)):
        return _run(args, scene, removed, *outputs)


def _run(args, scene, removed, plan_path, with_log, without_log) -> int:
    result = _plan(args, scene)
    summary = result.to_dict()
    if not result.success:
        print(json.dumps(summary) if args.json else _format_plan(summary))
        return 1
    from mjcplan.files.planfile import save_plan

    save_plan(result, scene, plan_path)
    # With the support, the grasp the user asked for (the real one by default); without it, the paper's
    # comparison: "the robot followed the same motion", held rigidly (weld), so only the torques differ.
    from mjcplan.envs.compare import compare_supports

    comparison = compare_supports(scene, result, removed, grasp=args.grasp, grip_force=args.grip_force,
                                  torque_limits=args.torque_limits, logs=(with_log, without_log),
                                  metadata={"scene_fingerprint": scene.fingerprint},
                                  replay=functools.partial(_replay, json_mode=args.json), jobs=_cores())
    reports, supported = comparison.reports, comparison.ok
    summary["verdict"] = comparison.verdict
    summary["replays"] = [r.to_dict() for r in reports]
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
        print(f"the replays use the nominal model; under model error: mjcplan verify {plan_path}")
        print(summary["verdict"])
    return 0 if supported else 1


def _cores() -> int:
    """The CPUs this process may use (the two replays of a comparison run side by side on two)."""
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def cmd_replay(args) -> int:
    check_grip_force(args)
    result, scene = plan_and_scene(args.plan)
    (log,) = check_outputs([(args.log, "--log")], [args.plan, *scene_inputs(scene)])
    remove = tuple(dict.fromkeys(args.remove or ()))  # --remove table --remove table: once
    check_removable(scene, remove)
    trajectory = result.baseline_trajectory if args.trajectory == "sequential" else result.robot_trajectory
    if trajectory is None:
        raise MjcplanError(f"the plan file has no {args.trajectory} trajectory")
    if args.perturb_seed is not None:
        from mjcplan.cli.verify_commands import replay_trial

        with OutputLock([log] if log is not None else []):
            return replay_trial(args, result, scene, log)
    if log is not None:
        writable_dir(parent_folder(log))
    with OutputLock([log] if log is not None else []):
        report = _replay(scene, result, remove, args.torque_limits, log, args.json, trajectory,
                         grasp=args.grasp, grip_force=args.grip_force)
    print(json.dumps(report.to_dict()) if args.json else
          f"{report.verdict}\npeak |tau|/limit " + " ".join(f"{x:.2f}" for x in report.peak_torque_ratio)
          + (f"\nlog written to {report.log_path}" if report.log_path else ""))
    return 0 if report.ok else 1

