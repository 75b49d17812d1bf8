"""Component timings: crust classification, the force QP (point force, and with the grasp wrench limit),
the planner's node check per task (classify and the grasp QP against their floors), the command line's
start-up, a motion step, whole plans (cold and warm) and what early-stopping smoothing gives up.

    python -m benchmarks.components [--out benchmarks/results/components.md] [--quick] [--only qp node startup]
                                    [--before CHECKOUT] [--merge]

Each timing is the median and 95th percentile of single calls (time.perf_counter), after a warm-up;
each is measured in three rounds and the round with the lowest median is reported (as ``timeit``
advises: the other rounds measured the VM's other tenants as well).

The plan section writes ``components.json`` beside the markdown: per task ``plan_cold`` (the first
``plan()`` of a new process whose grasp cache (``MJCPLAN_CACHE``) is empty: annotation included),
``rrt_cold``, ``plan_warm`` (a second ``plan()`` on the loaded scene), ``rrt_warm``, each stage's time,
and ``classify_public`` / ``classify_internal`` (s per pose: :func:`mjcplan.classify` against the
planner's ``CrustModel.classify_unchecked``). Each cold/warm pair is the best (lowest cold total) of
``--rounds`` new processes. ``--before CHECKOUT`` measures the same plans with another checkout's code
(its ``mjcplan``), e.g. the commit before a change, for a before/after table.

The node section (a new process with the checkout's code, and one with ``--before``'s) adds ``node`` to
the JSON: per built-in task the contacts at the start pose, ``classify`` (µs, median of single calls of
the public :func:`mjcplan.classify` there) and ``collision_floor`` (µs, ``mj_kinematics`` + ``mj_collision``
alone on the same model and pose), ``qp`` (µs, the median over the grasp-limited force QPs one plan,
seed 0, asked for, replayed call by call), ``qp_daqp`` (µs, the median time inside ``daqp.solve`` in
those calls), ``qp_checks`` and ``qp_feasible``. The start-up section adds ``startup``: the median wall
time (s) of ``python -m mjcplan --help``, ``--version``, ``scenes``, ``python -c "import mjcplan"`` and an
empty ``python -c pass``, each in new processes. The replay and demo sections (``benchmarks/replay_speed.py``)
add ``replay`` (per task: ``mj_step`` alone, ``replay()`` without and with its log, wall and CPU s) and
``demo`` (``mjcplan demo`` cold and warm, s). ``--merge`` with ``--only``: those sections replace their
namesakes in the existing files, which keep the rest (and a line says which run each part comes from).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import mjcplan
from mjcplan.contact.contacts import ContactSet
from mjcplan.contact.crust import CrustModel, FclCrustModel
from mjcplan.contact.grasp_wrench import GraspWrenchModel
from mjcplan.contact.statics import solve_hand_force
from mjcplan.planning.rrt import RRTSettings

from .machine import describe
from .replay_speed import demo_table, replay_table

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
    from mjcplan.planning.pipeline import plan
    from mjcplan.robot.motion import optimise_robot_motion

    rows = ["| scene | steps | with torque limit: median / p95 (ms) | without: median / p95 (ms) |", "|---|---|---|---|"]
    for name in SCENES:
        scene = mjcplan.load_scene(ROOT / "mjcf" / "scenes" / f"{name}.xml")
        result = plan(scene, thickness="dynamic", seed=0, optimise_motion=False)
        if not result.success:
            rows.append(f"| {name} | no plan: {result.reason} | | |")
            continue
        candidate = result.candidate
        cells = []
        for torque_limit in (True, False):
            trajectory = optimise_robot_motion(scene, candidate, result.object_path, result.hand_forces,
                                               result.hand_torques, torque_limit=torque_limit)
            times = trajectory.step_times * 1000
            cells.append(f"{np.median(times):.2f} / {np.percentile(times, 95):.2f}")
        rows.append(f"| {name} | {len(result.object_path)} | " + " | ".join(cells) + " |")
    return rows


# Friction model per task where it is not the default's (kinetic): every task plans kinetically with the
# dynamic thickness since the cabinet to the lower table was re-laid (#14).
PLAN_FRICTION: dict = {}
# Run in a new process (the code of whichever checkout is on its path): one cold plan, one warm plan.
_PLAN_SCRIPT = """
import json, sys, time
import mjcplan
scene = mjcplan.load_scene(sys.argv[1])
out = {}
for label in ("cold", "warm"):
    start = time.perf_counter()
    plan = mjcplan.plan(scene, thickness="dynamic", seed=0, friction=sys.argv[2])
    out[label] = dict(plan.stats, wall=time.perf_counter() - start, success=bool(plan.success),
                      grasp=None if plan.grasp is None else plan.grasp.index, steps=len(plan.object_path))
