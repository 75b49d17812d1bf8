"""The paper's Table I: object-motion planning time and success rate against the crust thickness.

    python -m benchmarks.thickness_table [--jobs 2] [--trials 10] [--quick] [--out benchmarks/results] [--tasks ...]
                                         [--end-to-end | --no-end-to-end]
                                         [--executor local|dask[://ADDRESS]|ray[://ADDRESS]]
    mjcplan bench thickness ...        (the same)

Every trial is a pure function of its :class:`TrialSpec` (task, thickness, sampler, seed, limits) that
returns one row, so where it runs does not change the row (times aside). ``--executor`` chooses where:

- ``local`` (default): ``--jobs`` processes on this machine (``concurrent.futures``);
- ``dask``: a ``dask.distributed`` ``LocalCluster`` of ``--jobs`` single-threaded workers; ``dask://HOST:PORT``
  (or ``dask://tls://...``) the scheduler of a running cluster (``Client.submit``, ``distributed.as_completed``);
- ``ray``: a new local Ray (``ray.init(address="local", num_cpus=--jobs)``, no dashboard; with ``RAY_ADDRESS``
  set, that cluster); ``ray://HOST:PORT`` a cluster's Ray Client server (``ray.remote``, ``ray.wait``, ``ray.get``).

Executors made here are shut down when the run ends, by an error, Ctrl-C, SIGTERM or SIGHUP too: queued
trials are cancelled, running ones ended (local worker processes are terminated; they also end by themselves
when the driver dies, even by SIGKILL), and every row finished by then is kept. An executor that is lost
mid-run (a dask scheduler gone: its futures cancelled; a connection closed; a broken process pool; a Ray
node lost) ends the run with one :class:`ExecutorError` line saying how many rows are kept, where, and that
the same command resumes the rest.

Workers get only the spec (task name, thickness, sampler, seed, limits) and load the scene by its built-in
name from the installed package, once per worker process (:func:`mjcplan.scene.shared_scene`); this
module's code travels with the task (cloudpickle by value), so a remote worker needs only
``pip install mjcplan`` (with ``[dask]`` or ``[ray]``), not this checkout. :func:`run` also takes a
``concurrent.futures.Executor`` or a ``dask.distributed.Client`` you made yourself.

A trial is what Table I measures: the object-motion RRT of ``mjcplan.plan`` for the scene's best grasp
candidate (the grasp loop and the robot-motion stage are not part of the table), with the paper's
limits (10000 iterations, 350 smoothing iterations, 100 s). Its time is the RRT's (search + smoothing);
the grasp filtering, done once per scene and process, is not counted. ``uniform`` is the paper's planner
(``mjcplan.planning.samplers.PAPER_SAMPLER`` and ``PAPER_RRT``, chosen in ``results/paper_fit.md``), ``project`` ours.

End to end (``--end-to-end``, the default; ``--no-end-to-end`` leaves it out): for every trial whose RRT
succeeded, the whole pipeline runs too, ``mjcplan.plan`` with the grasp loop and the robot motion, then the
replay in physics with the friction grasp; the row's ``end_to_end`` is whether its verdict was OK (None when
not attempted: a failed RRT has nothing to execute), with ``end_to_end_verdict`` and ``end_to_end_time``.
Only trials whose RRT succeeded are tried because a failed trial would re-run up to every grasp's RRT for
nothing the table shows, and the replay costs seconds per trial (measured: ``results/paper_fit.md``).

Rows go to ``thickness_table.jsonl`` as they finish (one JSON object per line); a rerun skips the trials
already there, so an interrupted run resumes. A torn last line (a run killed while writing it) is repaired
first: cut off if it is not a whole row, ended with its newline if it is; lines that are not rows are
skipped (their trials run again) and a trial present twice counts once. One run at a time writes a
results file: a second bench into the same ``--out`` is refused (:class:`mjcplan.atomic.OutputLock`).
``thickness_table.md`` and ``thickness_table.png`` are made from all rows present, written whole or not at all.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import signal
import sys
import threading
import time
import warnings
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXECUTORS = "local, dask, dask://ADDRESS, ray, ray://ADDRESS"
TASKS = ("tatami_flip", "tatami_unload", "cabinet_lower_table", "cabinet_upright")
# The example tasks (mjcf/scenes/, README "Writing a new task"): Table I's extra rows, beyond the paper.
EXAMPLES = ("board_lean", "crate_push", "crate_tumble", "crate_turn", "plank_pivot",
            "beam_turn", "disc_pull", "panel_stand", "pipe_roll", "plank_ramp")
THICKNESSES = ("0.005", "0.015", "0.03", "dynamic")
SAMPLERS = ("uniform", "project")
# The paper's Table I (time in s / success in %); the cabinet tasks are reported only as solved.
PAPER = {
    "tatami_flip": {"0.005": (None, 0), "0.015": (6.34, 80), "0.03": (5.82, 90), "dynamic": (6.29, 90)},
    "tatami_unload": {"0.005": (8.39, 20), "0.015": (5.81, 40), "0.03": (2.40, 60), "dynamic": (2.92, 50)},
}
PAPER_DYNAMIC_RANGE = {"tatami_flip": "2.60-3.35 cm, avg 3.00", "tatami_unload": "1.91-2.38 cm, avg 2.09"}
# What a row read back must hold to count (the table and the figure use them all).
# Rows from run_trial also have end_to_end (True, False, or None when not attempted); a row without it (written
# before the field existed) reads as not attempted.
ROW_FIELDS = ("task", "thickness", "sampler", "seed", "success", "time", "reason", "thickness_min", "thickness_max",
              "thickness_mean")


@dataclass(frozen=True)
class TrialSpec:
    task: str
    thickness: str  # metres as text, or "dynamic"
    sampler: str
    seed: int
    max_iterations: int = 10000
    smoothing_iterations: int = 350
    max_time: float = 100.0
    run_end_to_end: bool = False  # run the whole pipeline too when the RRT succeeded (see run_trial; the CLI's default)

    @property
    def key(self) -> tuple:
        return (self.task, self.thickness, self.sampler, self.seed)


def run_trial(spec: TrialSpec) -> dict:
    """One planning attempt -> one complete row (never raises for a planning failure).

    ``success`` and ``time`` are Table I's: the object-motion RRT for the best grasp candidate. When it
    succeeded and ``spec.run_end_to_end``, the whole pipeline runs too (:func:`end_to_end`); otherwise the
    row's ``end_to_end`` is None (not attempted): a failed RRT has nothing to execute."""
    import mjcplan
    from mjcplan.planning.pipeline import scene_candidates
    from mjcplan.scene import shared_scene

    scene = shared_scene(spec.task)  # the built-in task, from the installed package, once per process
    scene_candidates(scene)[:1]  # grasp ranking and the first grasp's IK: once per process, not timed
    limits = mjcplan.RRTLimits(spec.max_iterations, spec.smoothing_iterations, spec.max_time)
    thickness = spec.thickness if spec.thickness == "dynamic" else float(spec.thickness)
    start = time.perf_counter()
    # Table I is the paper's planner: its static force QP, without the kinetic edge checks that plan()
    # adds by default (docs/design.md §6).
    plan = mjcplan.plan(scene, thickness=thickness, sampler=spec.sampler, seed=spec.seed, limits=limits,
                        optimise_motion=False, max_grasps=1, friction="static")
    wall = time.perf_counter() - start
    path = plan.object_path
    length = float(np.linalg.norm(np.diff(path[:, :3], axis=0), axis=1).sum()) if len(path) > 1 else 0.0
    thick = plan.thicknesses
    first = plan.attempts[0] if plan.attempts else None
    row = {
        **asdict(spec),
        "success": bool(plan.success),
        "time": float(plan.stats.get("time_rrt", wall)),
        "wall_time": wall,
        "iterations": first.iterations if first else 0,
        "nodes": first.nodes if first else 0,
        "path_length": length,
        "path_steps": int(len(path)),
        "thickness_min": float(thick.min()) if len(thick) else None,
        "thickness_max": float(thick.max()) if len(thick) else None,
        "thickness_mean": float(thick.mean()) if len(thick) else None,
        "reason": plan.reason,
        "end_to_end": None, "end_to_end_verdict": None, "end_to_end_time": None,
    }
    if plan.success and spec.run_end_to_end:
        row.update(end_to_end(scene, spec.sampler, thickness, spec.seed, limits))
    return row


