"""The paper's torque comparisons (Sec. VI.C, Figs. 8-9) for every task, from physics.

    python -m benchmarks.replay_table [--out benchmarks/results/replay.md]

Per task: plan (dynamic thickness, project sampler, seed 0), then replay in MuJoCo with the compliant
base and torque limits *reported* (not saturated) three ways: the optimised motion with the table, the
same motion without the table, and the sequential-IK motion (no torque constraint) with the table. Each
cell is the peak |τ|/limit of a joint; above 1 means the motion needs more than the joint can give.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

import mjcplan
from mjcplan.motion import optimise_robot_motion
from mjcplan.pipeline import scene_candidates

from .machine import describe

ROOT = Path(__file__).resolve().parents[1]
TASKS = ("tatami_flip", "tatami_unload", "cabinet_lower_table", "cabinet_upright")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "replay.md"))
    args = parser.parse_args(argv)
    header = "| task | variant | " + " | ".join(f"J{j}" for j in range(1, 8)) + " | peak hand force (N): measured / planned | object at goal (cm / deg) | real time |"
    lines = ["# Replay: peak |τ|/limit per joint, with the table, without it, and without motion optimisation", "",
             f"Machine: {describe()}.", "Command: `python -m benchmarks.replay_table` (torque limits reported, not enforced).", "",
             header, "|---|---|" + "---|" * 10]
    speeds = []
    for task in TASKS:
        scene = mjcplan.load_scene(ROOT / "mjcf" / "scenes" / f"{task}.xml")
        plan = mjcplan.plan(scene, thickness="dynamic", seed=0)
        if not plan.success:
            lines.append(f"| {task} | planning failed: {plan.reason} |" + " |" * 10)
            continue
        candidate = next(c for c in scene_candidates(scene) if c.grasp is plan.grasp)
        baseline = optimise_robot_motion(scene, candidate, plan.object_path, plan.hand_forces, plan.hand_torques, torque_limit=False)
        runs = [("optimised, with table", (), None), ("optimised, without table", ("table",), None)]
        if baseline.success:
            runs.append(("sequential IK, with table", (), baseline))
        for label, remove, trajectory in runs:
            report = mjcplan.replay(scene, plan, remove=remove, torque_limits="reported", trajectory=trajectory,
                                    log_path=ROOT / "logs" / f"bench_{task}_{label.replace(', ', '_').replace(' ', '_')}.mcap")
            speeds.append(report.realtime_factor)
            cells = [f"**{r:.2f}**" if r > 1 else f"{r:.2f}" for r in report.peak_torque_ratio]
            lines.append(f"| {task} | {label} | " + " | ".join(cells) + f" | {report.peak_hand_force:.1f} / {report.peak_hand_force_predicted:.1f} | "
                         f"{report.goal_position_error * 100:.1f} / {np.degrees(report.goal_rotation_error):.1f} | {report.realtime_factor:.0f}x |")
        if not baseline.success:
            lines.append(f"| {task} | sequential IK | failed: {baseline.reason} |" + " |" * 9)
    lines += ["", f"Replay speed with logging (25 Hz MCAP): median {np.median(speeds):.0f}x real time, slowest {min(speeds):.0f}x.", ""]
    text = "\n".join(lines)
    print(text)
    out = Path(args.out)
    tmp = out.with_suffix(".tmp")
    tmp.write_text(text)
    os.replace(tmp, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
