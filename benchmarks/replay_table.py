"""The paper's torque comparisons (Sec. VI.C, Figs. 8-9) for every task, from physics, with a real grasp.

    python -m benchmarks.replay_table [--out benchmarks/results/replay.md] [--tasks tatami_flip ...]

Per task: plan (dynamic thickness, project sampler, seed 0), then replay in MuJoCo with the compliant
base and torque limits *reported* (not saturated), for each grasp model (``friction``: the pads at the
gripper's 30 N; ``weld``: the rigid-attachment idealisation), three ways: the optimised motion with the
table, the same motion without the table, and the sequential-IK motion (no torque constraint) with the
table. Each torque cell is the peak |τ|/limit of a joint; above 1 means the motion needs more than the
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
from .machine import describe

ROOT = Path(__file__).resolve().parents[1]
TASKS = ("tatami_flip", "tatami_unload", "cabinet_lower_table", "cabinet_upright")
GRASPS = ("friction", "weld")


def task_rows(task: str) -> list[dict]:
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
            report = mjcplan.replay(scene, plan, remove=remove, torque_limits="reported", trajectory=trajectory, grasp=grasp)
            rows.append({"task": task, "variant": variant, "trajectory": trajectory_name, "grasp_model": grasp,
                         "peak_torque_ratio": [round(float(r), 4) for r in report.peak_torque_ratio],
                         "in_hand_slip": round(report.in_hand_slip, 5), "in_hand_rotation": round(report.in_hand_rotation, 5),
                         "goal_position_error": round(report.goal_position_error, 5),
                         "goal_rotation_error": round(report.goal_rotation_error, 5),
                         "rest_position_error": round(report.rest_position_error, 5),
                         "rest_rotation_error": round(report.rest_rotation_error, 5),
                         "peak_hand_force": round(report.peak_hand_force, 3),
                         "peak_hand_force_predicted": round(report.peak_hand_force_predicted, 3),
                         "peak_grasp_wrench": [round(float(w), 3) for w in report.peak_grasp_wrench],
                         "verdict": report.verdict, "failures": list(report.failures),
                         "realtime_factor": round(report.realtime_factor, 1)})
    if not baseline.success:
        rows.append({"task": task, "variant": "with_table", "trajectory": "sequential", "verdict": f"sequential IK failed: {baseline.reason}"})
    return rows


def markdown(rows: list[dict]) -> str:
    header = ("| task | grasp | variant | motion | " + " | ".join(f"J{j}" for j in range(1, 8))
              + " | in-hand slip (mm / deg) | hand force (N): measured / planned | goal after hold / after release (cm / deg) | verdict |")
    lines = ["# Replay: peak |τ|/limit per joint, friction grasp and weld, with the table, without it, and without motion optimisation", "",
             f"Machine: {describe()}.", "Command: `python -m benchmarks.replay_table` (torque limits reported, not enforced; "
             "seed 0, dynamic thickness, project sampler). Rows: `replay.jsonl`.", "",
             "`friction`: the fingers hold the object by friction at the gripper's 30 N (the default replay); "
             "`weld`: the rigid-attachment idealisation (any wrench). Verdict clauses: torque, slip (≤ 5 mm / 3°), "
             "payload (≤ 1.05 x 34.3 N), hold and rest (at the goal within 2 cm / 5° after hold and after release).", "",
             header, "|---|---|---|---|" + "---|" * 11]
    for row in rows:
        if "peak_torque_ratio" not in row:
            lines.append(f"| {row['task']} | | | | {row['verdict']} |" + " |" * 10)
            continue
        cells = [f"**{r:.2f}**" if r > 1 else f"{r:.2f}" for r in row["peak_torque_ratio"]]
        verdict = "OK" if not row["failures"] else "FAIL: " + ", ".join(row["failures"])
        lines.append(f"| {row['task']} | {row['grasp_model']} | {row['variant']} | {row['trajectory']} | " + " | ".join(cells)
                     + f" | {row['in_hand_slip'] * 1000:.1f} / {np.degrees(row['in_hand_rotation']):.1f}"
                     + f" | {row['peak_hand_force']:.1f} / {row['peak_hand_force_predicted']:.1f}"
                     + f" | {row['goal_position_error'] * 100:.1f} / {np.degrees(row['goal_rotation_error']):.1f},"
                     + f" {row['rest_position_error'] * 100:.1f} / {np.degrees(row['rest_rotation_error']):.1f} | {verdict} |")
    speeds = [row["realtime_factor"] for row in rows if "realtime_factor" in row]
    if speeds:
        lines += ["", f"Replay speed (no log): median {np.median(speeds):.0f}x real time, slowest {min(speeds):.0f}x.", ""]
    return "\n".join(lines)


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(text)
    os.replace(tmp, path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "replay.md"))
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    args = parser.parse_args(argv)
    rows = []
    for task in args.tasks:
        rows += task_rows(task)
        print(f"{task}: {sum(1 for r in rows if r['task'] == task)} rows", flush=True)
    out = Path(args.out)
    text = markdown(rows)
    print(text)
    _write(out, text)
    _write(out.with_suffix(".jsonl"), "".join(json.dumps(row) + "\n" for row in rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