# The end-to-end run is the pipeline as plan() runs it by default: kinetic friction checked on the RRT's
# edges (measured with the table's static planner instead, 0 of 6 passed at 1.5 cm on the unload: its
# executed forces exceed the grip or the payload where the tatami slides).
END_TO_END_FRICTION = "kinetic"
# Grasps the end-to-end run's grasp loop may try: a path the motion stage cannot follow otherwise sends the
# loop through every candidate's RRT (measured: 24 grasps, the 100 s limit, on a uniform unload trial).
END_TO_END_GRASPS = 3


def end_to_end(scene, sampler: str, thickness, seed: int, limits) -> dict:
    """The whole pipeline for one trial's thickness, sampler and seed: ``mjcplan.plan`` with the grasp loop
    (the best :data:`END_TO_END_GRASPS` candidates), the robot-motion stage and :data:`END_TO_END_FRICTION`
    (plan()'s default: its RRT is not the table's static one), then the replay in physics with the table and
    the fingers holding by friction at the gripper's grip force. It passes when the replay's verdict is OK
    (torques, in-hand slip, payload, at the goal after hold and after release)."""
    import mjcplan

    start = time.perf_counter()
    plan = mjcplan.plan(scene, thickness=thickness, sampler=sampler, seed=seed, limits=limits,
                        friction=END_TO_END_FRICTION, max_grasps=END_TO_END_GRASPS)
    if not plan.success:
        verdict = f"FAIL: planning: {plan.reason}"
    else:
        verdict = mjcplan.replay(scene, plan, grasp="friction").verdict
    return {"end_to_end": verdict.startswith("OK"), "end_to_end_verdict": verdict[:300],
            "end_to_end_time": time.perf_counter() - start}


