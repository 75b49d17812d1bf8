"""How many grasp candidates the real grip leaves each task, and whether the task still plans.

    python -m benchmarks.grasp_feasibility [--scenes tatami_flip ...] [--no-plan] [--max-time 100] [--pad-friction 0.6]

For every candidate of ``candidate_grasps`` (reachable without collision at start and goal), the force QP
at the start, the goal and the three probe poses of grasp scoring (10/50/90 % of the screw motion,
lowered onto the environment), with the crust thickness the dynamic mode gives there: once with the
paper's point force, once with the gripper's grasp wrench limit (:class:`mjcplan.contact.grasp_wrench.GraspWrenchModel`).
Then ``mjcplan.plan(scene, seed=0)`` (dynamic thickness, project sampler, robot motion) with the grasp limit.
``--pad-friction`` asks what-if with another pad friction than the MJCF's.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import time
import warnings
from pathlib import Path

import mjcplan
from mjcplan.contact.compliance import dynamic_thickness
from mjcplan.contact.crust import classify
from mjcplan.contact.statics import min_hand_force
from mjcplan.grasping.probes import probe_poses

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("tatami_flip", "tatami_unload", "cabinet_lower_table", "cabinet_upright")


def _force(scene, grasp, pose, gripped: bool):
    tcp = grasp.tcp_pose(pose)
    state = classify(scene, pose, max(dynamic_thickness(scene, tcp[:3]), 1e-3))
    if gripped:
        return min_hand_force(scene, pose, state.contacts, grasp_in_object=grasp.tcp_in_object,
                              grasp_width=grasp.width, grasp_depth=grasp.depth)
    return min_hand_force(scene, pose, state.contacts, tcp[:3])


def _short(reason: str) -> str:
    return reason.split(":")[0] if reason else "ok"


def scene_rows(name: str, plan: bool, max_time: float, pad_friction: float | None = None) -> list[str]:
    scene = mjcplan.load_scene(ROOT / "mjcf" / "scenes" / f"{name}.xml")
    if pad_friction is not None:
        scene = dataclasses.replace(scene, robot=dataclasses.replace(scene.robot, pad_friction=pad_friction))
    candidates = mjcplan.candidate_grasps(scene)
    probes = probe_poses(scene)
    poses = {"start": scene.start_pose, "goal": scene.goal_pose, **{f"probe{i + 1}": p for i, p in enumerate(probes)}}
    rows = []
    for gripped in (False, True):
        keep_ends = keep_all = 0
        reasons = collections.Counter()
        for candidate in candidates:
            results = {label: _force(scene, candidate.grasp, pose, gripped) for label, pose in poses.items()}
            ends = results["start"].feasible and results["goal"].feasible
            keep_ends += ends
            keep_all += ends and all(r.feasible for r in results.values())
            for label, result in results.items():
                if not result.feasible:
                    reasons[f"{label}: {_short(result.reason)}"] += 1
        mode = "grasp limit" if gripped else "point force"
        worst = "; ".join(f"{k} ×{v}" for k, v in reasons.most_common(3)) or "-"
        rows.append(f"| {name} | {mode} | {len(candidates)} | {keep_ends} | {keep_all} | {worst} |")
    if plan:
        t0 = time.perf_counter()
        result = mjcplan.plan(scene, seed=0, limits=mjcplan.RRTLimits(max_time=max_time))
        elapsed = time.perf_counter() - t0
        outcome = "success" if result.success else f"FAIL: {result.reason}"
        rows.append(f"| {name} | plan(seed=0) | {result.stats.get('grasps_tried', 0)} grasps tried | {elapsed:.0f} s | | {outcome} |")
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", nargs="*", default=list(SCENES))
    parser.add_argument("--no-plan", action="store_true")
    parser.add_argument("--max-time", type=float, default=100.0, help="the planner's time limit per scene (s)")
    parser.add_argument("--pad-friction", type=float, default=None, help="override the MJCF's pad friction")
    args = parser.parse_args(argv)
    warnings.filterwarnings("ignore")
    print("| scene | mode | candidates | start+goal feasible | + all 3 probes | most common failures |")
    print("|---|---|---|---|---|---|")
    for name in args.scenes:
        for row in scene_rows(name, not args.no_plan, args.max_time, args.pad_friction):
            print(row, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
