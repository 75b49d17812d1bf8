"""``mjcplan verify``: a plan replayed in many worlds drawn from the model's uncertainty (Monte Carlo), and
``mjcplan replay PLAN --perturb-seed K``'s trial."""

from __future__ import annotations

import json
import math
from dataclasses import fields
from pathlib import Path

from mjcplan.cli.arguments import (
    check_grip_force,
    check_outputs,
    parent_folder,
    plan_and_scene,
    scene_inputs,
    writable_dir,
)
from mjcplan.cli.progress import progress_bar
from mjcplan.errors import MjcplanError, ParameterError

EXECUTORS = ("local",)
SLIP_HINT_SHARE = 0.1  # of the trials failing on slip before verify suggests the planning margin


def add_uncertainty_args(p) -> None:
    p.add_argument("--uncertainty", action="append", default=[], metavar="FACTOR=VALUE",
                   help="change one range of the standard set (repeatable): a scale factor as LOW,HIGH "
                        "(pad_friction, support_friction, object_friction, mass, grip_force, base_stiffness) or a "
                        "half-width in m or rad (position, yaw, perception_position, perception_yaw)")
    p.add_argument("--no-retarget", action="store_true", help="execute the plan as made (no observation of the object)")


def add_verify_parser(sub, common, scene_help: str) -> None:
    verify = sub.add_parser("verify", parents=[common], help="Monte Carlo replays under model error: success rate, "
                            "failing clauses, worst trials")
    verify.add_argument("source", help=f"a plan file (.npz), or {scene_help} (planned first)")
    verify.add_argument("--trials", type=int, default=50)
    verify.add_argument("--jobs", type=int, default=1, help="worker processes (each loads the scene once)")
    verify.add_argument("--executor", default="local", help="where trials run: local (processes here)")
    verify.add_argument("--seed", type=int, default=0, help="the seed the trials' worlds are drawn from")
    verify.add_argument("--plan-seed", type=int, default=0, help="the planner's seed when SOURCE is a scene")
    verify.add_argument("--out", default=None, help="folder for trials.jsonl, factors.png (and plan.npz); default "
                        "logs/verify_SCENE")
    verify.add_argument("--grip-force", type=float, default=None, help="nominal grip force per pad in N (default the MJCF's)")
    verify.add_argument("--require", type=float, default=0.9, help="exit 1 when the success rate is below this (default 0.9)")
    verify.add_argument("--json", action="store_true")
    add_uncertainty_args(verify)


def uncertainty_from(items):
    """An Uncertainty from ``--uncertainty FACTOR=VALUE`` items (the standard set otherwise)."""
    from mjcplan.envs.uncertainty import SCALE_FACTORS, Uncertainty

    names = [f.name for f in fields(Uncertainty)]
    changes = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or name not in names:
            raise ParameterError(f"--uncertainty {item!r}: give FACTOR=VALUE with FACTOR one of {', '.join(names)}")
        try:
            numbers = [float(v) for v in value.split(",")]
        except ValueError:
            raise ParameterError(f"--uncertainty {item!r}: {value!r} is not a number (or LOW,HIGH)") from None
        if name in SCALE_FACTORS and len(numbers) != 2:
            raise ParameterError(f"--uncertainty {item!r}: {name} is a range of scales LOW,HIGH, e.g. {name}=0.8,1.2")
        if name not in SCALE_FACTORS and len(numbers) != 1:
            raise ParameterError(f"--uncertainty {item!r}: {name} is one half-width, e.g. {name}=0.01")
        changes[name] = tuple(numbers) if name in SCALE_FACTORS else numbers[0]
    return Uncertainty(**changes)


def _source(args):
    """(plan or None, scene, plan file or None): a plan file as saved, or the scene (planned after the outputs
    are checked)."""
    from mjcplan.scene import load_scene

    path = Path(args.source)
    if path.suffix == ".npz":
        plan, scene = plan_and_scene(path)
        return plan, scene, path
    return None, load_scene(args.source), None