print(json.dumps(out))
"""


def _plan_process(name: str, checkout: Path) -> dict:
    """One new process with an empty grasp cache: its cold and warm plan of ``name``."""
    with tempfile.TemporaryDirectory(prefix="mjcplan-cold-") as cache:
        env = dict(os.environ, MJCPLAN_CACHE=cache, PYTHONPATH=str(checkout))
        run = subprocess.run([sys.executable, "-c", _PLAN_SCRIPT, str(ROOT / "mjcf" / "scenes" / f"{name}.xml"),
                              PLAN_FRICTION.get(name, "kinetic")], env=env, cwd=checkout, capture_output=True,
                             text=True, timeout=900)
    if run.returncode != 0:
        raise RuntimeError(f"{name}: the plan process failed: {run.stderr.strip().splitlines()[-1:]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def _classify_times(name: str, count: int) -> tuple[float, float]:
    """(public, internal) seconds per pose, best of 5 rounds each, the same poses, interleaved."""
    from mjcplan.contact.crust import crust_model

    scene = mjcplan.load_scene(ROOT / "mjcf" / "scenes" / f"{name}.xml")
    poses = _near_poses(scene, np.random.default_rng(0), count)
    model = crust_model(scene)
    best = [np.inf, np.inf]
    for _ in range(5):
        for k, fn in enumerate((lambda p: mjcplan.classify(scene, p, 0.015), lambda p: model.classify_unchecked(p, 0.015))):
            start = time.perf_counter()
            for pose in poses:
                fn(pose)
            best[k] = min(best[k], (time.perf_counter() - start) / len(poses))
    return best[0], best[1]


def _plan_row(name: str, runs: list[dict]) -> dict:
    best = min(runs, key=lambda r: r["cold"]["wall"])
    row = {"task": name, "friction": PLAN_FRICTION.get(name, "kinetic"), "success": best["cold"]["success"],
           "grasp": best["cold"]["grasp"]}
    for label in ("cold", "warm"):
        stats = best[label]
        row[f"plan_{label}"] = stats["wall"]
        row[f"rrt_{label}"] = stats.get("time_rrt", 0.0)
        row[f"grasps_{label}"] = stats.get("time_grasps", 0.0)
        row[f"motion_{label}"] = stats.get("time_motion", 0.0)
        row[f"smoothing_{label}"] = stats.get("time_smoothing", 0.0)
    return row


def plan_table(count: int, rounds: int, before: Path | None) -> tuple[list[str], list[dict]]:
    rows, lines = [], []
    header = ("| task | friction | plan cold (s) | grasps / RRT / motion (s) | cold / RRT | plan warm (s) | "
              "RRT / motion (s) | warm / RRT | classify public / internal (µs) |")
    lines += [header, "|---" * 9 + "|"]
    for name in SCENES:
        row = _plan_row(name, [_plan_process(name, ROOT) for _ in range(rounds)])
        row["classify_public"], row["classify_internal"] = _classify_times(name, count)
        if before is not None:
            old = _plan_row(name, [_plan_process(name, before) for _ in range(rounds)])
            row["before"] = {k: v for k, v in old.items() if k not in ("task", "friction")}
        rows.append(row)
        lines.append(f"| {name} | {row['friction']} | {row['plan_cold']:.2f} | {row['grasps_cold']:.2f} / {row['rrt_cold']:.2f} / "
                     f"{row['motion_cold']:.2f} | {row['plan_cold'] / max(row['rrt_cold'], 1e-9):.1f}x | {row['plan_warm']:.2f} | "
                     f"{row['rrt_warm']:.2f} / {row['motion_warm']:.2f} | {row['plan_warm'] / max(row['rrt_warm'], 1e-9):.2f}x | "
                     f"{row['classify_public'] * 1e6:.1f} / {row['classify_internal'] * 1e6:.1f} |")
    if before is not None:
        lines += ["", f"Before (`--before {before}`), the same plans with that checkout's code:", "",
                  "| task | plan cold (s) | grasps / RRT / motion (s) | plan warm (s) | RRT / motion (s) |", "|---" * 5 + "|"]
        for row in rows:
            old = row["before"]
            lines.append(f"| {row['task']} | {old['plan_cold']:.2f} | {old['grasps_cold']:.2f} / {old['rrt_cold']:.2f} / "
                         f"{old['motion_cold']:.2f} | {old['plan_warm']:.2f} | {old['rrt_warm']:.2f} / {old['motion_warm']:.2f} |")
    return lines, rows


def smoothing_table(seeds: int) -> tuple[list[str], list[dict]]:
    """The first candidate's RRT per task and seed, smoothed with the default patience and with all
    350 iterations (patience None): path length (the planner's metric) and smoothing time."""
    from mjcplan.planning.pipeline import plan_object_motion, scene_candidates
    from mjcplan.planning.request import PlanningRequest
    from mjcplan.planning.rrt import RRTLimits, RRTSettings
    from mjcplan.planning.space import PoseSpace, rotation_weight

    lines = ["| task | seeds | length, patience (m) | length, 350 iterations (m) | given up | smoothing time: patience / 350 (s) | attempts: patience / 350 |",
             "|---" * 7 + "|"]
    rows = []
    for name in SCENES:
        scene = mjcplan.load_scene(ROOT / "mjcf" / "scenes" / f"{name}.xml")
        candidate = scene_candidates(scene)[0]
        weight = rotation_weight(scene)
        result = {}
        for patience in (RRTSettings().smoothing_patience, None):
            settings = RRTSettings(rotation_weight=weight, steer="screw", smoothing_patience=patience)
            lengths, times, attempts = [], [], []
            for seed in range(seeds):
                request = PlanningRequest("dynamic", "project", PLAN_FRICTION.get(name, "kinetic"), RRTLimits(max_time=30.0), settings)
                rrt, _ = plan_object_motion(scene, candidate, request, np.random.default_rng(seed), 30.0)
                if rrt.success:
                    lengths.append(PoseSpace(rotation_weight=weight).path_length(rrt.path))
                    times.append(rrt.time_smoothing)
                    attempts.append(rrt.smoothing_attempts)
            result[patience] = (lengths, times, attempts)
        (lp, tp, ap), (lf, tf, af) = result[RRTSettings().smoothing_patience], result[None]
        if not lp or len(lp) != len(lf):
            lines.append(f"| {name} | {seeds} | no path for every seed ({len(lp)} / {len(lf)}) | | | | |")
            continue
        row = {"task": name, "seeds": len(lp), "length_patience": float(np.mean(lp)), "length_full": float(np.mean(lf)),
               "given_up": float(np.mean(lp) / np.mean(lf) - 1.0), "time_patience": float(np.mean(tp)),
               "time_full": float(np.mean(tf)), "attempts_patience": float(np.mean(ap)), "attempts_full": float(np.mean(af))}
        rows.append(row)
        lines.append(f"| {name} | {row['seeds']} | {row['length_patience']:.3f} | {row['length_full']:.3f} | "
                     f"{100 * row['given_up']:+.2f} % | {row['time_patience']:.2f} / {row['time_full']:.2f} | "
                     f"{row['attempts_patience']:.0f} / {row['attempts_full']:.0f} |")
    return lines, rows


# Run in a new process with a checkout's code (its own mjcplan): per task, the public classify on the start
# pose and the floor under it (MuJoCo's kinematics and collision alone, same model and pose), and the
# grasp-limited force QP on the checks one plan (seed 0) made, replayed call by call, with the time
# inside daqp.solve apart.
_NODE_SCRIPT = """
import json, sys, time
import numpy as np
import mujoco
import mjcplan
import mjcplan.contact.qp as qp
import mjcplan.planning.constraints as constraints
from mjcplan.contact.crust import classify, crust_model
from mjcplan.contact.statics import solve_hand_force

count, rounds = int(sys.argv[1]), 5
pc = time.perf_counter

def median_us(fn, args):
    best = np.inf
    for _ in range(rounds):
        samples = []
        for a in args:
            start = pc()
            fn(*a)
            samples.append(pc() - start)
        best = min(best, float(np.median(samples)))
    return best * 1e6

out = {}
for name in sys.argv[2:]:
    scene = mjcplan.load_scene(name)
    pose = scene.start_pose.copy()
    state = classify(scene, pose)
    model = crust_model(scene)
    floor = lambda: (mujoco.mj_kinematics(model.model, model.data), mujoco.mj_collision(model.model, model.data))
    row = {"contacts": len(state.contacts), "classify": median_us(lambda: classify(scene, pose), [()] * count),
           "collision_floor": median_us(floor, [()] * count)}
    calls, real = [], constraints.solve_hand_force
    def record(*a, **k):
        if k.get("grasp") is not None:
            calls.append((a, k))
        return real(*a, **k)
    constraints.solve_hand_force = record
    mjcplan.plan(scene, seed=0)
    constraints.solve_hand_force = real
    row["qp"] = median_us(lambda a, k: solve_hand_force(*a, **k), calls)
    inside, solver = [], qp.daqp
    class Timed:
        @staticmethod
        def solve(*a, **k):
            start = pc()
            result = solver.solve(*a, **k)
            inside.append(pc() - start)
            return result
    qp.daqp = Timed
    for a, k in calls:
        solve_hand_force(*a, **k)
    qp.daqp = solver
    row.update(qp_checks=len(calls), qp_daqp=float(np.median(inside)) * 1e6,
               qp_feasible=float(np.mean([solve_hand_force(*a, **k).feasible for a, k in calls])))
    out[name] = row
print(json.dumps(out))
"""


def _node_process(checkout: Path, tasks, count: int) -> dict:
    run = subprocess.run([sys.executable, "-c", _NODE_SCRIPT, str(count), *tasks], cwd=checkout, capture_output=True,
                         text=True, timeout=1800, env=dict(os.environ, PYTHONPATH=str(checkout)))
    if run.returncode != 0:
        raise RuntimeError(f"the node-check process failed: {run.stderr.strip().splitlines()[-1:]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def node_table(count: int, before: Path | None) -> tuple[list[str], dict]:
    """Per task: public classify on the start pose against MuJoCo's own kinematics + collision there, and
    the grasp-limited force QP over one plan's checks (seed 0), the part inside daqp apart."""
    from mjcplan.tasks import builtin_scenes

    tasks = builtin_scenes()
    now = _node_process(ROOT, tasks, count)
    old = _node_process(before, tasks, count) if before is not None else None
    lines = ["| task | contacts | classify (µs) | MuJoCo kinematics + collision (µs) | grasp QP per check (µs) | "
             "inside daqp (µs) | checks | feasible |" + (" before: classify / QP (µs) |" if old else ""),
             "|---" * (8 + bool(old)) + "|"]
    for name in tasks:
        r = now[name]
        line = (f"| {name} | {r['contacts']} | {r['classify']:.1f} | {r['collision_floor']:.1f} | {r['qp']:.0f} | "
                f"{r['qp_daqp']:.0f} | {r['qp_checks']} | {100 * r['qp_feasible']:.0f} % |")
        if old:
            line += f" {old[name]['classify']:.1f} / {old[name]['qp']:.0f} |"
        lines.append(line)
    return lines, {"now": now, **({"before": old} if old else {})}


STARTUP_COMMANDS = {"mjcplan --help": ["-m", "mjcplan", "--help"], "mjcplan --version": ["-m", "mjcplan", "--version"],
                    "mjcplan scenes": ["-m", "mjcplan", "scenes"], "import mjcplan": ["-c", "import mjcplan"],
                    "python (nothing)": ["-c", "pass"]}


def _startup_times(checkout: Path, runs: int) -> dict:
    """Median wall time of each command in new processes, after one run that compiles the bytecode (as an
    install does; the environment's PYTHONDONTWRITEBYTECODE is dropped for these)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPATH"] = str(checkout)
    out = {}
    for label, args in STARTUP_COMMANDS.items():
        command = [sys.executable, *args]
        subprocess.run(command, env=env, cwd=tempfile.gettempdir(), capture_output=True, check=True, timeout=120)
        times = []
        for _ in range(runs):
            start = time.perf_counter()
            subprocess.run(command, env=env, cwd=tempfile.gettempdir(), capture_output=True, check=True, timeout=120)
            times.append(time.perf_counter() - start)
        out[label] = float(np.median(times))
    return out


def startup_table(runs: int, before: Path | None) -> tuple[list[str], dict]:
    now = _startup_times(ROOT, runs)
    old = _startup_times(before, runs) if before is not None else None
    lines = ["| command | median (s) |" + (" before (s) |" if old else ""), "|---|---|" + ("---|" if old else "")]
    lines += [f"| `{label}` | {now[label]:.3f} |" + (f" {old[label]:.3f} |" if old else "")
              for label in STARTUP_COMMANDS]
    return lines, {"runs": runs, "now": now, **({"before": old} if old else {})}


SECTIONS = ("crust", "qp", "node", "startup", "replay", "demo", "motion", "plan", "smoothing")


def _arguments(argv):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "components.md"))
    parser.add_argument("--quick", action="store_true", help="fewer samples (a smoke run)")
    parser.add_argument("--only", nargs="*", choices=SECTIONS, default=SECTIONS, help="time only these sections")
    parser.add_argument("--rounds", type=int, default=3, help="new processes per task for the plan timings (best kept)")
    parser.add_argument("--before", type=Path, default=None,
                        help="another checkout whose code the plan, node-check and start-up timings are repeated with "
                             "(before/after tables)")
    parser.add_argument("--merge", action="store_true",
                        help="with --only: replace (or add) only these sections in the existing --out files")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    if args.before is not None and not (args.before / "mjcplan" / "__init__.py").is_file():
        parser.error(f"--before {args.before}: not a checkout (no mjcplan/__init__.py in it)")
    return args


def _section(title: str, goal: list[str], rows: list[str]) -> list[str]:
    return [f"## {title}", "", *goal, "", *rows, ""]


def _micro_sections(args, count: int) -> list[str]:
    """The per-call timings: crust, force QP, robot-motion step."""
    lines = []
    if "crust" in args.only:
        lines += _section("Crust classification and contact extraction, per pose (t = 1.5 cm)",
                          ["Goal: MuJoCo path ≤ 30 µs median for the box objects."], crust_table(count))
    if "qp" in args.only:
        lines += _section("Force QP, per solve (daqp called directly, the others through qpsolvers)",
                          ["Goal: ≤ 100 µs median with daqp for up to 8 contacts (point force); with the grasp limit (64 more",
                           "constraints, 24 more variables) well under 300 µs for 4 contacts."], qp_table(count // 3))
    if "motion" in args.only:
        lines += _section("Robot motion, per path step (mink differential IK until 5 mm / 2 deg)",
                          ["Goal: ≤ 1 ms median per step with the torque limit."], motion_table())
    return lines


def _node_sections(args, count: int, report: dict) -> list[str]:
    """The node check at its floor (per task) and the command line's start-up (both also go to the JSON report)."""
    lines = []
    if "node" in args.only:
        table, report["node"] = node_table(count, args.before)
        lines += _section("The planner's node check, per task (public classify on the start pose; the grasp-limited "
                          "force QP over one plan's checks, seed 0)",
                          ["Goals: classify <= 25 µs median on every start pose (MuJoCo's kinematics + collision alone",
                           "beside it: the floor); the grasp QP <= 100 µs median over a plan's checks (the time inside",
                           "daqp.solve beside it: the floor; an infeasible check asks daqp twice)."], table)
    if "startup" in args.only:
        table, report["startup"] = startup_table(5 if args.quick else 15, args.before)
        lines += _section("Command-line start-up: a new process each run",
                          ["Goals: `mjcplan --help` and `mjcplan scenes` under 0.3 s, `import mjcplan` under 0.5 s",
                           "(`python -m mjcplan`, bytecode compiled; median of the runs)."], table)
    return lines


def _replay_sections(args, report: dict) -> list[str]:
    """The replay against mj_step alone per task, and the demo end to end (both also go to the JSON report)."""
    lines = []
    rounds = 1 if args.quick else 3
    if "replay" in args.only:
        table, report["replay"] = replay_table(rounds, args.before, ROOT)
        lines += _section("The replay against MuJoCo stepping alone, per task (seed-0 plans; the same model, first "
                          "state, controls and number of steps)",
                          ["Goal: the replay (policy, measurements every step, report; no log) within 2x of `mj_step`",
                           "alone. Best of the rounds, interleaved; the log's own cost is the difference of the two replays."],
                          table)
    if "demo" in args.only:
        table, report["demo"] = demo_table(rounds, args.before, ROOT)
        lines += _section("`mjcplan demo` end to end: a new process, cold (empty grasp cache) and warm",
                          ["Goal: cold under 4 s. Best of the rounds."], table)
    return lines


def _plan_sections(args, count: int, report: dict) -> list[str]:
    """The whole-plan timings and the smoothing comparison (both also go to the JSON report)."""
    lines = []
    if "plan" in args.only:
        table, report["tasks"] = plan_table(count, 1 if args.quick else args.rounds, args.before)
        lines += _section("Whole plans: cold (a new process, empty grasp cache) and warm (a second plan of the loaded scene)",
                          ["Dynamic thickness, project sampler, seed 0; best of the rounds by cold time. Goals: cold <= 3x its",
                           "own RRT time, warm <= 1.5x; classify() within 1.3x of the planner's internal call."], table)
    if "smoothing" in args.only:
        table, report["smoothing"] = smoothing_table(2 if args.quick else 4)
        lines += _section(f"Smoothing: stopping after {RRTSettings().smoothing_patience} attempts in a row without a shortcut, against all 350",
                          ["The first candidate grasp's RRT per task, seeds 0.., the same search; the path length in the planner's",
                           "metric (|dp| + rotation weight x angle, summed over the path)."], table)
        report["smoothing_patience"] = RRTSettings().smoothing_patience
    return lines


def _commit(checkout: Path) -> str:
    """The checkout's commit (short hash, '+' when it has uncommitted changes), or 'no git'."""
    run = subprocess.run(["git", "-C", str(checkout), "describe", "--always", "--dirty=+"], capture_output=True, text=True)
    return run.stdout.strip() if run.returncode == 0 else "no git"


def _write(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def _merged(path: Path, header: list[str], body: list[str], note: str) -> str:
    """With ``--only`` (and ``--merge``): the file at ``path`` with the sections of ``body`` replaced (by title) or
    added, and a line saying which run they come from; the header (machine, command) of the earlier run kept."""
    old = path.read_text().split("\n## ") if path.is_file() else []
    if not old:
        return "\n".join(header + body)
    preamble, sections = old[0].rstrip("\n").split("\n"), {part.split("\n", 1)[0]: part for part in old[1:]}
    for part in "\n".join(body).split("## ")[1:]:
        title = part.split("\n", 1)[0]
        sections[title] = part.rstrip("\n") + "\n"
    preamble = [line for line in preamble if not line.startswith(f"Sections {note.split(':', 1)[0]}")]
    return "\n".join(preamble + [note, ""]) + "\n" + "\n## ".join([""] + [p.rstrip("\n") + "\n" for p in sections.values()])[1:]


def main(argv=None) -> int:
    args = _arguments(argv)
    count = 300 if args.quick else 3000
    import warnings

    warnings.filterwarnings("ignore")
    command = "python -m benchmarks.components" + ("" if len(args.only) == len(SECTIONS) else " --only " + " ".join(args.only))
    command += "" if args.before is None else f" --before {args.before}"
    command += (" --quick" if args.quick else "") + (" --merge" if args.merge else "")
    checkouts = f"this checkout at {_commit(ROOT)}" + ("" if args.before is None else f", --before at {_commit(args.before)}")
    load = f"load average {os.getloadavg()[0]:.2f} at the start"
    header = ["# Component timings", "", f"Machine: {describe()}.",
              f"Command: `{command}` ({checkouts}; {count} samples per row, best of 3 rounds; medians and 95th "
              f"percentiles of single calls; {load}).", ""]
    report = {"machine": describe(), "command": command, "checkouts": checkouts, "load": os.getloadavg()[0]}
    lines = (_micro_sections(args, count) + _node_sections(args, count, report) + _replay_sections(args, report)
             + _plan_sections(args, count, report))
    out = Path(args.out)
    if {"node", "startup", "replay", "demo", "plan", "smoothing"} & set(args.only):
        json_path = out.with_suffix(".json")
        merged = json.loads(json_path.read_text()) if args.merge and json_path.is_file() else {}
        if args.merge:
            merged.setdefault("runs", {})[" ".join(args.only)] = {k: report.pop(k) for k in ("machine", "command", "checkouts", "load")}
        _write(json_path, json.dumps({**merged, **report}, indent=1))
    note = (f"Sections {', '.join(args.only)}: `{command}` ({checkouts}; {load}), machine as above."
            if args.merge else "")
    text = _merged(out, header, lines, note) if args.merge else "\n".join(header + lines)
    print("\n".join(header + lines))
    _write(out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
