"""Component timings: crust classification, the force QP (point force, and with the grasp wrench limit),
and a motion step.

    python -m benchmarks.components [--out benchmarks/results/components.md] [--quick] [--only qp]

Each timing is the median and 95th percentile of single calls (time.perf_counter), after a warm-up;
each is measured in three rounds and the round with the lowest median is reported (as ``timeit``
advises: the other rounds measured the VM's other tenants as well).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import mjcplan
from mjcplan.contacts import ContactSet
from mjcplan.crust import CrustModel, FclCrustModel
from mjcplan.statics import GraspWrenchModel, solve_hand_force

from .machine import describe

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("tatami_flip", "tatami_unload", "cabinet_lower_table", "cabinet_upright")


def _time(fn, args_list, warmup=50, rounds=3):
    for args in args_list[:warmup]:
        fn(*args)
    best = None
    for _ in range(rounds):
        samples = []
        for args in args_list:
            start = time.perf_counter()
            fn(*args)
            samples.append(time.perf_counter() - start)
        samples = np.array(samples) * 1e6
        result = (float(np.median(samples)), float(np.percentile(samples, 95)))
        best = result if best is None or result[0] < best[0] else best
    return best


def _near_poses(scene, rng, count):
    from scipy.spatial.transform import Rotation

    from mjcplan.poses import interpolate, make_pose, rotation

    poses = []
    for _ in range(count):
        base = interpolate(scene.start_pose, scene.goal_pose, rng.uniform())
        rot = Rotation.from_rotvec(rng.normal(scale=0.02, size=3)) * rotation(base)
        poses.append(make_pose(base[:3] + rng.normal(scale=0.01, size=3), rot))
    return poses


def crust_table(count: int) -> list[str]:
    rows = ["| scene | MuJoCo median (µs) | MuJoCo p95 (µs) | FCL median (µs) | FCL p95 (µs) |", "|---|---|---|---|---|"]
    rng = np.random.default_rng(0)
    for name in SCENES:
        scene = mjcplan.load_scene(ROOT / "mjcf" / "scenes" / f"{name}.xml")
        poses = _near_poses(scene, rng, count)
        fast, reference = CrustModel(scene), FclCrustModel(scene)
        mj = _time(fast.classify_unchecked, [(p, 0.015) for p in poses])
        fc = _time(reference.classify, [(p, 0.015) for p in poses[: max(200, count // 5)]])
        rows.append(f"| {name} | {mj[0]:.1f} | {mj[1]:.1f} | {fc[0]:.1f} | {fc[1]:.1f} |")
    return rows


def qp_table(count: int) -> list[str]:
    """Random contact sets (normals within about 17° of up), 2.5 kg, the hand 0.9 m from the CoM; the grasp
    columns add the xArm gripper's two pads (30 N, μ 0.6, 30 x 19 mm, 30 mm plate) at a random TCP rotation."""
    import qpsolvers
    from scipy.spatial.transform import Rotation

    solvers = tuple(s for s in ("daqp", "proxqp", "osqp", "clarabel") if s in qpsolvers.available_solvers)
    grasp_solvers = tuple(s for s in ("daqp", "clarabel") if s in solvers)
    header = [f"{s} median / p95 (µs)" for s in solvers] + [f"{s} + grasp limit median / p95 (µs)" for s in grasp_solvers]
    rows = ["| contacts | " + " | ".join(header) + " | grasp-feasible |", "|---" * (len(header) + 2) + "|"]
    grasp = GraspWrenchModel(30.0, 0.6, (0.015, 0.0095), 0.03)
    rng = np.random.default_rng(1)
    for n in (2, 4, 8, 16):
        problems, rotations = [], []
        for _ in range(count):
            points = rng.uniform(-0.5, 0.5, size=(n, 3)) * [1, 1, 0.1]
            normals = rng.normal(scale=0.3, size=(n, 3)) + [0, 0, 1]
            problems.append((2.5, np.array([0.0, 0.0, 0.05]), ContactSet.from_points(points, normals), np.array([0.9, 0.1, 0.1]), 34.3))
            rotations.append(Rotation.random(random_state=rng.integers(2**31)).as_matrix())
        gripped = [(*p, r) for p, r in zip(problems, rotations)]
        cells = []
        for solver in solvers:
            median, p95 = _time(lambda *a, s=solver: solve_hand_force(*a, solver=s), problems)
            cells.append(f"{median:.0f} / {p95:.0f}")
        for solver in grasp_solvers:
            median, p95 = _time(lambda *a, s=solver: solve_hand_force(*a[:5], solver=s, grasp=grasp, tcp_rotation=a[5]), gripped)
            cells.append(f"{median:.0f} / {p95:.0f}")
        feasible = sum(solve_hand_force(*a[:5], grasp=grasp, tcp_rotation=a[5]).feasible for a in gripped)
        rows.append(f"| {n} | " + " | ".join(cells) + f" | {feasible}/{len(gripped)} |")
    return rows