def trial_row(fields: dict) -> dict:
    """What a cluster worker runs: a spec as plain fields -> its row."""
    return run_trial(TrialSpec(**fields))


# ---------------------------------------------------------------------------------------------- executors


class ExecutorError(Exception):
    """An executor that cannot be made (unknown name, engine not installed, cluster unreachable): one line."""


def _ship_by_value(cloudpickle) -> None:
    """Let ``cloudpickle`` pickle this module's functions and classes by value, so workers need mjcplan but
    not this checkout (Ray pickles remote functions with its own copy of cloudpickle)."""
    module = sys.modules[__name__]
    if __name__ != "__main__":  # __main__ is pickled by value already
        cloudpickle.register_pickle_by_value(module)


class ByValue:
    """``fn``, pickled by value even by plain ``pickle``: it unpickles through ``cloudpickle.loads`` into the
    function itself. dask.distributed pickles a task graph with plain pickle first, which would name the
    function by its module (``benchmarks...``), and the scheduler and workers could not import it."""

    def __init__(self, fn):
        import cloudpickle

        _ship_by_value(cloudpickle)
        self.fn, self.payload = fn, cloudpickle.dumps(fn)
        self.__name__ = fn.__name__  # dask names the task keys after it

    def __call__(self, *args, **kwargs):
        return self.fn(*args, **kwargs)

    def __reduce__(self):
        import cloudpickle

        return cloudpickle.loads, (self.payload,)


