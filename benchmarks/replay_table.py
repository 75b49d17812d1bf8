"""The paper's torque comparisons (Sec. VI.C, Figs. 8-9) for every task, from physics, with a real grasp.

    python -m benchmarks.replay_table [--out benchmarks/results/replay.md] [--tasks tatami_flip ...] [--variants ...]

Per task: plan (dynamic thickness, project sampler, seed 0), then replay in MuJoCo with the compliant
base and torque limits *reported* (not saturated), for each grasp model (``friction``: the pads at the
gripper's 30 N; ``weld``: the rigid-attachment idealisation), three ways: the optimised motion with the
table, the same motion without the table, and the sequential-IK motion (no torque constraint) with the
table. Variant ``payload_1.87kg`` (friction grasp, with the table): the joint limits of the paper's robot with
its hand mounted (:func:`mjcplan.robot.limits.hand_mounted_torque_limits`), the optimised motion made against them
and the sequential IK, both on the same path; ratios are against those limits. Each torque cell is the peak |τ|/limit of a joint; above 1 means the motion needs more than the
joint can give. The verdict is the replay's (torques, in-hand slip, payload, at the goal after hold and
after release). Writes the Markdown table and ``replay.jsonl`` beside it (one row per task x variant x
trajectory x grasp model).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

import mjcplan
from mjcplan.robot.limits import hand_mounted_torque_limits, with_torque_limits
from mjcplan.robot.motion import optimise_robot_motion

from .machine import describe

ROOT = Path(__file__).resolve().parents[1]
TASKS = ("tatami_flip", "tatami_unload", "cabinet_lower_table", "cabinet_upright")
GRASPS = ("friction", "weld")
# The default robot, and the paper's hand-mounted robot (payload 1.87 kg: its torque limits, same path).
VARIANTS = ("default", "payload_1.87kg")


def task_rows(task: str, variants=VARIANTS) -> list[dict]:
    """Every replay row of one task (a planning failure is one row with its reason)."""
    scene = mjcplan.load_scene(ROOT / "mjcf" / "scenes" / f"{task}.xml")
    plan = mjcplan.plan(scene, thickness="dynamic", seed=0, baseline=True)
    if not plan.success:
        return [{"task": task, "verdict": f"planning failed: {plan.reason}"}]
    baseline = plan.baseline_trajectory
    runs = [("with_table", "optimised", (), plan.robot_trajectory), ("without_table", "optimised", ("table",), plan.robot_trajectory)]
    if baseline.success:
        runs.append(("with_table", "sequential", (), baseline))
    rows = []
    for grasp in GRASPS:
        for variant, trajectory_name, remove, trajectory in runs:
            rows.append(_replay_row(scene, plan, variant, trajectory_name, remove, trajectory, grasp))
    if not baseline.success:
        rows.append({"task": task, "variant": "with_table", "trajectory": "sequential", "verdict": f"sequential IK failed: {baseline.reason}"})
    if "payload_1.87kg" in variants:
        rows += _hand_mounted_rows(scene, plan, plan.candidate, baseline)
    return rows


def _hand_mounted_rows(scene, plan, candidate, baseline) -> list[dict]:
    """Variant ``payload_1.87kg`` (:func:`mjcplan.robot.limits.hand_mounted_torque_limits`): the same object path
    and hand forces, the joint limits of the paper's hand-mounted robot; the optimised motion is made again
    against them, the sequential IK (no torque limit) is the default one. Friction grasp, with the table."""
    limited = with_torque_limits(scene, hand_mounted_torque_limits(scene))
    optimised = optimise_robot_motion(limited, candidate, plan.object_path, plan.hand_forces, plan.hand_torques)
    rows = []
    for name, trajectory in (("optimised", optimised), ("sequential", baseline)):
        if trajectory.success:
            rows.append(_replay_row(limited, plan, "payload_1.87kg", name, (), trajectory, "friction"))
        else:
            rows.append({"task": scene.name, "variant": "payload_1.87kg", "trajectory": name,
                         "verdict": f"{name} motion failed: {trajectory.reason}"})
    return rows


# The report's fields a row keeps, in the committed rows' order.
ROW_FIELDS = ("peak_torque_ratio", "in_hand_slip", "in_hand_rotation", "grasp_offset", "grasp_offset_rotation",
              "goal_position_error", "goal_rotation_error", "rest_position_error", "rest_rotation_error",
              "peak_hand_force", "peak_hand_force_predicted", "peak_grasp_wrench", "verdict", "failures", "realtime_factor")


def _replay_row(scene, plan, variant, trajectory_name, remove, trajectory, grasp) -> dict:
    report = mjcplan.replay(scene, plan, remove=remove, torque_limits="reported", trajectory=trajectory, grasp=grasp).to_dict()
    return {"task": scene.name, "variant": variant, "trajectory": trajectory_name, "grasp_model": grasp,
            "torque_limits": [round(float(t), 3) for t in scene.robot.torque_limits], **{k: report[k] for k in ROW_FIELDS}}


def markdown(rows: list[dict]) -> str:
    header = ("| task | grasp | variant | motion | " + " | ".join(f"J{j}" for j in range(1, 8))
              + " | took hold off the plan (mm / deg) | in-hand slip since (mm / deg) | hand force (N): measured / planned | goal after hold / after release (cm / deg) | verdict |")
    lines = ["# Replay: peak |τ|/limit per joint, friction grasp and weld, with the table, without it, and without motion optimisation", "",
             f"Machine: {describe()}.", "Command: `python -m benchmarks.replay_table` (torque limits reported, not enforced; "
             "seed 0, dynamic thickness, project sampler). Rows: `replay.jsonl`.", "",
             "`friction`: the fingers hold the object by friction at the gripper's 30 N (the default replay); "
             "`weld`: the rigid-attachment idealisation (any wrench). Verdict clauses: torque, grasp (the pads took hold "
             "≤ 10 mm / 5° off the planned grasp; the base leans before they close), slip since then (≤ 5 mm / 3°), "
             "payload (≤ 1.05 x 34.3 N), hold and rest (at the goal within 2 cm / 5° after hold and after release).", "",
             header, "|---|---|---|---|" + "---|" * 12]
    for row in rows:
        if "peak_torque_ratio" not in row:
            lines.append(f"| {row['task']} | | {row.get('variant', '')} | {row.get('trajectory', '')} | {row['verdict']} |" + " |" * 11)
            continue
        cells = [f"**{r:.2f}**" if r > 1 else f"{r:.2f}" for r in row["peak_torque_ratio"]]
        verdict = "OK" if not row["failures"] else "FAIL: " + ", ".join(row["failures"])
        lines.append(f"| {row['task']} | {row['grasp_model']} | {row['variant']} | {row['trajectory']} | " + " | ".join(cells)
                     + f" | {row['grasp_offset'] * 1000:.1f} / {np.degrees(row['grasp_offset_rotation']):.1f}"
                     + f" | {row['in_hand_slip'] * 1000:.1f} / {np.degrees(row['in_hand_rotation']):.1f}"
                     + f" | {row['peak_hand_force']:.1f} / {row['peak_hand_force_predicted']:.1f}"
                     + f" | {row['goal_position_error'] * 100:.1f} / {np.degrees(row['goal_rotation_error']):.1f},"
                     + f" {row['rest_position_error'] * 100:.1f} / {np.degrees(row['rest_rotation_error']):.1f} | {verdict} |")
    speeds = [row["realtime_factor"] for row in rows if "realtime_factor" in row]
    if speeds:
        lines += ["", f"Replay speed (no log): median {np.median(speeds):.0f}x real time, slowest {min(speeds):.0f}x.", ""]
    return "\n".join(lines + paper_comparison(rows))


# The paper's Sec. VI.C observations (Figs. 8-9), per tatami task: (without the table, sequential IK).
PAPER_OBSERVATIONS = {
    "tatami_flip": ("joints 5 and 6 exceed their limits", "finishes; torques larger than the optimised ones"),
    "tatami_unload": ("joints 3 and 7 exceed their limits", "fails; joint 6 needs a much larger torque"),
}


def _over(row) -> str:
    """'J3 1.22, J4 1.24' for the joints above their limit, 'none (peak J2 0.92)' otherwise."""
    if row is None:
        return "not run"
    if "peak_torque_ratio" not in row:
        return row["verdict"][:80]
    ratios = row["peak_torque_ratio"]
    over = [f"J{j + 1} {r:.2f}" for j, r in enumerate(ratios) if r > 1.0]
    peak = int(np.argmax(ratios))
    return ", ".join(over) if over else f"none (peak J{peak + 1} {ratios[peak]:.2f})"


def paper_comparison(rows: list[dict]) -> list[str]:
    """A block for the README: the paper's observations beside the rows (joints above 1 by name)."""
    def find(task, variant, trajectory, grasp="friction"):
        return next((r for r in rows if r["task"] == task and r.get("variant") == variant and r.get("trajectory") == trajectory
                     and r.get("grasp_model", grasp) == grasp), None)

    tasks = [t for t in PAPER_OBSERVATIONS if any(r["task"] == t for r in rows)]
    if not tasks:
        return []
    lines = ["", "## For the README: the paper's torque observations beside ours (Figs. 8-9)", "",
             ("Joints whose peak |τ|/limit exceeds 1 in the replay (friction grasp unless marked weld). "
              "`payload_1.87kg`: the same path with the joint limits of the paper's robot with its hand mounted "
              "(`mjcplan.robot.limits.hand_mounted_torque_limits`: the 1.63 kg of hand and mounting that a 3.5 kg arm "
              "rated 1.87 kg with the hand carries, less our 0.80 kg gripper, at each joint's longest lever)."), "",
             "| task | comparison | paper | ours |", "|---|---|---|---|"]
    for task in tasks:
        without, sequential = PAPER_OBSERVATIONS[task]
        lines.append(f"| {task} | without the table (same motion) | {without} | "
                     f"weld: {_over(find(task, 'without_table', 'optimised', 'weld'))}; "
                     f"friction: {_over(find(task, 'without_table', 'optimised'))} |")
        lines.append(f"| {task} | sequential IK, with the table | {sequential} | "
                     f"default limits: {_over(find(task, 'with_table', 'sequential'))} "
                     f"(optimised: {_over(find(task, 'with_table', 'optimised'))}); "
                     f"payload_1.87kg: {_over(find(task, 'payload_1.87kg', 'sequential'))} "
                     f"(optimised: {_over(find(task, 'payload_1.87kg', 'optimised'))}) |")
    return lines + [""]


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(text)
    os.replace(tmp, path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "replay.md"))
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS,
                        help="payload_1.87kg adds the paper's hand-mounted torque limits (default: both)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    rows = []
    for task in args.tasks:
        rows += task_rows(task, args.variants)
        print(f"{task}: {sum(1 for r in rows if r['task'] == task)} rows", flush=True)
    kept = []  # the rows of tasks not run this time stay (the table covers every task run so far)
    if out.with_suffix(".jsonl").is_file():
        kept = [json.loads(line) for line in out.with_suffix(".jsonl").read_text().splitlines() if line.strip()]
    rows = [r for r in kept if r["task"] not in args.tasks] + rows
    rows.sort(key=lambda r: TASKS.index(r["task"]))
    text = markdown(rows)
    print(text)
    _write(out, text)
    _write(out.with_suffix(".jsonl"), "".join(json.dumps(row) + "\n" for row in rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