def _plan(scene, seed: int):
    from mjcplan.planning.pipeline import plan as make_plan

    result = make_plan(scene, seed=seed)
    if not result.success:
        raise MjcplanError(f"{scene.name}: no plan to verify (seed {seed}): {result.reason}")
    return result


def _check(args) -> None:
    from mjcplan.envs.montecarlo import check_trials

    check_trials(args.trials)
    check_grip_force(args)
    if args.jobs < 1:
        raise ParameterError(f"--jobs {args.jobs}: give at least 1 worker process")
    if args.seed < 0 or args.plan_seed < 0:
        raise ParameterError("--seed and --plan-seed are whole numbers >= 0")
    if args.executor not in EXECUTORS:
        raise ParameterError(f"--executor {args.executor!r}: verify runs its trials in local processes (--jobs N); "
                             "use --executor local")
    if not (0.0 <= args.require <= 1.0):
        raise ParameterError(f"--require {args.require}: a success rate between 0 and 1")


def cmd_verify(args) -> int:
    from mjcplan.envs.montecarlo import verify

    _check(args)
    uncertainty = uncertainty_from(args.uncertainty)
    plan, scene, plan_path = _source(args)
    folder = Path(args.out or f"logs/verify_{scene.name}")
    if folder.exists() and not folder.is_dir():
        raise ParameterError(f"--out '{folder}' is a file: give a folder for the trials and the picture")
    outputs = [(folder / "trials.jsonl", "trials file"), (folder / "factors.png", "picture")]
    outputs += [(folder / "plan.npz", "plan file")] if plan_path is None else []
    inputs = scene_inputs(scene) + ([plan_path] if plan_path is not None else [])
    jsonl, picture, *planned = check_outputs(outputs, inputs)
    writable_dir(folder)
    if plan_path is None:
        from mjcplan.files.planfile import save_plan

        plan, plan_path = _plan(scene, args.plan_seed), planned[0]
        save_plan(plan, scene, plan_path)
    bar = progress_bar(args.trials, f"verify {scene.name}", not args.json)

    def progress(done, total):
        if bar is not None:
            bar.n = done
            bar.refresh()

    try:
        result = verify(scene, plan, uncertainty, trials=args.trials, seed=args.seed, retarget=not args.no_retarget,
                        jobs=args.jobs, jsonl=jsonl, progress=progress, grip_force=args.grip_force)
    finally:
        if bar is not None:
            bar.close()
    from mjcplan.files.factorplot import plot_factors

    plot_factors(result.rows, picture, f"{scene.name}: {result.successes} of {len(result.rows)} trials succeed")
    summary = result.to_dict()
    summary.update(picture=str(picture), plan_file=str(plan_path))
    margin = float(plan.stats.get("grip_margin", 1.0))
    print(json.dumps(summary) if args.json else "\n".join(summary_lines(result, plan_path, args, margin, _scene_ref(scene))))
    return 0 if result.success_rate >= args.require else 1


def _replay_command(plan_path, trial: int, args) -> str:
    extra = "".join(f" --uncertainty {u}" for u in args.uncertainty)
    extra += " --no-retarget" if args.no_retarget else ""
    extra += f" --grip-force {args.grip_force:g}" if args.grip_force is not None else ""
    return f"mjcplan replay {plan_path} --perturb-seed {trial} --seed {args.seed}{extra} --log trial{trial}.mcap"


def _drew(p: dict) -> str:
    scales = ", ".join(f"{name.replace('_', ' ')} x{p[name]:.2f}" for name in
                       ("pad_friction", "support_friction", "object_friction", "mass", "grip_force", "base_stiffness"))
    return (f"{scales}; object {p['dx'] * 1000:+.1f} mm x, {p['dy'] * 1000:+.1f} mm y, {math.degrees(p['dyaw']):+.1f} deg; "
            f"seen {p['perceived_dx'] * 1000:+.1f} / {p['perceived_dy'] * 1000:+.1f} mm, {math.degrees(p['perceived_dyaw']):+.2f} deg off")