def _worker_start(driver: int) -> None:
    """In each local worker process: Ctrl-C is the driver's to handle (it ends the workers); SIGTERM and
    SIGHUP end the worker (not the driver's Python handlers, inherited through fork); and the worker ends
    when the driver does, even by SIGKILL (Linux: PR_SET_PDEATHSIG; elsewhere a thread watching the parent)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for signum in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if signum is not None:
            signal.signal(signum, signal.SIG_DFL)
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass
    if os.getppid() != driver:  # the driver died before prctl took effect
        os._exit(1)

    def watch():
        while os.getppid() == driver:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="driver-watch").start()


class LocalTrials:
    """``--jobs`` processes here (one: in this process), or a ``concurrent.futures.Executor`` given."""

    def __init__(self, jobs: int = 1, executor: Executor | None = None):
        self.own = executor is None
        if self.own:
            self.pool = ProcessPoolExecutor(max_workers=jobs, initializer=_worker_start, initargs=(os.getpid(),)) if jobs > 1 else None
        else:
            self.pool = executor
        self._unreported: set = set()

    def rows(self, todo):
        if self.pool is None:
            yield from (run_trial(s) for s in todo)
            return
        futures = [self.pool.submit(run_trial, s) for s in todo]
        self._unreported = set(futures)
        try:
            for future in as_completed(futures):
                self._unreported.discard(future)
                yield future.result()
        finally:
            for future in futures:
                future.cancel()

    def finished(self) -> list[dict]:
        """Rows of trials that finished but were not yet handed out (to keep them when the run is interrupted)."""
        done = [f for f in self._unreported if f.done() and not f.cancelled() and f.exception() is None]
        self._unreported.clear()
        return [f.result() for f in done]

    def close(self):
        if self.own and self.pool is not None:
            self.pool.shutdown(cancel_futures=True)

    def terminate(self):
        """Cancel what is queued and end the running trials now (their rows were not finished: a rerun redoes them)."""
        if not (self.own and self.pool is not None):
            return
        processes = list((getattr(self.pool, "_processes", None) or {}).values())
        self.pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        for process in processes:
            process.join(timeout=5)
            if process.is_alive():
                process.kill()
                process.join(timeout=5)


QUIET_LOGGERS = ("distributed.client", "distributed.comm", "distributed.core", "distributed.utils")


class DaskTrials:
    """A ``dask.distributed`` cluster: a ``LocalCluster`` of ``jobs`` workers, a scheduler address, or a client."""

    def __init__(self, address: str | None = None, jobs: int = 1, client=None):
        try:
            import distributed
        except ImportError:
            raise ExecutorError("--executor dask needs dask.distributed: pip install mjcplan[dask]") from None
        self.distributed = distributed
        self.cluster = None
        self.own = client is None
        try:
            if client is None and address is None:
                self.cluster = distributed.LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                                        dashboard_address=None)
                client = distributed.Client(self.cluster)
            elif client is None:
                client = distributed.Client(address if "://" in address else f"tcp://{address}")
        except (OSError, TimeoutError) as err:
            self.close()
            raise ExecutorError(f"cannot reach the dask scheduler at {address}: {err}") from None
        self.client = client
        self.trial = ByValue(trial_row)
        # A lost scheduler surfaces as cancelled futures, one line from _run_trials; the client's own tracebacks
        # of its reconnection attempts (and of their cancelling, at close) would bury that line.
        self._quiet = [(logging.getLogger(name), logging.getLogger(name).level) for name in QUIET_LOGGERS]
        for logger, _ in self._quiet:
            logger.setLevel(logging.CRITICAL)

    def rows(self, todo):
        futures = [self.client.submit(self.trial, asdict(s), pure=False) for s in todo]
        try:
            for future in self.distributed.as_completed(futures):
                yield future.result()
        finally:
            with contextlib.suppress(Exception):  # (a scheduler that is gone cannot be told)
                self.client.cancel(futures)

    def close(self):
        try:
            if self.own and getattr(self, "client", None) is not None:
                self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        finally:
            for logger, level in getattr(self, "_quiet", ()):
                logger.setLevel(level)


class RayTrials:
    """A Ray cluster: local (``ray.init(num_cpus=jobs)``, no dashboard) or a ``ray://HOST:PORT`` address."""

    def __init__(self, address: str | None = None, jobs: int = 1):
        try:
            import ray
        except ImportError:
            raise ExecutorError("--executor ray needs Ray: pip install mjcplan[ray]") from None
        self.ray = ray
        self.own = not ray.is_initialized()
        if self.own:
            if address is not None:
                options = dict(address=address)
            elif os.environ.get("RAY_ADDRESS"):  # ray.init() joins that cluster; it takes no num_cpus then
                options = {}
            else:  # "local": a new instance, never a cluster an earlier `ray start` left recorded in /tmp/ray
                options = dict(address="local", num_cpus=jobs, include_dashboard=False)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # Ray's own UserWarnings repeat what the error line says
                    ray.init(logging_level="ERROR", log_to_driver=False, **options)
            except (ConnectionError, TimeoutError, RuntimeError, ValueError) as err:  # ValueError: no ray[client]
                raise ExecutorError(f"cannot start or reach Ray{' at ' + address if address else ''}: {err}") from None
        _ship_by_value(ray.cloudpickle)  # before the function is exported to the workers
        self.remote = ray.remote(num_cpus=1, max_retries=0)(trial_row)

    def rows(self, todo):
        pending = [self.remote.remote(asdict(s)) for s in todo]
        try:
            while pending:
                done, pending = self.ray.wait(pending, num_returns=1)
                yield self.ray.get(done[0])
        finally:
            for ref in pending:
                with contextlib.suppress(Exception):  # (a cluster that is gone cannot be told)
                    self.ray.cancel(ref)

    def close(self):
        if self.own:
            self.ray.shutdown()