def motion_table() -> list[str]:
    from mjcplan.motion import optimise_robot_motion
    from mjcplan.pipeline import plan, scene_candidates

    rows = ["| scene | steps | with torque limit: median / p95 (ms) | without: median / p95 (ms) |", "|---|---|---|---|"]
    for name in SCENES:
        scene = mjcplan.load_scene(ROOT / "mjcf" / "scenes" / f"{name}.xml")
        result = plan(scene, thickness="dynamic", seed=0, optimise_motion=False)
        if not result.success:
            rows.append(f"| {name} | no plan: {result.reason} | | |")
            continue
        candidate = next(c for c in scene_candidates(scene) if c.grasp is result.grasp)
        cells = []
        for torque_limit in (True, False):
            trajectory = optimise_robot_motion(scene, candidate, result.object_path, result.hand_forces,
                                               result.hand_torques, torque_limit=torque_limit)
            times = trajectory.step_times * 1000
            cells.append(f"{np.median(times):.2f} / {np.percentile(times, 95):.2f}")
        rows.append(f"| {name} | {len(result.object_path)} | " + " | ".join(cells) + " |")
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "components.md"))
    parser.add_argument("--quick", action="store_true", help="fewer samples (a smoke run)")
    parser.add_argument("--only", nargs="*", choices=("crust", "qp", "motion"), default=("crust", "qp", "motion"),
                        help="time only these sections")
    args = parser.parse_args(argv)
    count = 300 if args.quick else 3000
    import warnings

    warnings.filterwarnings("ignore")
    command = "python -m benchmarks.components" + ("" if len(args.only) == 3 else " --only " + " ".join(args.only))
    lines = [
        "# Component timings",
        "",
        f"Machine: {describe()}.",
        f"Command: `{command}` ({count} samples per row, best of 3 rounds; medians and 95th percentiles of single calls).",
        "",
    ]
    if "crust" in args.only:
        lines += [
            "## Crust classification and contact extraction, per pose (t = 1.5 cm)",
            "",
            "Goal: MuJoCo path ≤ 30 µs median for the box objects.",
            "",
            *crust_table(count),
            "",
        ]
    if "qp" in args.only:
        lines += [
            "## Force QP, per solve (daqp called directly, the others through qpsolvers)",
            "",
            "Goal: ≤ 100 µs median with daqp for up to 8 contacts (point force); with the grasp limit (64 more",
            "constraints, 24 more variables) well under 300 µs for 4 contacts.",
            "",
            *qp_table(count // 3),
            "",
        ]
    if "motion" in args.only:
        lines += [
            "## Robot motion, per path step (mink differential IK until 5 mm / 2 deg)",
            "",
            "Goal: ≤ 1 ms median per step with the torque limit.",
            "",
            *motion_table(),
            "",
        ]
    text = "\n".join(lines)
    print(text)
    out = Path(args.out)
    tmp = out.with_suffix(".tmp")
    tmp.write_text(text)
    tmp.replace(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