def _measured(m: dict) -> str:
    return (f"peak |tau|/limit {max(m['peak_torque_ratio']):.2f}, hand {m['peak_hand_force']:.1f} N of {m['payload_force']:.1f} N, "
            f"slip {m['in_hand_slip_mm']:.1f} mm / {m['in_hand_rotation_deg']:.1f} deg, after rest "
            f"{m['rest_position_error_cm']:.1f} cm / {m['rest_rotation_error_deg']:.1f} deg from the goal, "
            f"grasp landed {m['grasp_offset_mm']:.1f} mm off the plan")


def _scene_ref(scene) -> str:
    """How ``mjcplan run`` names ``scene``: its built-in name, or its file."""
    from mjcplan.tasks import builtin_scenes, scene_path

    builtin = scene.name in builtin_scenes() and scene_path(scene.name).resolve() == Path(scene.path).resolve()
    return scene.name if builtin else str(scene.path)


def margin_hint(result, grip_margin: float, scene_ref: str) -> str | None:
    """A line suggesting the planning margin where slip fails at least ``SLIP_HINT_SHARE`` of the trials of a
    plan made at the full grip (docs/design.md §12: crate_push 39 -> 50 of 50, panel_stand 22 -> 42)."""
    from mjcplan.planning.request import SUGGESTED_GRIP_MARGIN

    slips = result.clause_counts().get("slip", 0)
    if grip_margin < 1.0 or slips < max(2, SLIP_HINT_SHARE * len(result.rows)):
        return None
    return (f"slip failed {slips} of {len(result.rows)} trials: the plan holds near the pads' limit; plan with a margin "
            f"(mjcplan run {scene_ref} --grip-margin {SUGGESTED_GRIP_MARGIN:g}) and verify that plan, if it finds one "
            "(where none holds at the margin it says so and plans as without it: then the grasp, the grip force or "
            "the task must change)")


def summary_lines(result, plan_path, args, grip_margin: float = 1.0, scene_ref: str | None = None) -> list[str]:
    low, high = result.interval
    execution = "the plan as made" if not result.retarget else "re-targeted to the observed object"
    lines = [f"{result.scene_name}: {result.successes} of {len(result.rows)} trials succeed ({100 * result.success_rate:.1f} %, "
             f"95 % Wilson interval {100 * low:.1f}-{100 * high:.1f} %), seed {result.seed}, {execution}"]
    counts = result.clause_counts()
    lines.append("failing clauses: " + (", ".join(f"{c} {n}" for c, n in counts.items()) if counts else "none"))
    for row in result.worst(3) if counts else []:
        lines.append(f"trial {row['trial']}: {', '.join(row['failures'])}: {_measured(row['measured'])}")
        lines.append(f"  drew {_drew(row['perturbation'])}")
        lines.append(f"  replay it: {_replay_command(plan_path, row['trial'], args)}")
    hint = margin_hint(result, grip_margin, scene_ref or result.scene_name)
    lines += [hint] if hint else []
    lines.append(f"trials in {result.jsonl}")
    return lines


def replay_trial(args, result, scene, log) -> int:
    """``mjcplan replay PLAN --perturb-seed K``: trial K of ``verify --seed S`` (its world, its execution)."""
    from mjcplan.envs.montecarlo import run_trial

    if args.perturb_seed < 0 or args.seed < 0:
        raise ParameterError("--perturb-seed and --seed are whole numbers >= 0")
    uncertainty = uncertainty_from(args.uncertainty)
    if log is not None:
        writable_dir(parent_folder(log))
    row = run_trial(scene, result, uncertainty, args.seed, args.perturb_seed, not args.no_retarget, log_path=log,
                    grip_force=args.grip_force)
    if args.json:
        print(json.dumps(row))
    else:
        verdict = "OK" if row["ok"] else "FAIL: " + ", ".join(row["failures"])
        print(f"trial {args.perturb_seed} (seed {args.seed}): {verdict}\n  {_measured(row['measured'])}\n  drew {_drew(row['perturbation'])}"
              + (f"\nlog written to {row['log_path']}" if row["log_path"] else ""))
    return 0 if row["ok"] else 1