def parse_executor(name: str | None) -> tuple[str, str | None]:
    """``local`` | ``dask[://ADDRESS]`` | ``ray[://ADDRESS]`` -> (engine, address or None); checks that the
    engine is installed, so a bad choice fails before any work."""
    import importlib.util

    name = name or "local"
    engine, _, address = name.partition("://")
    if name == "local":
        return "local", None
    if engine in ("dask", "ray") and (address or name == engine):
        module, extra = ("distributed", "dask.distributed") if engine == "dask" else ("ray", "Ray")
        if importlib.util.find_spec(module) is None:
            raise ExecutorError(f"--executor {engine} needs {extra}: pip install mjcplan[{engine}]")
        # Ray Client addresses keep their ray:// scheme; a dask address without one is tcp://
        return engine, (name if engine == "ray" else address) if address else None
    raise ExecutorError(f"unknown executor {name!r}: use one of {EXECUTORS}")


def make_executor(name: str | None = "local", jobs: int = 1):
    """An executor by name (see :func:`parse_executor`): an object with ``rows(specs)`` and ``close()``."""
    engine, address = parse_executor(name)
    if engine == "dask":
        return DaskTrials(address, jobs)
    if engine == "ray":
        return RayTrials(address, jobs)
    return LocalTrials(jobs)


def _as_trials(executor, jobs):
    if executor is None or isinstance(executor, str):
        return make_executor(executor, jobs), True
    if isinstance(executor, Executor):
        return LocalTrials(executor=executor), True
    if type(executor).__module__.startswith("distributed"):  # a dask.distributed.Client
        return DaskTrials(client=executor), True
    if hasattr(executor, "rows"):
        return executor, False
    raise ExecutorError(f"an executor is a name ({EXECUTORS}), a concurrent.futures.Executor or a dask Client, "
                        f"not {type(executor).__name__}")


def specs(tasks, thicknesses, samplers, trials, limits, end_to_end: bool = True) -> list[TrialSpec]:
    return [TrialSpec(task, th, sampler, seed, *limits, run_end_to_end=end_to_end) for task in tasks for th in thicknesses
            for sampler in samplers for seed in range(trials)]


