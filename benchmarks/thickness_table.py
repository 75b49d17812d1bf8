"""The paper's Table I: object-motion planning time and success rate against the crust thickness.

    python -m benchmarks.thickness_table [--jobs 2] [--trials 10] [--quick] [--out benchmarks/results]
    mjcplan bench thickness ...        (the same)

Every trial is a pure function of its :class:`TrialSpec` (task, thickness, sampler, seed, limits) that
returns one row, so the executor is pluggable: local processes here (``--jobs``), any ``Executor``-like
object with ``submit`` (Ray's or Dask's) elsewhere, without touching :func:`run_trial`.

A trial is what Table I measures: the object-motion RRT of ``mjcplan.plan`` for the scene's best grasp
candidate (the grasp loop and the robot-motion stage are not part of the table), with the paper's
limits (10000 iterations, 350 smoothing iterations, 100 s). Its time is the RRT's (search + smoothing);
the grasp filtering, done once per scene and process, is not counted.

Rows go to ``thickness_table.jsonl`` as they finish (one JSON object per line); a rerun skips the trials
already there, so an interrupted run resumes. ``thickness_table.md`` and ``thickness_table.png`` are made
from all rows present.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TASKS = ("tatami_flip", "tatami_unload", "cabinet_lower_table", "cabinet_upright")
THICKNESSES = ("0.005", "0.015", "0.03", "dynamic")
SAMPLERS = ("uniform", "project")
# The paper's Table I (time in s / success in %); the cabinet tasks are reported only as solved.
PAPER = {
    "tatami_flip": {"0.005": (None, 0), "0.015": (6.34, 80), "0.03": (5.82, 90), "dynamic": (6.29, 90)},
    "tatami_unload": {"0.005": (8.39, 20), "0.015": (5.81, 40), "0.03": (2.40, 60), "dynamic": (2.92, 50)},
}
PAPER_DYNAMIC_RANGE = {"tatami_flip": "2.60-3.35 cm, avg 3.00", "tatami_unload": "1.91-2.38 cm, avg 2.09"}


@dataclass(frozen=True)
class TrialSpec:
    task: str
    thickness: str  # metres as text, or "dynamic"
    sampler: str
    seed: int
    max_iterations: int = 10000
    smoothing_iterations: int = 350
    max_time: float = 100.0

    @property
    def key(self) -> tuple:
        return (self.task, self.thickness, self.sampler, self.seed)


_SCENES: dict = {}


def run_trial(spec: TrialSpec) -> dict:
    """One planning attempt -> one complete row (never raises for a planning failure)."""
    import mjcplan
    from mjcplan.pipeline import scene_candidates

    if spec.task not in _SCENES:
        _SCENES[spec.task] = mjcplan.load_scene(ROOT / "mjcf" / "scenes" / f"{spec.task}.xml")
    scene = _SCENES[spec.task]
    scene_candidates(scene)  # grasp filtering: once per process, not timed
    limits = mjcplan.RRTLimits(spec.max_iterations, spec.smoothing_iterations, spec.max_time)
    thickness = spec.thickness if spec.thickness == "dynamic" else float(spec.thickness)
    start = time.perf_counter()
    plan = mjcplan.plan(scene, thickness=thickness, sampler=spec.sampler, seed=spec.seed, limits=limits,
                        optimise_motion=False, max_grasps=1)
    wall = time.perf_counter() - start
    path = plan.object_path
    length = float(np.linalg.norm(np.diff(path[:, :3], axis=0), axis=1).sum()) if len(path) > 1 else 0.0
    thick = plan.thicknesses
    outcome = plan.grasp_outcomes[0] if plan.grasp_outcomes else {}
    return {
        **asdict(spec),
        "success": bool(plan.success),
        "time": float(plan.stats.get("time_rrt", wall)),
        "wall_time": wall,
        "iterations": int(outcome.get("iterations") or 0),
        "nodes": int(outcome.get("nodes") or 0),
        "path_length": length,
        "path_steps": int(len(path)),
        "thickness_min": float(thick.min()) if len(thick) else None,
        "thickness_max": float(thick.max()) if len(thick) else None,
        "thickness_mean": float(thick.mean()) if len(thick) else None,
        "reason": plan.reason,
    }


def specs(tasks, thicknesses, samplers, trials, limits) -> list[TrialSpec]:
    return [TrialSpec(task, th, sampler, seed, *limits) for task in tasks for th in thicknesses
            for sampler in samplers for seed in range(trials)]


def load_rows(path: Path) -> list[dict]:
    rows = []
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                continue  # a line cut by an interruption: that trial runs again
    return rows


def run(all_specs, jsonl: Path, jobs: int = 1, executor=None, progress=True) -> list[dict]:
    """Run the trials not yet in ``jsonl``, appending each row as it completes."""
    done = {(r["task"], r["thickness"], r["sampler"], r["seed"]) for r in load_rows(jsonl)}
    todo = [s for s in all_specs if s.key not in done]
    jsonl.parent.mkdir(parents=True, exist_ok=True)
    bar = None
    if progress and todo:
        try:
            from tqdm import tqdm

            bar = tqdm(total=len(todo), desc="trials", file=sys.stderr, disable=not sys.stderr.isatty())
        except ImportError:
            bar = None
    own = executor is None
    if own:
        executor = ProcessPoolExecutor(max_workers=jobs) if jobs > 1 else None
    try:
        with open(jsonl, "a") as out:
            if executor is None:
                results = (run_trial(s) for s in todo)
            else:
                futures = [executor.submit(run_trial, s) for s in todo]
                results = (f.result() for f in as_completed(futures))
            for row in results:
                out.write(json.dumps(row) + "\n")
                out.flush()
                if bar is not None:
                    bar.update(1)
                elif progress:
                    print(f"{row['task']} {row['thickness']} {row['sampler']} seed {row['seed']}: "
                          f"{'ok' if row['success'] else 'failed'} {row['time']:.2f} s", file=sys.stderr)
    finally:
        if own and executor is not None:
            executor.shutdown()
        if bar is not None:
            bar.close()
    return load_rows(jsonl)


def _cell(rows):
    if not rows:
        return "–"
    ok = [r for r in rows if r["success"]]
    rate = 100.0 * len(ok) / len(rows)
    median = f"{np.median([r['time'] for r in ok]):.2f}" if ok else "–"
    return f"{median} / {rate:.0f}% ({len(ok)}/{len(rows)})"


def table(rows: list[dict], machine: str, wall: float | None) -> str:
    tasks = [t for t in TASKS if any(r["task"] == t for r in rows)]
    thicknesses = [t for t in THICKNESSES if any(r["thickness"] == t for r in rows)]
    head = "| task | planner | " + " | ".join(("dynamic" if t == "dynamic" else f"{float(t) * 100:g} cm") for t in thicknesses) + " |"
    lines = [
        "# Table I: object-motion planning time and success rate vs crust thickness",
        "",
        f"Machine: {machine}." + (f" Wall time of the run: {wall / 60:.1f} min." if wall else ""),
        "Command: `python -m benchmarks.thickness_table --jobs 2` (raw rows: `thickness_table.jsonl`).",
        "",
        "Cells: median planning time of the successful trials (s) / success rate (successes/trials). The paper's",
        "cells are its averages over ten attempts. Limits: the paper's (10000 iterations, 350 smoothing",
        "iterations, 100 s); each trial plans for the scene's best grasp candidate.",
        "",
        head,
        "|---|---|" + "---|" * len(thicknesses),
    ]
    for task in tasks:
        if task in PAPER:
            cells = []
            for t in thicknesses:
                time_s, rate = PAPER[task].get(t, (None, None))
                cells.append("–" if rate is None else f"{'–' if time_s is None else f'{time_s:.2f}'} / {rate}%")
            lines.append(f"| {task} | paper | " + " | ".join(cells) + " |")
        for sampler in SAMPLERS:
            cells = [_cell([r for r in rows if r["task"] == task and r["thickness"] == t and r["sampler"] == sampler]) for t in thicknesses]
            if any(c != "–" for c in cells):
                lines.append(f"| {task} | {sampler} | " + " | ".join(cells) + " |")
    lines += ["", "Dynamic thickness seen along the successful paths (min-max, mean):", ""]
    for task in tasks:
        for sampler in SAMPLERS:
            dyn = [r for r in rows if r["task"] == task and r["thickness"] == "dynamic" and r["sampler"] == sampler and r["success"]]
            if dyn:
                low = min(r["thickness_min"] for r in dyn) * 100
                high = max(r["thickness_max"] for r in dyn) * 100
                mean = np.mean([r["thickness_mean"] for r in dyn]) * 100
                paper = f" (paper: {PAPER_DYNAMIC_RANGE[task]})" if task in PAPER_DYNAMIC_RANGE else ""
                lines.append(f"- {task}, {sampler}: {low:.2f}-{high:.2f} cm, avg {mean:.2f}{paper}")
    failures = {}
    for r in rows:
        if not r["success"]:
            failures.setdefault((r["task"], r["sampler"]), []).append(r["reason"].split(";")[0][:90])
    if failures:
        lines += ["", "Typical failure reasons:", ""]
        for (task, sampler), reasons in sorted(failures.items()):
            lines.append(f"- {task}, {sampler} ({len(reasons)} failures): {max(set(reasons), key=reasons.count)}")
    return "\n".join(lines) + "\n"


def figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = [t for t in TASKS if any(r["task"] == t for r in rows)]
    fig, axes = plt.subplots(2, len(tasks), figsize=(4 * len(tasks), 6), squeeze=False)
    labels = list(THICKNESSES)
    x = np.arange(len(labels))
    for col, task in enumerate(tasks):
        for sampler, marker in (("uniform", "s"), ("project", "o")):
            rates, times = [], []
            for t in labels:
                sel = [r for r in rows if r["task"] == task and r["thickness"] == t and r["sampler"] == sampler]
                ok = [r["time"] for r in sel if r["success"]]
                rates.append(100 * len(ok) / len(sel) if sel else np.nan)
                times.append(np.median(ok) if ok else np.nan)
            axes[0, col].plot(x, rates, marker=marker, label=sampler)
            axes[1, col].plot(x, times, marker=marker, label=sampler)
        if task in PAPER:
            axes[0, col].plot(x, [PAPER[task][t][1] for t in labels], "k--", marker="^", label="paper")
            axes[1, col].plot(x, [PAPER[task][t][0] if PAPER[task][t][0] is not None else np.nan for t in labels], "k--", marker="^", label="paper")
        axes[0, col].set_title(task)
        axes[0, col].set_ylim(-5, 105)
        axes[0, col].set_ylabel("success (%)")
        axes[1, col].set_ylabel("planning time (s)")
        axes[1, col].set_yscale("log")
        for row in (0, 1):
            axes[row, col].set_xticks(x, ["0.5 cm", "1.5 cm", "3 cm", "dynamic"])
            axes[row, col].grid(alpha=0.3)
        axes[0, col].legend(fontsize=8)
    fig.tight_layout()
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="mjcplan bench thickness", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--jobs", type=int, default=max(1, os.cpu_count() or 1), help="parallel processes")
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    parser.add_argument("--thicknesses", nargs="+", default=list(THICKNESSES), choices=THICKNESSES)
    parser.add_argument("--samplers", nargs="+", default=list(SAMPLERS), choices=SAMPLERS)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results"), help="folder for the results")
    parser.add_argument("--quick", action="store_true", help="a one-minute smoke run (2 tasks, 2 thicknesses, project, 1 trial, 2000 iterations)")
    args = parser.parse_args(argv)
    limits = (10000, 350, 100.0)
    tasks, thicknesses, samplers, trials = args.tasks, args.thicknesses, args.samplers, args.trials
    name = "thickness_table"
    if args.quick:
        tasks, thicknesses, samplers, trials, limits, name = ["tatami_flip", "tatami_unload"], ["0.015", "dynamic"], ["project"], 1, (2000, 50, 10.0), "thickness_quick"
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        print(f"mjcplan: cannot write to {out}: {err.strerror}: pass --out with a writable folder", file=sys.stderr)
        return 2
    from .machine import describe

    start = time.perf_counter()
    rows = run(specs(tasks, thicknesses, samplers, trials, limits), out / f"{name}.jsonl", jobs=args.jobs)
    wall = time.perf_counter() - start
    wanted = {s.key for s in specs(tasks, thicknesses, samplers, trials, limits)}
    rows = [r for r in rows if (r["task"], r["thickness"], r["sampler"], r["seed"]) in wanted]
    text = table(rows, describe(), wall)
    tmp = out / f"{name}.md.tmp"
    tmp.write_text(text)
    os.replace(tmp, out / f"{name}.md")
    figure(rows, out / f"{name}.png")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
