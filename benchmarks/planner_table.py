"""Ours against OMPL's planners on the same crust problem (docs/design.md §13).

    python -m benchmarks.planner_table [--planners ...] [--tasks ...] [--thicknesses ...] [--seeds N]
                                       [--time-limit S] [--friction kinetic [static]] [--smoothing ours|ompl]
                                       [--jobs N] [--out DIR]
    mjcplan bench planners ...        (the same)

A planner configuration is ``rrt`` (ours: our RRT-Connect with our projection, the edge from start to goal
tried first), ``rrt-direct`` (ours without that first try, ``RRTSettings(try_direct=False)``: ours before it
was the default), ``rrt+linear`` (ours steering as
OMPL's SE(3) interpolates, straight line and slerp: ``steer="linear"``), ``ompl:NAME`` (the OMPL
geometric planner NAME with OMPL's own samplers) or ``ompl:NAME+project`` (with our projection,
``mjcplan.planning.ompl_problem``). Each trial is the object-motion stage of ``mjcplan.plan`` for the
scene's best grasp candidate, as Table I's (``max_grasps=1``, no robot motion): the planner's search, the
smoothing (ours for every planner by default, ``--smoothing ompl`` gives OMPL's planners OMPL's
simplifier), settling and the executed forces, with kinetic friction on the edges (``--friction static``
is Table I's paper planner, ``--friction kinetic static`` runs both). A trial succeeds when that stage
does (``plan.success``): a path was found and every settled step balances. Its ``time`` is the wall time
of that call (end to end of the object motion), grasp filtering excluded (done once per scene and
process). Limits: the paper's 10000 iterations (ours; OMPL's planners are bounded by time) and 350
smoothing iterations, ``--time-limit`` seconds (the paper's 100 by default).

The defaults are the full benchmark: the paper's four tasks at 0.5 cm, 1.5 cm and dynamic, 10 seeds, ours and
six OMPL planners with and without our projection, kinetic friction. One process runs the trials one after
the other; ``--jobs N`` runs N side by side (each trial still on one core: give it no more than the cores).

Rows go to ``planners.jsonl`` as they finish (a rerun skips the trials already there); from the rows of the
run's selection come ``planners.md`` and, per task, thickness and friction,
``planners/TASK_THICKNESS_FRICTION.log`` in OMPL's benchmark log format (``benchmarks/ompl_log.py``):
``ompl_benchmark_statistics.py planners/*.log -d planners.db`` makes the database Planner Arena reads. A
selection short of the defaults is called reduced in the table's title.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TASKS = ("tatami_flip", "tatami_unload", "cabinet_lower_table", "cabinet_upright")
THICKNESSES = ("0.005", "0.015", "dynamic")
OMPL_PLANNERS = ("RRTConnect", "RRT", "KPIECE1", "BKPIECE1", "PRM", "BITstar")
# Ours and its variants: the RRTSettings each changes from the projection sampler's own (samplers.projection_sampler)
OURS = {"rrt": {}, "rrt-direct": {"try_direct": False}, "rrt+linear": {"steer": "linear"}}
PLANNERS = tuple(OURS) + tuple(f"ompl:{name}{suffix}" for name in OMPL_PLANNERS for suffix in ("", "+project"))
PROJECT = "+project"
NAME = "planners"


def parse_config(config: str) -> tuple[str, str]:
    """``(planner, sampler)`` for a configuration name (see the module docstring); checked by ``plan``."""
    if config in OURS:
        return "rrt", "project"
    if config.endswith(PROJECT):
        return config[: -len(PROJECT)], "project"
    return config, "uniform"


def run_trial(task: str, thickness: str, config: str, seed: int, time_limit: float, friction: str = "kinetic",
              smoothing: str = "ours") -> dict:
    """One trial -> one complete row (a planning failure is a row, not an exception)."""
    import mjcplan
    from mjcplan.outcomes import RRTStatus
    from mjcplan.planning.pipeline import scene_candidates
    from mjcplan.planning.space import PoseSpace, rotation_weight
    from mjcplan.scene import shared_scene

    scene = shared_scene(task)
    scene_candidates(scene)[:1]  # grasp ranking and the first grasp's IK: once per process, not timed
    planner, sampler = parse_config(config)
    settings = None
    if OURS.get(config):
        settings = mjcplan.RRTSettings(**{"rotation_weight": rotation_weight(scene), "steer": "screw", **OURS[config]})
    start = time.perf_counter()
    plan = mjcplan.plan(scene, thickness=thickness if thickness == "dynamic" else float(thickness), sampler=sampler,
                        seed=seed, limits=mjcplan.RRTLimits(10000, 350, time_limit), settings=settings,
                        optimise_motion=False, max_grasps=1, friction=friction, planner=planner,
                        smoothing=smoothing if planner != "rrt" else "ours")
    wall = time.perf_counter() - start
    attempt = plan.attempts[0] if plan.attempts else None
    path = plan.object_path
    return {"task": task, "thickness": thickness, "config": config, "seed": seed, "time_limit": time_limit,
            "friction": friction, "smoothing": smoothing if planner != "rrt" else "ours",
            "success": bool(plan.success), "solved": bool(attempt is not None and attempt.status == RRTStatus.SUCCESS),
            "status": None if attempt is None or attempt.status is None else str(attempt.status),
            "time": wall, "time_search": plan.stats.get("time_search"), "time_smoothing": plan.stats.get("time_smoothing"),
            "iterations": None if attempt is None else attempt.iterations, "nodes": None if attempt is None else attempt.nodes,
            "path_poses": len(path), "path_length": PoseSpace(rotation_weight(scene)).path_length(path) if len(path) else None,
            "rejections": {} if attempt is None else {str(k): int(n) for k, n in attempt.rejections},
            "reason": plan.reason}


def _key(row: dict) -> tuple:
    return (row["task"], row["thickness"], row["config"], row["seed"], row["time_limit"], row["friction"], row["smoothing"])


def load_rows(path: Path) -> list[dict]:
    """Whole rows only (a torn line is skipped: its trial runs again), each trial once."""
    rows, seen = [], set()
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
                key = _key(row)
            except (ValueError, KeyError, TypeError):
                continue
            if key not in seen:
                seen.add(key)
                rows.append(row)
    return rows


def run(trials: list[tuple], jsonl: Path, jobs: int = 1) -> list[dict]:
    """Run the trials ``(task, thickness, config, seed, time_limit, friction, smoothing)`` not yet in ``jsonl``,
    one after the other (``jobs`` > 1: in that many forked processes, one trial each at a time), appending each
    row as it finishes; returns every row of the file."""
    from mjcplan.atomic import OutputLock

    jsonl.parent.mkdir(parents=True, exist_ok=True)
    with OutputLock([jsonl], holder="mjcplan bench planners"):
        if jsonl.is_file() and not jsonl.read_bytes().endswith(b"\n") and jsonl.stat().st_size:
            text = jsonl.read_text()
            jsonl.write_text(text[: text.rfind("\n") + 1])  # a torn last line: cut off, its trial runs again
        done = {_key(r) for r in load_rows(jsonl)}
        with open(jsonl, "a") as out:
            for row in _trial_rows([t for t in trials if t not in done], jobs):
                out.write(json.dumps(row) + "\n")
                out.flush()
                print(f"{row['task']} {row['thickness']} {row['config']} seed {row['seed']}: "
                      f"{'ok' if row['success'] else 'failed'} {row['time']:.2f} s", file=sys.stderr)
        return load_rows(jsonl)


def _trial_rows(trials: list[tuple], jobs: int):
    """The rows of ``trials`` as they finish: here one after the other, or in ``jobs`` forked processes (each
    loads a scene and filters its grasps once, as one process does; trials are independent and seeded)."""
    if jobs <= 1 or len(trials) <= 1:
        for trial in trials:
            yield run_trial(*trial)
        return
    import multiprocessing

    with multiprocessing.get_context("fork").Pool(min(jobs, len(trials))) as pool:
        yield from pool.imap_unordered(_run_trial_args, trials)


def _run_trial_args(trial: tuple) -> dict:
    return run_trial(*trial)


def _seconds(value: float) -> str:
    """A median time: two decimals, three under 0.1 s (where the upright cabinet's planners differ)."""
    return f"{value:.2f}" if value >= 0.1 else f"{value:.3f}"


def _median(values) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else None


def _cell(rows: list[dict]) -> str:
    if not rows:
        return "–"
    ok = [r for r in rows if r["success"]]
    median = _median(r["time"] for r in ok)
    return f"{'–' if median is None else _seconds(median)} / {100 * len(ok) / len(rows):.0f}% ({len(ok)}/{len(rows)})"


def table(rows: list[dict], selection: dict, machine: str, wall: float | None, reduced: bool) -> str:
    """The markdown report of ``rows``: per task, configuration and thickness the median end-to-end time of
    the successful trials and the success rate; the search and smoothing medians; ours against the best OMPL
    configuration; the most common rejections of the OMPL configurations that failed."""
    configs, thicknesses = selection["planners"], selection["thicknesses"]
    title = "# Ours against OMPL's planners on the crust problem" + (" (REDUCED RUN)" if reduced else "")
    total = sum(r["time"] for r in rows)
    lines = [title, "", f"Machine: {machine}.", f"Command: `mjcplan bench planners {selection['command']}`"
             f" ({len(rows)} trials, {_processes(selection.get('jobs', 1))}, {total:.0f} s of trials"
             + (f"; this invocation {wall:.0f} s" if wall is not None else "") + "; raw rows: `planners.jsonl`, "
             "OMPL benchmark logs: `planners/*.log`).", ""]
    if reduced:
        lines += ["**Reduced**: a subset of the full benchmark (`mjcplan bench planners`: the paper's four tasks at "
                  "0.5 cm, 1.5 cm and dynamic, 10 seeds, 100 s, ours and six OMPL planners with and without our "
                  "projection), run where the full one does not fit; read it as such.", ""]
    lines += [f"Each trial: the object-motion stage of `mjcplan.plan` for the best grasp (search, smoothing "
              f"{'ours' if selection['smoothing'] == 'ours' else 'OMPL simplifier for OMPL planners'}, settling, "
              f"executed forces), at most {selection['time_limit']:g} s; friction kinetic: our edge check with "
              "kinetic friction (the pipeline's default), static: the paper's static QP only (Table I's). Cells: "
              "median wall time of the successful trials (s) / success rate. `+project`: our projection "
              "(docs/design.md §13); without it OMPL's own samplers.", ""]
    header = ["| task | friction | planner | " + " | ".join(_thickness_label(t) for t in thicknesses) + " |",
              "|---|---|---|" + "---|" * len(thicknesses)]
    groups = [(task, friction, config) for task in selection["tasks"] for friction in selection["frictions"]
              for config in configs]
    lines += header
    for task, friction, config in groups:
        cells = [_cell(_select(rows, task, t, config, friction)) for t in thicknesses]
        lines.append(f"| {task} | {friction} | {config} | " + " | ".join(cells) + " |")
    lines += ["", "Search + smoothing, medians of the successful trials (s):", "", *header]
    for task, friction, config in groups:
        cells = []
        for t in thicknesses:
            ok = [r for r in _select(rows, task, t, config, friction) if r["success"]]
            search, smooth = _median(r["time_search"] for r in ok), _median(r["time_smoothing"] for r in ok)
            cells.append("–" if search is None else f"{_seconds(search)} + {_seconds(smooth)}")
        lines.append(f"| {task} | {friction} | {config} | " + " | ".join(cells) + " |")
    lines += ["", *_verdicts(rows, selection), "", *_rejections(rows, selection)]
    return "\n".join(lines) + "\n"


def _processes(jobs: int) -> str:
    return "one process" if jobs <= 1 else f"{jobs} processes side by side"


def _thickness_label(thickness: str) -> str:
    return "dynamic" if thickness == "dynamic" else f"{float(thickness) * 100:g} cm"


def _select(rows, task, thickness, config, friction):
    return [r for r in rows if r["task"] == task and r["thickness"] == thickness and r["config"] == config
            and r["friction"] == friction]


def _score(rows: list[dict]) -> tuple:
    """Sorts best first: the highest success rate, then the lowest median time of the successes."""
    ok = [r["time"] for r in rows if r["success"]]
    return (-len(ok) / len(rows), float(np.median(ok)) if ok else float("inf"))


def _problems(selection: dict) -> list[tuple]:
    return [(task, friction, t) for task in selection["tasks"] for friction in selection["frictions"]
            for t in selection["thicknesses"]]


def _verdicts(rows: list[dict], selection: dict) -> list[str]:
    """Per task, friction and thickness: each of our configurations against the best OMPL configuration
    (see :func:`_score`)."""
    out = ["Ours against the best OMPL configuration of the same run (success, then median time):", ""]
    ours = [c for c in selection["planners"] if c in OURS]
    for task, friction, t in _problems(selection):
        others = [(c, _select(rows, task, t, c, friction)) for c in selection["planners"] if c not in OURS]
        others = [(c, rs) for c, rs in others if rs]
        mine = [(c, _select(rows, task, t, c, friction)) for c in ours]
        mine = [(c, rs) for c, rs in mine if rs]
        if not mine or not others:
            continue
        best, best_rows = min(others, key=lambda item: _score(item[1]))
        verdicts = [f"{c} {_cell(rs)} " + ("ahead" if _score(rs) < _score(best_rows) else "**behind or level**")
                    for c, rs in mine]
        out.append(f"- {task}, {friction}, {_thickness_label(t)}: best OMPL {best} {_cell(best_rows)}; " + "; ".join(verdicts))
    return out


def _rejections(rows: list[dict], selection: dict) -> list[str]:
    """What the failed trials of each configuration were rejected for most, over all tasks and thicknesses."""
    out = ["Most common rejections in the failed trials, per configuration (all tasks and thicknesses):", ""]
    for friction, config in [(f, c) for f in selection["frictions"] for c in selection["planners"]]:
        failed = [r for r in rows if r["config"] == config and r["friction"] == friction and not r["success"]]
        if not failed:
            continue
        counts: dict = {}
        for r in failed:
            for kind, n in r["rejections"].items():
                counts[kind] = counts.get(kind, 0) + n
        top = ", ".join(f"{k} x{n}" for k, n in sorted(counts.items(), key=lambda kv: -kv[1])[:4])
        stages = sorted({"found no path" if not r["solved"] else "path found, a settled step unbalanced" for r in failed})
        out.append(f"- {config}, {friction} ({len(failed)} failed: {'; '.join(stages)}): {top or 'none'}")
    return out


def write_logs(rows: list[dict], selection: dict, folder: Path, started: str, machine: str) -> list[Path]:
    """One OMPL benchmark log per task, thickness and friction of the selection (``benchmarks/ompl_log.py``)."""
    from mjcplan import __version__

    from .ompl_log import write_log

    written = []
    folder.mkdir(parents=True, exist_ok=True)
    for task, friction, t in _problems(selection):
        planners, total = {}, 0.0
        for config in selection["planners"]:
            chosen = sorted(_select(rows, task, t, config, friction), key=lambda r: r["seed"])
            total += sum(r["time"] for r in chosen)
            if chosen:
                planner, sampler = parse_config(config)
                name = ("mjcplan_RRTConnect" + config[3:].replace("+", "_").replace("-", "_no") if planner == "rrt"
                        else f"geometric_{planner[5:]}" + ("_project" if sampler == "project" else ""))
                planners[name] = ({"sampler": sampler, "smoothing": chosen[0]["smoothing"], "friction": friction},
                                  [_log_run(r) for r in chosen])
        if planners:
            path = folder / f"{task}_{t}_{friction}.log"
            write_log(path, f"{task}_{t}_{friction}", planners, version=_ompl_version(), host=platform.node() or "unknown",
                      started=started, setup=f"mjcplan crust problem: {task}, thickness {t}, friction {friction}",
                      cpu=machine, seed=0, time_limit=selection["time_limit"], total_time=total,
                      properties={"mjcplan_version TEXT": __version__, "task TEXT": task, "thickness TEXT": t,
                                  "friction TEXT": friction})
            written.append(path)
    return written


def _log_run(row: dict) -> dict:
    """A row as an OMPL benchmark run: OMPL's own property names where they mean the same (``time`` is the
    search, ``simplification time`` the smoothing), ours beside them."""
    from .ompl_log import STATUS_EXACT, STATUS_INVALID_GOAL, STATUS_INVALID_START, STATUS_TIMEOUT

    statuses = {"success": STATUS_EXACT, "time limit": STATUS_TIMEOUT, "start invalid": STATUS_INVALID_START,
                "goal invalid": STATUS_INVALID_GOAL}
    return {"time REAL": row["time_search"], "simplification time REAL": row["time_smoothing"],
            "object motion time REAL": row["time"], "solved BOOLEAN": row["solved"], "executable BOOLEAN": row["success"],
            "status ENUM": statuses.get(row["status"], 0), "graph states INTEGER": row["nodes"],
            "motion checks INTEGER": row["iterations"], "simplified solution length REAL": row["path_length"],
            "path poses INTEGER": row["path_poses"], "seed INTEGER": row["seed"]}


def _ompl_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ompl")
    except PackageNotFoundError:
        return "0.0.0"


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, as the mjcplan CLI's errors
        print(f"mjcplan: error: {message} (see 'mjcplan bench planners --help')", file=sys.stderr)
        raise SystemExit(2)


def main(argv=None) -> int:
    """The command line; every argument is checked (the planners by ``plan``'s own check) before any trial."""
    from mjcplan.atomic import exit_code, signals_as_interrupt
    from mjcplan.errors import MjcplanError

    try:
        with signals_as_interrupt():
            return _main(argv)
    except MjcplanError as err:
        print(f"mjcplan: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as interrupt:
        print("mjcplan: interrupted: the rows finished so far are kept; run the same command again to resume",
              file=sys.stderr)
        return exit_code(interrupt)


def _main(argv) -> int:
    from mjcplan.atomic import atomic_write, check_output, probe_writable
    from mjcplan.errors import ParameterError
    from mjcplan.planning.ompl_problem import check_planner, check_projection, check_smoothing

    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _Parser(prog="mjcplan bench planners", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--planners", nargs="+", default=list(PLANNERS), help="configurations (see above)")
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    parser.add_argument("--thicknesses", nargs="+", default=list(THICKNESSES), choices=("0.005", "0.015", "0.03", "dynamic"))
    parser.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 per configuration (default 10)")
    parser.add_argument("--time-limit", type=float, default=100.0, help="seconds per trial (default the paper's 100)")
    parser.add_argument("--friction", nargs="+", default=["kinetic"], choices=("kinetic", "static"),
                        help="kinetic (the pipeline's default), static (Table I's), or both")
    parser.add_argument("--smoothing", default="ours", choices=("ours", "ompl"), help="the OMPL planners' smoothing")
    parser.add_argument("--jobs", type=int, default=1, help="trials run side by side in forked processes (default 1)")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results"), help="folder for the results")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        raise ParameterError(f"--jobs must be >= 1, got {args.jobs}")
    if args.seeds < 1:
        raise ParameterError(f"--seeds must be >= 1, got {args.seeds}")
    if not (np.isfinite(args.time_limit) and args.time_limit > 0):
        raise ParameterError(f"--time-limit must be a finite number of seconds > 0, got {args.time_limit}")
    for config in args.planners:
        planner, sampler = parse_config(config)
        check_smoothing(args.smoothing if planner != "rrt" else "ours", check_planner(planner))
        check_projection(planner, sampler)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out '{out}' is a file: pass --out with a folder")
    outputs = [check_output(out / f"{NAME}{suffix}") for suffix in (".jsonl", ".md")]
    try:
        probe_writable(out)
    except OSError as err:
        raise ParameterError(f"cannot write to {out}: {err.strerror}: pass --out with a writable folder") from None
    selection = {"planners": args.planners, "tasks": args.tasks, "thicknesses": args.thicknesses, "seeds": args.seeds,
                 "time_limit": args.time_limit, "frictions": args.friction, "smoothing": args.smoothing,
                 "command": " ".join(argv), "jobs": args.jobs}
    reduced = (set(args.planners) < set(PLANNERS) or set(args.tasks) < set(TASKS) or set(args.thicknesses) < set(THICKNESSES)
               or args.seeds < 10 or args.time_limit < 100.0)  # the full one: every default
    trials = [(task, t, config, seed, args.time_limit, friction, args.smoothing if parse_config(config)[0] != "rrt" else "ours")
              for task in args.tasks for friction in args.friction for t in args.thicknesses for config in args.planners
              for seed in range(args.seeds)]
    started, t0 = time.strftime("%Y-%m-%d %H:%M:%S"), time.perf_counter()
    rows = run(trials, outputs[0], args.jobs)
    wall = time.perf_counter() - t0
    wanted = set(trials)
    rows = [r for r in rows if _key(r) in wanted]
    from .machine import describe

    machine = describe()
    write_logs(rows, selection, out / NAME, started, machine)
    text = table(rows, selection, machine, wall, reduced)
    with atomic_write(outputs[1]) as tmp:
        tmp.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