def _row(line: bytes) -> dict | None:
    """The row on one line, or None for anything that is not a whole row."""
    try:
        row = json.loads(line.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(row, dict) or any(k not in row for k in ROW_FIELDS):
        return None
    try:
        hash((row["task"], row["thickness"], row["sampler"], row["seed"]))
    except TypeError:
        return None
    return row


def _key(row: dict) -> tuple:
    return (row["task"], row["thickness"], row["sampler"], row["seed"])


def load_rows(path: Path) -> list[dict]:
    """The rows of a results file: whole rows only (a torn or foreign line is skipped, so its trial runs
    again), each trial once (the first row of it)."""
    rows, seen = [], set()
    if path.is_file():
        for line in path.read_bytes().split(b"\n"):
            row = _row(line)
            if row is not None and _key(row) not in seen:
                seen.add(_key(row))
                rows.append(row)
    return rows


def repair_tail(path: Path) -> None:
    """The results file made ready for appending (:func:`mjcplan.atomic.repair_jsonl_tail`, with this table's rows)."""
    from mjcplan.atomic import repair_jsonl_tail

    repair_jsonl_tail(path, lambda line: _row(line) is not None)


def run(all_specs, jsonl: Path, jobs: int = 1, executor=None, progress=True) -> list[dict]:
    """Run the trials not yet in ``jsonl``, appending each row as it completes. ``executor``: a name
    (``local``, the default with ``jobs`` processes; ``dask[://ADDRESS]``; ``ray[://ADDRESS]``), a
    ``concurrent.futures.Executor``, a ``dask.distributed.Client``, or an object from :func:`make_executor`
    (left open: its caller closes it). Executors made here are shut down on return, also on an error; on
    an interrupt (Ctrl-C, SIGTERM, SIGHUP: :class:`KeyboardInterrupt`) the rows finished by then are
    written and the executor is ended without waiting. Raises :class:`mjcplan.errors.OutputBusy` when
    another run writes ``jsonl``."""
    from mjcplan.atomic import OutputLock, check_output

    jsonl = check_output(Path(jsonl), "results file")
    jsonl.parent.mkdir(parents=True, exist_ok=True)
    with OutputLock([jsonl], holder="mjcplan bench"):
        repair_tail(jsonl)
        done = {_key(r) for r in load_rows(jsonl)}
        todo = [s for s in all_specs if s.key not in done]
        if todo:
            _run_trials(todo, jsonl, jobs, executor, progress)
        return load_rows(jsonl)


def _run_trials(todo, jsonl: Path, jobs, executor, progress) -> None:
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=len(todo), desc="trials", file=sys.stderr, disable=not sys.stderr.isatty())
        except ImportError:
            bar = None
    trials, own = _as_trials(executor, jobs)
    interrupted = lost = False
    written = []
    try:
        with open(jsonl, "a") as out:
            def write(row):
                out.write(json.dumps(row) + "\n")
                out.flush()
                written.append(_key(row))
                if bar is not None:
                    bar.update(1)
                elif progress:
                    print(f"{row['task']} {row['thickness']} {row['sampler']} seed {row['seed']}: "
                          f"{'ok' if row['success'] else 'failed'} {row['time']:.2f} s", file=sys.stderr)

            rows = trials.rows(todo)
            try:
                for row in rows:
                    write(row)
            except KeyboardInterrupt:
                interrupted = True
                rows.close()  # cancels what is queued
                for row in getattr(trials, "finished", list)():
                    write(row)  # finished before the interrupt: kept
                raise
            except Exception as err:
                if not executor_lost(err):
                    raise
                lost = True
                raise ExecutorError(_lost_message(err, trials, len(written), len(todo), jsonl)) from None
    finally:
        if own:
            with contextlib.suppress(Exception) if lost else contextlib.nullcontext():  # a lost cluster may not close cleanly
                (getattr(trials, "terminate", trials.close) if interrupted or lost else trials.close)()
        if bar is not None:
            bar.close()


def executor_lost(err: BaseException) -> bool:
    """Whether ``err``, raised while collecting rows, means the executor itself is gone (its scheduler or
    cluster lost, its pool broken, its connection closed), not that a trial failed."""
    from concurrent.futures import BrokenExecutor, CancelledError

    if isinstance(err, (CancelledError, BrokenExecutor, ConnectionError, TimeoutError)):
        return True
    module = type(err).__module__ or ""
    if module.startswith("distributed"):  # dask's CommClosedError (an OSError), its scheduler or client errors
        return type(err).__name__ != "KilledWorker"  # a trial that kills its worker is the trial's failure
    if module.startswith("ray"):  # RaySystemError, NodeDiedError, WorkerCrashedError, GetTimeoutError, ...
        return type(err).__name__ not in ("RayTaskError",)
    return isinstance(err, OSError) and not isinstance(err, (FileNotFoundError, PermissionError))


def _lost_message(err: BaseException, trials, finished: int, total: int, jsonl: Path) -> str:
    kind = {"DaskTrials": "dask cluster", "RayTrials": "Ray cluster", "LocalTrials": "local process pool"}.get(
        type(trials).__name__, "executor")
    cause = f"{type(err).__name__}: {err}".splitlines()[0][:120]
    kept = len(load_rows(jsonl))
    return (f"the {kind} was lost ({cause}) after {finished} of the {total} trials of this run: all {kept} finished "
            f"rows are kept in {jsonl}; run the same command again to resume the {total - finished} left"
            + (" (once the cluster is back, or with another --executor)" if kind != "local process pool" else ""))


