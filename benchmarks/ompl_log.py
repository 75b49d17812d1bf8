"""OMPL's benchmark log format, written from our rows, so that OMPL's ``ompl_benchmark_statistics.py`` turns
the planner benchmark into its SQLite database and Planner Arena (plannerarena.org) plots it.

The layout is the one ``ompl::tools::Benchmark::saveResultsToStream`` writes and ``readBenchmarkLog`` of
``ompl_benchmark_statistics.py`` reads (ompl/ompl, ``src/ompl/tools/benchmark/src/Benchmark.cpp`` and
``scripts/ompl_benchmark_statistics.py`` at 1ae6ac0bf7e9): a header (library version, experiment name,
experiment properties, host, start time, a setup and a CPU block between ``<<<|`` and ``|>>>``, seed, time
and memory limits, runs per planner, total time), one enum type (``status``, the names of OMPL's
``PlannerStatus``), then per planner its name, its common properties (``name = value``), the names of the
run properties (``name TYPE``, TYPE one of REAL, INTEGER, BOOLEAN, ENUM), one line per run with the values
each followed by ``"; "``, and a line ``.``. One experiment is one problem: one task at one thickness.
"""

from __future__ import annotations

import math

# OMPL's PlannerStatus names in the order of its enum (PlannerStatus::asString, src/ompl/base/src/PlannerStatus.cpp)
STATUS_NAMES = ("Unknown status", "Invalid start", "Invalid goal", "Unrecognized goal type", "Timeout",
                "Approximate solution", "Exact solution", "Crash", "Unknown status", "Unknown status")
STATUS_INVALID_START, STATUS_INVALID_GOAL, STATUS_TIMEOUT, STATUS_EXACT = 1, 2, 4, 6


def _value(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan"
    return str(value)


def write_log(path, experiment: str, planners: dict, *, version: str, host: str, started: str, setup: str, cpu: str,
              seed: int, time_limit: float, total_time: float, properties: dict | None = None) -> None:
    """Write one experiment's log to ``path`` (whole or not at all).

    ``planners`` maps a planner's name to ``(common, runs)``: ``common`` a dict of its settings, ``runs`` a
    list of dicts keyed ``"name TYPE"`` (a missing or None value is written empty, as OMPL does).
    ``properties`` are experiment properties, keyed ``"name TYPE"``. Names may not contain ``;`` or line
    breaks, and the experiment's name no space (the reader takes its last word)."""
    from mjcplan.atomic import atomic_write

    if " " in experiment or not planners:
        raise ValueError(f"an experiment needs a name without spaces and at least one planner, got {experiment!r}")
    runs_per_planner = max(len(runs) for _, runs in planners.values())
    lines = [f"OMPL version {version}", f"Experiment {experiment}", f"{len(properties or {})} experiment properties"]
    lines += [f"{name} = {_value(value)}" for name, value in (properties or {}).items()]
    lines += [f"Running on {host}", f"Starting at {started}", "<<<|", setup.rstrip("\n"), "|>>>", "<<<|",
              cpu.rstrip("\n"), "|>>>", f"{seed} is the random seed", f"{time_limit:g} seconds per run",
              "0 MB per run", f"{runs_per_planner} runs per planner", f"{total_time:g} seconds spent to collect the data",
              "1 enum type", "status|" + "|".join(STATUS_NAMES), f"{len(planners)} planners"]
    for name, (common, runs) in planners.items():
        lines += [name, f"{len(common)} common properties"]
        lines += [f"{key} = {_value(common[key])}" for key in sorted(common)]
        columns = sorted({key for run in runs for key in run})
        lines += [f"{len(columns)} properties for each run", *columns, f"{len(runs)} runs"]
        lines += ["".join(f"{_value(run.get(column))}; " for column in columns) for run in runs]
        lines.append(".")
    with atomic_write(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