def _cell(rows):
    if not rows:
        return "–"
    ok = [r for r in rows if r["success"]]
    rate = 100.0 * len(ok) / len(rows)
    median = f"{np.median([r['time'] for r in ok]):.2f}" if ok else "–"
    return f"{median} / {rate:.0f}% ({len(ok)}/{len(rows)})"


def _end_to_end_cell(rows):
    tried = [r for r in rows if r.get("end_to_end") is not None]
    if not rows or (not tried and any(r["success"] for r in rows)):
        return "–"  # run without --end-to-end: not attempted (not "0 %")
    passed = sum(1 for r in tried if r["end_to_end"])
    return f"{100.0 * passed / len(rows):.0f}% ({passed}/{len(rows)}; {len(tried)} tried)"


def _end_to_end_lines(rows, tasks, thicknesses) -> list[str]:
    """End-to-end: the share of all trials whose whole pipeline passed (grasp loop, robot motion, replay
    with the friction grasp), tried for the trials whose RRT succeeded (:func:`end_to_end`)."""
    if not any(r.get("end_to_end") is not None for r in rows):
        return []
    lines = ["", "End-to-end: share of the trials whose whole pipeline passes (`mjcplan.plan` as by default, kinetic",
             f"friction on the RRT's edges, the grasp loop over the best {END_TO_END_GRASPS} candidates and the robot motion; the",
             "replay in physics with the table and the friction grasp, verdict OK); tried only for the trials whose",
             "RRT succeeded (a failed RRT counts as not passed).", "",
             "| task | planner | " + " | ".join(("dynamic" if t == "dynamic" else f"{float(t) * 100:g} cm") for t in thicknesses) + " |",
             "|---|---|" + "---|" * len(thicknesses)]
    for task in tasks:
        for sampler in SAMPLERS:
            cells = [_end_to_end_cell([r for r in rows if r["task"] == task and r["thickness"] == t and r["sampler"] == sampler])
                     for t in thicknesses]
            if any(c != "–" for c in cells):
                lines.append(f"| {task} | {sampler} | " + " | ".join(cells) + " |")
    verdicts = {}
    for r in rows:
        if r.get("end_to_end") is False:
            verdicts.setdefault((r["task"], r["sampler"]), []).append((r.get("end_to_end_verdict") or "")[:90])
    if verdicts:
        lines += ["", "Typical end-to-end failures:", ""]
        for (task, sampler), reasons in sorted(verdicts.items()):
            lines.append(f"- {task}, {sampler} ({len(reasons)}): {max(sorted(set(reasons)), key=reasons.count)}")
    return lines


def table(rows: list[dict], machine: str, wall: float | None) -> str:
    tasks = [t for t in TASKS + EXAMPLES if any(r["task"] == t for r in rows)]
    thicknesses = [t for t in THICKNESSES if any(r["thickness"] == t for r in rows)]
    head = "| task | planner | " + " | ".join(("dynamic" if t == "dynamic" else f"{float(t) * 100:g} cm") for t in thicknesses) + " |"
    lines = [
        "# Table I: object-motion planning time and success rate vs crust thickness",
        "",
        f"Machine: {machine}." + (f" Wall time of the run: {wall / 60:.1f} min." if wall else ""),
        "Command: `python -m benchmarks.thickness_table --jobs 2` (the paper's four tasks; the examples are extra rows: `--tasks ...`; raw rows: `thickness_table.jsonl`).",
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
    lines += _end_to_end_lines(rows, tasks, thicknesses)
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
            lines.append(f"- {task}, {sampler} ({len(reasons)} failures): {max(sorted(set(reasons)), key=reasons.count)}")
    return "\n".join(lines) + "\n"


def figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = [t for t in TASKS if any(r["task"] == t for r in rows)] or [t for t in EXAMPLES if any(r["task"] == t for r in rows)]
    if not tasks:
        return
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
    from mjcplan.atomic import atomic_write

    try:
        with atomic_write(path) as tmp:
            fig.savefig(tmp, dpi=110, format="png")
    finally:
        plt.close(fig)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, as the mjcplan CLI's errors
        print(f"mjcplan: error: {message} (see 'mjcplan bench thickness --help')", file=sys.stderr)
        raise SystemExit(2)


def main(argv=None) -> int:
    """The command line; every argument is checked before any trial runs. SIGTERM and SIGHUP end the run
    as Ctrl-C does (rows kept, workers ended)."""
    from mjcplan.atomic import exit_code, signals_as_interrupt
    from mjcplan.errors import MjcplanError

    try:
        with signals_as_interrupt():
            return _main(argv)
    except (MjcplanError, ExecutorError) as err:
        print(f"mjcplan: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as interrupt:
        print("mjcplan: interrupted: the rows finished so far are kept; run the same command again to resume",
              file=sys.stderr)
        return exit_code(interrupt)


def _main(argv) -> int:
    from mjcplan.atomic import check_output, probe_writable, refuse_inputs
    from mjcplan.errors import ParameterError

    parser = _Parser(prog="mjcplan bench thickness", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--jobs", type=int, default=max(1, os.cpu_count() or 1),
                        help="parallel processes (local), workers (a dask LocalCluster), CPUs (a local Ray)")
    parser.add_argument("--executor", default="local", metavar="local|dask[://ADDRESS]|ray[://ADDRESS]",
                        help="where the trials run (default local; see above)")
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS + EXAMPLES,
                        help="the paper's four by default; the examples are Table I's extra rows")
    parser.add_argument("--thicknesses", nargs="+", default=list(THICKNESSES), choices=THICKNESSES)
    parser.add_argument("--samplers", nargs="+", default=list(SAMPLERS), choices=SAMPLERS)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results"), help="folder for the results")
    parser.add_argument("--end-to-end", action=argparse.BooleanOptionalAction, default=True,
                        help="for each trial whose RRT succeeded, also run the whole pipeline and its replay "
                             "(the end_to_end field; default on; --quick turns it off)")
    parser.add_argument("--quick", action="store_true", help="a one-minute smoke run (2 tasks, 2 thicknesses, project, 1 trial, 2000 iterations)")
    parser.add_argument("--table-only", action="store_true",
                        help="run nothing: write the table and the figure from every row in the JSONL (runs of "
                             "different --tasks/--samplers/--trials into one file, shown together)")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        raise ParameterError(f"--jobs must be >= 1, got {args.jobs}")
    if args.trials < 1:
        raise ParameterError(f"--trials must be >= 1, got {args.trials}")
    limits = (10000, 350, 100.0)
    tasks, thicknesses, samplers, trials = args.tasks, args.thicknesses, args.samplers, args.trials
    name = "thickness_table"
    if args.quick:
        tasks, thicknesses, samplers, trials, limits, name = ["tatami_flip", "tatami_unload"], ["0.015", "dynamic"], ["project"], 1, (2000, 50, 10.0), "thickness_quick"
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out '{out}' is a file: pass --out with a folder")
    outputs = [check_output(out / f"{name}{suffix}") for suffix in (".jsonl", ".md", ".png")]
    refuse_inputs([(o, "--out") for o in outputs], [])  # (a link among them would write one over another)
    parse_executor(args.executor)
    try:
        probe_writable(out)
    except OSError as err:
        raise ParameterError(f"cannot write to {out}: {err.strerror}: pass --out with a writable folder") from None
    from .machine import describe

    if args.table_only:
        if not outputs[0].is_file():
            raise ParameterError(f"--table-only: no rows at {outputs[0]}: run the benchmark first")
        return _report(load_rows(outputs[0]), outputs, describe(), None)
    start = time.perf_counter()
    end_to_end = args.end_to_end and not args.quick
    rows = run(specs(tasks, thicknesses, samplers, trials, limits, end_to_end), outputs[0], jobs=args.jobs,
               executor=args.executor)  # made only if a trial is left to run, shut down after
    wall = time.perf_counter() - start
    wanted = {s.key for s in specs(tasks, thicknesses, samplers, trials, limits, end_to_end)}
    return _report([r for r in rows if _key(r) in wanted], outputs, describe(), wall)


def _report(rows: list[dict], outputs: list, machine: str, wall: float | None) -> int:
    """The table (markdown, written whole) and the figure from ``rows``; the table on stdout."""
    from mjcplan.atomic import atomic_write

    text = table(rows, machine, wall)
    with atomic_write(outputs[1]) as tmp:
        tmp.write_text(text)
    figure(rows, outputs[2])
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
