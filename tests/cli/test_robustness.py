"""Robustness catalogue: hostile inputs and situations, tried as a new user would.

Every case does one hostile thing and returns ``(outcome, detail)``, the outcome one of
``clean``, ``traceback`` (a raw Python error, or messy error output), ``data lost`` (rows or files lost
or mixed up), ``files left`` (a partial or stale output after an error), ``hang`` (an ignored limit,
processes left running) or ``wrong result`` (a silent wrong answer). The tests require ``clean``.

Classes (the issue's list): ``concurrency``, ``signals``, ``jsonl``, ``remove``, ``deadline``,
``silent``, ``cli`` (CLI tracebacks), ``api`` (raw Python errors through the API), ``planfile``
(malformed plan files). Signal and concurrency cases run real subprocesses; the rest call
``mjcplan.cli.main`` or the API in this process.

    python tests/cli/test_robustness.py            # the whole catalogue, a table and the counts
    python tests/cli/test_robustness.py -k signal  # the cases whose id contains "signal"

The runner uses only interfaces that existed before #19 (the CLI, ``load_plan``, ``LogWriter``,
``thickness_table.run``), so it also counts the catalogue on an older checkout (PYTHONPATH=that tree).
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
if "MJCPLAN_CACHE" not in os.environ:  # as conftest.py: never the user's ~/.cache
    os.environ["MJCPLAN_CACHE"] = tempfile.mkdtemp(prefix="mjcplan-test-cache-")

import mjcplan  # noqa: E402
from mjcplan import cli as mjcplan_cli
from mjcplan.errors import MjcplanError  # noqa: E402

MJCF = Path(mjcplan.__file__).resolve().parents[1] / "mjcf"
SOURCE = Path(mjcplan.__file__).resolve().parents[1]
if str(SOURCE) not in sys.path:
    sys.path.insert(0, str(SOURCE))
from benchmarks import thickness_table  # noqa: E402

OUTCOMES = ("clean", "traceback", "data lost", "files left", "hang", "wrong result")
CASES: dict = {}


def case(klass: str, name: str):
    def register(fn):
        CASES[f"{klass}:{name}"] = (klass, fn)
        return fn

    return register


# ---------------------------------------------------------------------------------------------- helpers

_ROOT = Path(tempfile.mkdtemp(prefix="mjcplan-robustness-"))
atexit.register(shutil.rmtree, _ROOT, True)
_COUNTER = [0]


def workdir() -> Path:
    _COUNTER[0] += 1
    path = _ROOT / f"case{_COUNTER[0]:03d}"
    path.mkdir()
    return path


class Run:
    def __init__(self, code, out="", err="", exc=None, seconds=0.0):
        self.code, self.out, self.err, self.exc, self.seconds = code, out, err, exc, seconds

    def __repr__(self):
        return f"exit {self.code}, {self.seconds:.1f} s, stderr {self.err.strip()[-300:]!r}" + (f", {self.exc!r}" if self.exc else "")


def cli(*argv) -> Run:
    """``mjcplan ARGV`` in this process (stdout and stderr captured)."""
    out, err = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = mjcplan_cli.main([str(a) for a in argv])
            except SystemExit as stop:
                code = stop.code
    except BaseException as exc:  # noqa: BLE001 - a raw error escaping main() is what the catalogue counts
        return Run(None, out.getvalue(), err.getvalue(), exc, time.perf_counter() - start)
    finally:
        for s, h in handlers.items():
            if signal.getsignal(s) is not h:
                return Run("signal handler left installed", out.getvalue(), err.getvalue(), None, 0.0)
    return Run(code, out.getvalue(), err.getvalue(), None, time.perf_counter() - start)


def env():
    return dict(os.environ, MUJOCO_GL="egl", PYTHONUNBUFFERED="1")


def command(*argv) -> list[str]:
    return [sys.executable, "-m", "mjcplan", *[str(a) for a in argv]]


def spawn(*argv, **options) -> subprocess.Popen:
    return subprocess.Popen(command(*argv), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env(),
                            cwd=str(options.pop("cwd", _ROOT)), **options)


def finish(process: subprocess.Popen, timeout: float) -> Run:
    start = time.perf_counter()
    try:
        out, err = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        kill_tree(process.pid)
        out, err = process.communicate()
        return Run("timeout", out, err, None, time.perf_counter() - start)
    return Run(process.returncode, out, err, None, time.perf_counter() - start)


def subprocess_cli(*argv, timeout=60.0, **options) -> Run:
    start = time.perf_counter()
    run = finish(spawn(*argv, **options), timeout)
    run.seconds = time.perf_counter() - start
    return run


def descendants(pid: int) -> list[int]:
    """Every live process below ``pid`` (from /proc)."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if fields[0] != "Z":
                parents[int(entry)] = int(fields[1])
    found, frontier = [], [pid]
    while frontier:
        parent = frontier.pop()
        for child, ppid in parents.items():
            if ppid == parent and child not in found:
                found.append(child)
                frontier.append(child)
    return found


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def kill_tree(pid: int) -> None:
    for child in [pid, *descendants(pid)]:
        with contextlib.suppress(OSError):
            os.kill(child, signal.SIGKILL)


def wait_for(condition, timeout: float, every: float = 0.02) -> bool:
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        if condition():
            return True
        time.sleep(every)
    return condition()


def listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*")) if folder.exists() else []


def one_line_error(run: Run, folder: Path | None = None, allowed=()) -> tuple[str, str]:
    """A user error: one line ``mjcplan: error: ...``, exit 2, no traceback, nothing left in ``folder``
    but ``allowed``."""
    if run.code == "timeout":
        return "hang", repr(run)
    if run.exc is not None:
        return "traceback", f"{type(run.exc).__name__}: {run.exc}"[:300]
    if "Traceback" in run.err or "Exception ignored" in run.err:
        return "traceback", run.err.strip().splitlines()[-1][:300]
    left = [name for name in listing(folder) if name not in allowed] if folder is not None else []
    lines = [line for line in run.err.splitlines() if line.strip()]
    if run.code in (0, 1) and not any(line.startswith("mjcplan: error:") for line in lines):
        return "wrong result", f"accepted (exit {run.code}); {repr(run)}"
    if left:
        return "files left", f"left {left}; {repr(run)}"
    if run.code != 2 or len(lines) != 1 or not lines[0].startswith("mjcplan: error: "):
        return "traceback", f"not one error line with exit 2: {repr(run)}"
    return "clean", lines[0]


def api_error(fn, expect_in_message: str | None = None) -> tuple[str, str]:
    """An API call that must raise an MjcplanError with a one-line message (naming ``expect_in_message``)."""
    try:
        result = fn()
    except MjcplanError as err:
        message = str(err)
        if "\n" in message or not message:
            return "traceback", f"not one line: {message!r}"
        if expect_in_message and expect_in_message not in message:
            return "wrong result", f"misleading message: {message}"
        return "clean", f"{type(err).__name__}: {message}"
    except Exception as err:  # noqa: BLE001
        return "traceback", f"{type(err).__name__}: {err}"[:300]
    return "wrong result", f"accepted: {str(result)[:200]}"


# ---------------------------------------------------------------------------------------------- fixtures

SCENE = "cabinet_upright"  # the quickest task to filter, plan and replay
ROBOT_START = "0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042"
OBJECT_START = "-0.2 0.565 0.96 0.70710678 0 -0.70710678 0"
OBJECT_GOAL = "0.15 0.565 0.9 1 0 0 0"


def scene_xml(start=f"{ROBOT_START} {OBJECT_START}", goal=f"{ROBOT_START} {OBJECT_GOAL}", table="0 0.77 0",
              obj=None, assets="") -> str:
    """cabinet_upright with absolute includes, keyframes and the table's place changeable."""
    obj = obj or (f'<frame pos="-0.2 0.565 0.96" quat="0.70710678 0 -0.70710678 0">'
                  f'<include file="{MJCF}/common/cabinet.xml"/></frame>')
    return textwrap.dedent(f"""\
        <mujoco model="variant">
          <include file="{MJCF}/mobile_xarm7.xml"/>
          <include file="{MJCF}/common/environment.xml"/>
          <asset>{assets}</asset>
          <worldbody>
            <frame pos="{table}"><include file="{MJCF}/common/work_table.xml"/></frame>
            {obj}
          </worldbody>
          <keyframe>
            <key name="start" qpos="{start}"/>
            <key name="goal" qpos="{goal}"/>
          </keyframe>
        </mujoco>
        """)


def write_scene(folder: Path, name: str, **variant) -> Path:
    path = folder / f"{name}.xml"
    path.write_text(scene_xml(**variant))
    return path


@functools.lru_cache(maxsize=None)
def plan_file() -> Path:
    """A plan of cabinet_upright, made once by ``mjcplan plan``."""
    folder = _ROOT / "fixture-plan"
    folder.mkdir(exist_ok=True)
    path = folder / "cabinet.plan.npz"
    run = cli("plan", SCENE, "--out", path)
    assert run.code == 0 and path.is_file(), repr(run)
    return path


@functools.lru_cache(maxsize=None)
def log_file() -> Path:
    """The replay log of :func:`plan_file`, made once by ``mjcplan replay --log``."""
    path = _ROOT / "fixture-log" / "cabinet.mcap"
    run = cli("replay", plan_file(), "--log", path)
    assert run.code in (0, 1) and path.is_file(), repr(run)
    return path


@functools.lru_cache(maxsize=None)
def loaded_plan():
    """(plan, scene) of :func:`plan_file`, through the API."""
    from mjcplan.files.planfile import load_plan

    plan, _ = load_plan(plan_file())
    return plan, shared_scene(SCENE)


@functools.lru_cache(maxsize=None)
def shared_scene(name: str):
    return mjcplan.load_scene(name)


def fresh_plan():
    """A copy of :func:`loaded_plan`'s plan whose trajectory arrays can be edited."""
    import copy

    plan, scene = loaded_plan()
    plan = copy.copy(plan)
    plan.robot_trajectory = copy.copy(plan.robot_trajectory)
    plan.robot_trajectory.qpos = plan.robot_trajectory.qpos.copy()
    return plan, scene


def rewrite_plan(folder: Path, drop=(), arrays=None, header=None, raw_header: bytes | None = None,
                 allow_pickle=False) -> Path:
    """A copy of :func:`plan_file` with arrays dropped or replaced and the header edited."""
    with np.load(plan_file(), allow_pickle=False) as data:
        contents = {k: data[k] for k in data.files if k not in drop}
    meta = json.loads(bytes(contents["header"]).decode())
    if header is not None:
        meta = header(meta)
    contents["header"] = np.frombuffer(raw_header if raw_header is not None else json.dumps(meta).encode(), dtype=np.uint8)
    for key, value in (arrays or {}).items():
        contents[key] = value(contents[key]) if callable(value) else value
    path = folder / "edited.plan.npz"
    with open(path, "wb") as f:
        np.savez(f, **contents)
    return path


def _fake_row(spec) -> dict:
    return {**thickness_table.asdict(spec), "success": True, "time": 0.1, "wall_time": 0.1, "iterations": 1,
            "nodes": 2, "path_length": 0.1, "path_steps": 2, "thickness_min": 0.01, "thickness_max": 0.01,
            "thickness_mean": 0.01, "reason": ""}


class FakeTrials:
    """An executor for thickness_table.run that makes rows without planning."""

    def rows(self, todo):
        for spec in todo:
            yield _fake_row(spec)

    def close(self):
        pass


def bench_specs(trials=3):
    return thickness_table.specs(["cabinet_upright"], ["0.015"], ["project"], trials, (10, 5, 1.0))


def resume(jsonl: Path, trials=3):
    """thickness_table.run on ``jsonl`` with fake rows; returns (rows read back, raw lines) or an outcome."""
    try:
        thickness_table.run(bench_specs(trials), jsonl, executor=FakeTrials(), progress=False)
    except Exception as err:  # noqa: BLE001
        return ("traceback", f"{type(err).__name__}: {err}"[:300]), None
    lines = jsonl.read_bytes().decode("utf-8", "replace").splitlines()
    rows = []
    for line in lines:
        with contextlib.suppress(json.JSONDecodeError):
            row = json.loads(line)
            if isinstance(row, dict) and "seed" in row:
                rows.append(row)
    return rows, lines


def complete(rows, trials=3) -> tuple[str, str]:
    seeds = sorted(r["seed"] for r in rows)
    if seeds == list(range(trials)):
        return "clean", f"rows for seeds {seeds}"
    if len(seeds) > len(set(seeds)):
        return "data lost", f"duplicated rows: seeds {seeds}"
    return "data lost", f"rows for seeds {seeds}, expected {list(range(trials))}"


# ---------------------------------------------------------------------------------------------- concurrency


@case("concurrency", "two LogWriters on one path, interleaved")
def _():
    from mjcplan.files.logfile import LogWriter, read_log

    path = workdir() / "x.mcap"
    first = LogWriter(path, {"run": "first"})
    second = LogWriter(path, {"run": "second"})
    try:
        first.write("/object_pose", 0.0, {"phase": "move"})
        second.write("/object_pose", 0.0, {"phase": "hold"})
        first.close()
        second.close()
        metadata, messages, _ = read_log(path)
    except Exception as err:  # noqa: BLE001
        with contextlib.suppress(Exception):
            second.abort()
        return "traceback", f"{type(err).__name__}: {err}"
    if metadata.get("run") != "second" or len(messages.get("/object_pose", [])) != 1:
        return "data lost", f"the log mixes the two writers: {metadata}, {messages}"
    left = [n for n in listing(path.parent) if n != "x.mcap"]
    return ("files left", str(left)) if left else ("clean", "each writer wrote a whole file; the last rename won")


@case("concurrency", "two runs into one --out")
def _():
    folder = workdir()
    out = folder / "out"
    runs = [spawn("run", SCENE, "--out", out, "--seed", str(seed), "-q") for seed in (0, 1)]
    results = [finish(p, 120) for p in runs]
    if any(r.code == "timeout" for r in results):
        return "hang", repr(results)
    if any("Traceback" in r.err for r in results):
        return "traceback", " | ".join(r.err.strip().splitlines()[-1] for r in results if "Traceback" in r.err)
    left = [n for n in listing(out) if "partial" in n or n.endswith(".lock")]
    if left:
        return "files left", str(left)
    succeeded = [r for r in results if r.code in (0, 1)]
    refused = [r for r in results if r.code == 2 and r.err.strip().startswith("mjcplan: error:") and len(r.err.strip().splitlines()) == 1]
    if len(succeeded) == 2:
        return "data lost", "both runs report their outputs in the same files"
    if len(succeeded) == 1 and len(refused) == 1:
        from mjcplan.files.logfile import read_log

        seed = 0 if results[0] is succeeded[0] else 1
        for name in (f"{SCENE}_with_table.mcap", f"{SCENE}_without_table.mcap"):
            if read_log(out / name)[0].get("seed") != str(seed):
                return "data lost", f"{name} is not the successful run's"
        return "clean", refused[0].err.strip()
    return "traceback", repr(results)


@case("concurrency", "two plans into one --out file")
def _():
    folder = workdir()
    out = folder / "p.npz"
    # The lower cabinet plans for about 5 s: the two processes surely overlap (the upright cabinet now plans in
    # 0.3 s, less than the spread of two interpreters' start-up, and the second then simply follows the first).
    runs = [spawn("plan", "cabinet_lower_table", "--out", out, "--seed", str(seed), "-q") for seed in (0, 1)]
    results = [finish(p, 120) for p in runs]
    if any("Traceback" in r.err for r in results):
        return "traceback", repr(results)
    left = [n for n in listing(folder) if n != "p.npz"]
    if left:
        return "files left", str(left)
    succeeded = [r for r in results if r.code == 0]
    if len(succeeded) == 2:
        return "data lost", "both report 'plan written to p.npz'; one of them was overwritten"
    refused = [r for r in results if r.code == 2 and r.err.strip().startswith("mjcplan: error:")]
    return ("clean", refused[0].err.strip()) if len(succeeded) == 1 and refused else ("traceback", repr(results))


@case("concurrency", "two benches into one --out")
def _():
    out = workdir()
    args = ["bench", "thickness", "--tasks", "cabinet_upright", "--thicknesses", "0.015", "0.03", "--samplers", "project",
            "--trials", "2", "--jobs", "1", "--out", out]
    runs = [spawn(*args) for _ in range(2)]
    results = [finish(p, 120) for p in runs]
    if any("Traceback" in r.err for r in results):
        return "traceback", repr(results)
    lines = (out / "thickness_table.jsonl").read_text().splitlines()
    keys = [tuple(json.loads(line)[k] for k in ("thickness", "seed")) for line in lines]
    if len(keys) != len(set(keys)):
        return "data lost", f"{len(keys)} rows for {len(set(keys))} trials"
    if len(keys) != 4:
        return "data lost", f"{len(keys)} rows, expected 4"
    if not any(r.code == 2 for r in results) and not all(r.code == 0 for r in results):
        return "traceback", repr(results)
    left = [n for n in listing(out) if n.endswith((".lock", ".partial", ".tmp"))]
    return ("files left", str(left)) if left else ("clean", "rows unique; " + " / ".join(r.err.strip()[-120:] for r in results if r.code == 2))


@case("concurrency", "a bench resumed twice in a row")
def _():
    jsonl = workdir() / "t.jsonl"
    resume(jsonl)
    rows, _ = resume(jsonl)
    return complete(rows) if isinstance(rows, list) else rows


# ---------------------------------------------------------------------------------------------- signals


def _signal_during_log(signum) -> tuple[str, str]:
    folder = workdir()
    log = folder / "logs" / "x.mcap"
    process = spawn("replay", plan_file(), "--log", log, "-q")
    started = wait_for(lambda: any("partial" in name for name in listing(log.parent)), 60, every=0.005)
    if not started:
        finish(process, 5)
        return "hang", "the log was never opened"
    time.sleep(0.05)
    if process.poll() is not None:
        return "clean", "(the replay ended before the signal: inconclusive)"
    os.kill(process.pid, signum)
    run = finish(process, 20)
    if run.code == "timeout":
        return "hang", "ignored the signal"
    if "Traceback" in run.err:
        return "traceback", run.err.strip().splitlines()[-1]
    left = listing(log.parent)
    if left:
        return "files left", f"{left} after {signal.Signals(signum).name}"
    if run.code == 0:
        return "wrong result", "exit 0 after a signal"
    return "clean", f"exit {run.code}: {run.err.strip()}"


@case("signals", "SIGTERM during a log write")
def _():
    return _signal_during_log(signal.SIGTERM)


@case("signals", "SIGHUP during a log write")
def _():
    return _signal_during_log(signal.SIGHUP)


@case("signals", "SIGINT during a log write")
def _():
    return _signal_during_log(signal.SIGINT)


@case("signals", "SIGKILL during a log write, then the same log again")
def _():
    folder = workdir()
    log = folder / "logs" / "x.mcap"
    process = spawn("replay", plan_file(), "--log", log, "-q")
    if not wait_for(lambda: any("partial" in name for name in listing(log.parent)), 60, every=0.005):
        finish(process, 5)
        return "hang", "the log was never opened"
    os.kill(process.pid, signal.SIGKILL)
    process.communicate()
    run = cli("replay", plan_file(), "--log", log, "-q")
    if run.exc is not None or run.code not in (0, 1):
        return "traceback", repr(run)
    left = [n for n in listing(log.parent) if n != "x.mcap"]
    return ("files left", f"{left} after a second run") if left else ("clean", "the killed run's partial file is gone")


@case("signals", "SIGTERM during planning")
def _():
    folder = workdir()
    # The paper's planner at 0.5 cm runs to its iteration limit (tens of seconds): still planning at 2 s on any
    # machine (the default plan of the unload can finish in under 2 s).
    process = spawn("plan", "tatami_unload", "--out", folder / "p.npz", "-q", "--sampler", "uniform", "--thickness", "0.005")
    time.sleep(2.0)
    os.kill(process.pid, signal.SIGTERM)
    run = finish(process, 20)
    if run.code == "timeout":
        return "hang", "ignored SIGTERM"
    if "Traceback" in run.err:
        return "traceback", run.err.strip().splitlines()[-1]
    if listing(folder):
        return "files left", str(listing(folder))
    return "clean", f"exit {run.code}"


BENCH_SIGNAL_ARGS = ["bench", "thickness", "--tasks", "cabinet_upright", "--samplers", "uniform", "project",
                     "--trials", "10", "--jobs", "2"]


def _bench_signal(signum) -> tuple[str, str]:
    """A two-process bench of 80 short trials, signalled once two rows are written: the parent must go
    within seconds, its workers too, the rows written must stay, every line whole."""
    out = workdir()
    jsonl = out / "thickness_table.jsonl"
    process = spawn(*BENCH_SIGNAL_ARGS, "--out", out)
    rows_seen = lambda: len(jsonl.read_text().splitlines()) if jsonl.is_file() else 0  # noqa: E731
    if not wait_for(lambda: rows_seen() >= 2 or process.poll() is not None, 90):
        kill_tree(process.pid)
        return "hang", "no rows after 90 s"
    workers = descendants(process.pid)
    if process.poll() is not None or len(workers) < 2:
        kill_tree(process.pid)
        finish(process, 5)
        return "clean", f"(inconclusive: the bench ended or had {len(workers)} workers)"
    before = rows_seen()
    sent = time.perf_counter()
    os.kill(process.pid, signum)
    try:
        process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        kill_tree(process.pid)
        process.communicate()
        return "hang", f"the bench was still running 15 s after {signal.Signals(signum).name}"
    parent_gone = time.perf_counter() - sent
    orphans_gone = wait_for(lambda: not any(alive(w) for w in workers), 10)
    if not orphans_gone:  # (they hold the parent's stderr open: end them before reading it)
        still = [w for w in workers if alive(w)]
        for w in still:
            with contextlib.suppress(OSError):
                os.kill(w, signal.SIGKILL)
        process.communicate()
        return "hang", f"{len(still)} worker processes still running 10 s after the parent went"
    _, err = process.communicate()
    if "Traceback" in err:
        return "traceback", err.strip().splitlines()[-1]
    lines = jsonl.read_text().splitlines()
    try:
        rows = [json.loads(line) for line in lines]
    except json.JSONDecodeError:
        return "data lost", "a torn row"
    if len(rows) < before:
        return "data lost", f"{before} rows before the signal, {len(rows)} after"
    keys = [(r["thickness"], r["sampler"], r["seed"]) for r in rows]
    if len(keys) != len(set(keys)):
        return "data lost", "duplicated rows"
    if signum != signal.SIGKILL and parent_gone > 10:
        return "hang", f"the parent took {parent_gone:.1f} s to go"
    left = [n for n in listing(out) if n != "thickness_table.jsonl"]
    if signum != signal.SIGKILL and left:
        return "files left", str(left)
    return "clean", f"parent gone in {parent_gone:.1f} s, workers gone, {len(rows)} rows kept ({before} before the signal)"


@case("signals", "SIGTERM to bench --jobs 2")
def _():
    return _bench_signal(signal.SIGTERM)


@case("signals", "SIGKILL to bench --jobs 2")
def _():
    return _bench_signal(signal.SIGKILL)


@case("signals", "SIGINT to the bench's parent")
def _():
    return _bench_signal(signal.SIGINT)


# ---------------------------------------------------------------------------------------------- jsonl


def _jsonl_with(tail: bytes, trials=3) -> tuple[str, str]:
    jsonl = workdir() / "t.jsonl"
    jsonl.write_bytes(tail)
    rows, _ = resume(jsonl, trials)
    return complete(rows, trials) if isinstance(rows, list) else rows


def _row_line(seed) -> bytes:
    return json.dumps(_fake_row(bench_specs()[seed])).encode()


@case("jsonl", "a torn last line")
def _():
    return _jsonl_with(_row_line(0) + b"\n" + _row_line(1)[:40])


@case("jsonl", "a whole last row without its newline")
def _():
    return _jsonl_with(_row_line(0) + b"\n" + _row_line(1))


@case("jsonl", "NUL bytes after a crash at the end")
def _():
    return _jsonl_with(_row_line(0) + b"\n" + b"\x00" * 64)


@case("jsonl", "a garbage line in the middle")
def _():
    return _jsonl_with(_row_line(0) + b"\n{not json\n" + _row_line(1) + b"\n")


@case("jsonl", "a line that is JSON but not a row")
def _():
    return _jsonl_with(_row_line(0) + b"\n[1, 2]\n\"text\"\n")


@case("jsonl", "a row without its keys")
def _():
    return _jsonl_with(_row_line(0) + b'\n{"task": "cabinet_upright"}\n')


@case("jsonl", "bytes that are not UTF-8")
def _():
    return _jsonl_with(_row_line(0) + b"\n\xff\xfe\xfa garbage\n")


@case("jsonl", "an empty file")
def _():
    return _jsonl_with(b"")


@case("jsonl", "the rows file is a directory")
def _():
    out = workdir()
    (out / "thickness_table.jsonl").mkdir()
    run = cli("bench", "thickness", "--tasks", "cabinet_upright", "--thicknesses", "0.015", "--samplers", "project",
              "--trials", "1", "--jobs", "1", "--out", out)
    return one_line_error(run, out, allowed=("thickness_table.jsonl",))


# ---------------------------------------------------------------------------------------------- --remove


def _run_remove(name) -> tuple[str, str]:
    out = workdir() / "out"
    run = cli("run", SCENE, "--out", out, "--remove", name, "-q")
    return one_line_error(run, out)


@case("remove", "run --remove a body that does not exist")
def _():
    return _run_remove("nope")


@case("remove", "run --remove the object")
def _():
    return _run_remove("object")


@case("remove", "run --remove a robot body")
def _():
    return _run_remove("link1")


@case("remove", "replay --remove a body that does not exist")
def _():
    folder = workdir()
    return one_line_error(cli("replay", plan_file(), "--remove", "nope", "--log", folder / "x.mcap"), folder)


@case("remove", "replay --remove table twice")
def _():
    folder = workdir()
    run = cli("replay", plan_file(), "--remove", "table", "--remove", "table", "--log", folder / "x.mcap", "--json")
    if run.code in (0, 1) and run.exc is None:
        variant = json.loads(run.out)["variant"]
        return ("clean", variant) if variant == "without table" else ("wrong result", variant)
    return one_line_error(run, folder)


@case("remove", "API: remove='table' as a string")
def _():
    plan, scene = loaded_plan()
    return api_error(lambda: mjcplan.replay(scene, plan, remove="table"), expect_in_message="'table'")


@case("remove", "API: remove=None")
def _():
    plan, scene = fresh_plan()
    plan.robot_trajectory.qpos = plan.robot_trajectory.qpos[:2]  # a short replay: None must mean nothing removed
    plan.object_path = plan.object_path[:2]
    try:
        from mjcplan.envs.schedule import ReplayTiming

        report = mjcplan.replay(scene, plan, remove=None, timing=ReplayTiming(0, 0, 0, 0, 0, 0))
    except MjcplanError as err:
        return "clean", f"{type(err).__name__}: {err}"
    except Exception as err:  # noqa: BLE001
        return "traceback", f"{type(err).__name__}: {err}"
    return ("clean", report.variant) if report.variant == "with everything" else ("wrong result", report.variant)


@case("remove", "API: remove a body that does not exist")
def _():
    plan, scene = loaded_plan()
    return api_error(lambda: mjcplan.replay(scene, plan, remove=("nope",)))


# ---------------------------------------------------------------------------------------------- deadline


def _plan_hangs(*extra) -> tuple[str, str]:
    folder = workdir()
    run = subprocess_cli("plan", "tatami_flip", "--sampler", "uniform", "--thickness", "0.005", "--max-iterations",
                         "100000000", "--out", folder / "p.npz", "-q", *extra, timeout=20)
    return one_line_error(run, folder)


@case("deadline", "--max-time nan")
def _():
    return _plan_hangs("--max-time", "nan")


@case("deadline", "--max-time inf")
def _():
    return _plan_hangs("--max-time", "inf")


@case("deadline", "--max-time 0")
def _():
    folder = workdir()
    return one_line_error(cli("plan", SCENE, "--max-time", "0", "--out", folder / "p.npz"), folder)


@case("deadline", "--max-time -1")
def _():
    folder = workdir()
    return one_line_error(cli("plan", SCENE, "--max-time", "-1", "--out", folder / "p.npz"), folder)


@case("deadline", "--max-iterations 0")
def _():
    folder = workdir()
    return one_line_error(cli("plan", SCENE, "--max-iterations", "0", "--out", folder / "p.npz"), folder)


@case("deadline", "API: RRTLimits(max_time=nan)")
def _():
    outcome = api_error(lambda: mjcplan.RRTLimits(max_time=float("nan")))
    # accepted, it bounds nothing: the --max-time nan case shows the run that follows
    return ("hang", outcome[1]) if outcome[0] == "wrong result" else outcome


@case("deadline", "API: RRTLimits(0, 0, 0)")
def _():
    scene = shared_scene(SCENE)
    return api_error(lambda: mjcplan.plan(scene, limits=mjcplan.RRTLimits(0, 0, 0), optimise_motion=False))


@case("deadline", "API: RRTLimits(-5, 350, 10)")
def _():
    scene = shared_scene(SCENE)
    return api_error(lambda: mjcplan.plan(scene, limits=mjcplan.RRTLimits(-5, 350, 10.0), optimise_motion=False))


@case("deadline", "API: RRTLimits('100', 350, 10)")
def _():
    scene = shared_scene(SCENE)
    return api_error(lambda: mjcplan.plan(scene, limits=mjcplan.RRTLimits("100", 350, 10.0), optimise_motion=False))


@case("deadline", "API: limits as a tuple")
def _():
    scene = shared_scene(SCENE)
    return api_error(lambda: mjcplan.plan(scene, limits=(100, 350, 10.0), optimise_motion=False))


@case("deadline", "grasp filtering inside max_time")
def _():
    # A new Scene: its grasps are filtered again. A third of what that takes here is the budget, so the
    # deadline falls inside the filtering on any machine.
    filtering = mjcplan.plan(mjcplan.load_scene("tatami_unload"), optimise_motion=False).stats["time_grasps"]
    scene, budget = mjcplan.load_scene("tatami_unload"), filtering / 3
    start = time.perf_counter()
    try:
        result = mjcplan.plan(scene, limits=mjcplan.RRTLimits(max_time=budget), optimise_motion=False)
    except Exception as err:  # noqa: BLE001
        return "traceback", f"{type(err).__name__}: {err}"
    elapsed = time.perf_counter() - start
    if elapsed > budget + 0.5:
        return "hang", f"max_time {budget:.2f} s, the call took {elapsed:.1f} s"
    if result.success or "grasp filtering" not in result.reason:
        return "wrong result", f"max_time {budget:.2f} s, a third of the filtering: {result.success}, {result.reason[:80]}"
    return "clean", f"{elapsed:.2f} s: {result.reason}"


@case("deadline", "grasp annotation inside max_time (nothing cached)")
def _():
    from mjcplan.grasping.annotation import annotate_grasps

    scene = mjcplan.load_scene("tatami_unload")
    started = time.perf_counter()
    annotate_grasps(scene, use_cache=False)  # what the annotation takes here: a third of it is the budget
    budget = (time.perf_counter() - started) / 3
    cache = os.environ["MJCPLAN_CACHE"]
    os.environ["MJCPLAN_CACHE"] = str(workdir())  # empty: the annotation itself runs
    start = time.perf_counter()
    try:
        result = mjcplan.plan(scene, limits=mjcplan.RRTLimits(max_time=budget), optimise_motion=False)
    except Exception as err:  # noqa: BLE001
        return "traceback", f"{type(err).__name__}: {err}"
    finally:
        os.environ["MJCPLAN_CACHE"] = cache
    elapsed = time.perf_counter() - start
    if elapsed > budget + 0.5:
        return "hang", f"max_time {budget:.2f} s, the call took {elapsed:.1f} s"
    if result.success or "annotation" not in result.reason:
        return "wrong result", f"max_time {budget:.2f} s, a third of the annotation: {result.success}, {result.reason[:80]}"
    return "clean", f"{elapsed:.2f} s: {result.reason[:80]}"


@functools.lru_cache(maxsize=None)
def big_mesh_scene() -> Path:
    import trimesh

    folder = _ROOT / "fixture-mesh"
    folder.mkdir(exist_ok=True)
    mesh = trimesh.creation.uv_sphere(radius=0.12, count=[160, 160])  # 98560 faces
    mesh.export(folder / "blob.stl")
    obj = '<body name="object" pos="0 0.6 0.9"><freejoint/><geom type="mesh" mesh="blob" mass="2"/></body>'
    return write_scene(folder, "blob", start=f"{ROBOT_START} 0 0.6 0.9 1 0 0 0", goal=f"{ROBOT_START} 0.2 0.6 0.9 1 0 0 0",
                       obj=obj, assets=f'<mesh name="blob" file="{folder / "blob.stl"}"/>')


@case("deadline", "a 100k-face object under --max-time 5")
def _():
    folder = workdir()
    scene = big_mesh_scene()
    start = time.perf_counter()
    run = subprocess_cli("plan", scene, "--max-time", "5", "--out", folder / "p.npz", "-q", timeout=20)
    if run.code == "timeout":
        return "hang", f"still planning after {time.perf_counter() - start:.0f} s under --max-time 5"
    if run.code == 1 and run.seconds < 10 and "Traceback" not in run.err:
        return "clean", f"failed within the budget: {run.out.strip()[-200:]}"
    return one_line_error(run, folder)


# ---------------------------------------------------------------------------------------------- silent


@case("silent", "a keyframe with too few numbers")
def _():
    path = write_scene(workdir(), "short", goal=ROBOT_START)
    return api_error(lambda: mjcplan.load_scene(path).goal_pose, expect_in_message="goal")


@case("silent", "plan with a keyframe with too few numbers")
def _():
    folder = workdir()
    path = write_scene(folder, "short", goal=ROBOT_START)
    return one_line_error(cli("plan", path, "--out", folder / "p.npz", "-q"), folder, allowed=("short.xml",))


@case("silent", "a keyframe with too many numbers")
def _():
    path = write_scene(workdir(), "long", goal=f"{ROBOT_START} {OBJECT_GOAL} 0 0")
    return api_error(lambda: mjcplan.load_scene(path))


@case("silent", "a keyframe joint outside its range")
def _():
    path = write_scene(workdir(), "range", start=f"0 0 0 1.5708 -0.5 0 5.0 0 1.3 0 0.042 0.042 {OBJECT_START}")
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="joint4")


@case("silent", "a keyframe base_x outside its range")
def _():
    path = write_scene(workdir(), "base", goal=f"4.0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042 {OBJECT_GOAL}")
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="base_x")


@case("silent", "a keyframe quaternion not of unit norm")
def _():
    path = write_scene(workdir(), "quat", goal=f"{ROBOT_START} 0.15 0.565 0.9 2 0 0 0")
    try:  # MuJoCo normalises every MJCF quaternion, keyframes too: [2, 0, 0, 0] is the identity
        quat = mjcplan.load_scene(path).goal_pose[3:]
    except MjcplanError as err:
        return "clean", str(err)
    return ("clean", "normalised, as MuJoCo does") if np.allclose(quat, [1, 0, 0, 0]) else ("wrong result", str(quat))


def _replay_against(folder: Path, scene_path: str, scene_name: str | None = None) -> Run:
    def header(meta):
        meta["scene_path"] = scene_path
        if scene_name is not None:
            meta["scene_name"] = scene_name
        return meta

    return cli("replay", rewrite_plan(folder, header=header), "--json")


@case("silent", "a plan file replayed against another scene")
def _():
    folder = workdir()
    run = _replay_against(folder, str(MJCF / "scenes" / "tatami_flip.xml"))
    return one_line_error(run, folder, allowed=("edited.plan.npz",))


@case("silent", "a plan file whose scene was edited since")
def _():
    folder = workdir()
    moved = write_scene(folder, SCENE, table="0 0.80 0")  # the table 3 cm further away
    run = _replay_against(folder, str(moved))
    return one_line_error(run, folder, allowed=("edited.plan.npz", f"{SCENE}.xml"))


@case("silent", "a plan file of a scene gone, named like another built-in")
def _():
    folder = workdir()
    run = _replay_against(folder, str(folder / "gone.xml"), scene_name="tatami_unload")
    return one_line_error(run, folder, allowed=("edited.plan.npz",))


@case("silent", "a plan file with its scene copied elsewhere (same scene)")
def _():
    folder = workdir()
    copy = write_scene(folder, SCENE)
    run = _replay_against(folder, str(copy))
    if run.exc is None and run.code in (0, 1) and "Traceback" not in run.err:
        return "clean", json.loads(run.out)["verdict"][:80]
    return "wrong result", f"the same scene refused: {run!r}"


@case("silent", "API: a NaN trajectory")
def _():
    plan, scene = fresh_plan()
    plan.robot_trajectory.qpos[5, scene.robot.arm_qpos_adr[1]] = np.nan
    try:
        report = mjcplan.replay(scene, plan)
    except MjcplanError as err:
        return "clean", str(err)
    except Exception as err:  # noqa: BLE001
        return "traceback", f"{type(err).__name__}: {err}"
    return "wrong result", report.verdict[:120]


@case("silent", "a plan file with a NaN trajectory")
def _():
    folder = workdir()

    def poison(qpos):
        qpos = qpos.copy()
        qpos[5, 4] = np.nan
        return qpos

    run = cli("replay", rewrite_plan(folder, arrays={"trajectory_qpos": poison}), "--json")
    return one_line_error(run, folder, allowed=("edited.plan.npz",))


@case("silent", "API: a plan replayed in another scene")
def _():
    plan, _ = loaded_plan()
    other = shared_scene("tatami_flip")
    return api_error(lambda: mjcplan.replay(other, plan).verdict)


@case("silent", "API: max_grasps=0")
def _():
    scene = shared_scene(SCENE)
    return api_error(lambda: mjcplan.plan(scene, max_grasps=0, optimise_motion=False).reason)


@case("silent", "API: max_grasps=-1")
def _():
    scene = shared_scene(SCENE)
    return api_error(lambda: mjcplan.plan(scene, max_grasps=-1, optimise_motion=False).reason)


# ---------------------------------------------------------------------------------------------- CLI


@case("cli", "NaN in a robot joint of a keyframe")
def _():
    folder = workdir()
    path = write_scene(folder, "nan", start=f"0 0 0 1.5708 nan 0 0.8 0 1.3 0 0.042 0.042 {OBJECT_START}")
    return one_line_error(cli("plan", path, "--out", folder / "p.npz"), folder, allowed=("nan.xml",))


@case("cli", "--seed -1")
def _():
    folder = workdir()
    run = cli("plan", SCENE, "--seed", "-1", "--out", folder / "p.npz")
    outcome = one_line_error(run, folder)
    return ("wrong result", "validated after planning: " + outcome[1]) if outcome[0] == "clean" and run.seconds > 0.5 else outcome


@case("cli", "--seed 2**64")
def _():
    folder = workdir()
    run = cli("plan", SCENE, "--seed", str(2**64), "--out", folder / "p.npz", "--max-time", "20")
    if run.code == 0 and run.exc is None and (folder / "p.npz").is_file():
        return "clean", "planned: numpy seeds take any integer >= 0"
    return one_line_error(run, folder)


@case("cli", "render --frames 0")
def _():
    folder = workdir()
    return one_line_error(cli("render", plan_file(), "--out", folder / "f.png", "--frames", "0"), folder)


@case("cli", "render --frames -2")
def _():
    folder = workdir()
    return one_line_error(cli("render", plan_file(), "--out", folder / "f.png", "--frames", "-2"), folder)


@case("cli", "replay --log a directory")
def _():
    folder = workdir()
    (folder / "x.mcap").mkdir()
    return one_line_error(cli("replay", plan_file(), "--log", folder / "x.mcap"), folder, allowed=("x.mcap",))


@case("cli", "inspect --plot a directory")
def _():
    folder = workdir()
    (folder / "p.png").mkdir()
    return one_line_error(cli("inspect", log_file(), "--plot", folder / "p.png"), folder, allowed=("p.png",))


@case("cli", "inspect --csv a directory")
def _():
    folder = workdir()
    (folder / "s.csv").mkdir()
    return one_line_error(cli("inspect", log_file(), "--csv", folder / "s.csv"), folder, allowed=("s.csv",))


@case("cli", "render --out a directory")
def _():
    folder = workdir()
    (folder / "f.png").mkdir()
    return one_line_error(cli("render", plan_file(), "--out", folder / "f.png"), folder, allowed=("f.png",))


@case("cli", "plan --out a directory")
def _():
    folder = workdir()
    (folder / "p.npz").mkdir()
    run = cli("plan", SCENE, "--out", folder / "p.npz")
    outcome = one_line_error(run, folder, allowed=("p.npz",))
    return ("wrong result", "validated after planning: " + outcome[1]) if outcome[0] == "clean" and run.seconds > 0.5 else outcome


@case("cli", "run --out where a log's name is a directory")
def _():
    out = workdir()
    (out / f"{SCENE}_with_table.mcap").mkdir()
    return one_line_error(cli("run", SCENE, "--out", out, "-q"), out, allowed=(f"{SCENE}_with_table.mcap",))


@case("cli", "run --out an existing file")
def _():
    folder = workdir()
    (folder / "out").write_text("mine")
    return one_line_error(cli("run", SCENE, "--out", folder / "out"), folder, allowed=("out",))


@case("cli", "run --grip-force nan")
def _():
    out = workdir() / "out"
    return one_line_error(cli("run", SCENE, "--out", out, "--grip-force", "nan", "-q"), out)


@case("cli", "run --grip-force -5")
def _():
    out = workdir() / "out"
    return one_line_error(cli("run", SCENE, "--out", out, "--grip-force", "-5", "-q"), out)


@case("cli", "replay --grip-force 0")
def _():
    folder = workdir()
    return one_line_error(cli("replay", plan_file(), "--grip-force", "0", "--log", folder / "x.mcap"), folder)


@case("cli", "--thickness-cm nan")
def _():
    folder = workdir()
    return one_line_error(cli("plan", SCENE, "--thickness-cm", "nan", "--out", folder / "p.npz"), folder)


@case("cli", "--thickness 2 (metres, meant cm)")
def _():
    folder = workdir()
    return one_line_error(cli("plan", SCENE, "--thickness", "2", "--out", folder / "p.npz"), folder)


@case("cli", "render --out film.gif")
def _():
    folder = workdir()
    return one_line_error(cli("render", plan_file(), "--out", folder / "film.gif"), folder)


@case("cli", "inspect --csv with two logs")
def _():
    folder = workdir()
    return one_line_error(cli("inspect", log_file(), log_file(), "--csv", folder / "s.csv"), folder)


@case("cli", "inspect a directory")
def _():
    return one_line_error(cli("inspect", workdir()))


@case("cli", "inspect a missing log")
def _():
    return one_line_error(cli("inspect", workdir() / "nope.mcap"))


@case("cli", "an unknown scene")
def _():
    folder = workdir()
    return one_line_error(cli("plan", "no_such_task", "--out", folder / "p.npz"), folder)


@case("cli", "an unknown executor")
def _():
    out = workdir()
    return one_line_error(cli("bench", "thickness", "--executor", "spark", "--tasks", "cabinet_upright", "--out", out), out)


@case("cli", "bench --trials 0 over an existing table")
def _():
    out = workdir()
    (out / "thickness_table.md").write_text("# my table\n")
    run = cli("bench", "thickness", "--trials", "0", "--out", out)
    if (out / "thickness_table.md").read_text() != "# my table\n":
        return "data lost", "the table was overwritten with an empty one"
    return one_line_error(run, out, allowed=("thickness_table.md",))


@case("cli", "bench --jobs 0")
def _():
    out = workdir()
    run = cli("bench", "thickness", "--jobs", "0", "--tasks", "cabinet_upright", "--thicknesses", "0.015", "--samplers",
              "project", "--trials", "1", "--out", out)
    if run.code == 0 and run.exc is None:
        return "clean", "(taken as one process)"
    return one_line_error(run, out)


@case("cli", "bench --out an existing file")
def _():
    folder = workdir()
    (folder / "out").write_text("mine")
    return one_line_error(cli("bench", "thickness", "--out", folder / "out"), folder, allowed=("out",))


@case("cli", "inspect ... | head")
def _():
    shell = f"{' '.join(command('inspect', log_file()))} | head -n 0"  # head leaves before mjcplan writes
    run = subprocess.run(shell, shell=True, capture_output=True, text=True, env=env(), timeout=60)
    if run.stderr.strip():
        return "traceback", run.stderr.strip().splitlines()[-1][:200]
    return "clean", run.stdout.strip()[:80]


@case("cli", "scenes | head")
def _():
    shell = f"{' '.join(command('scenes'))} | head -n 0"
    run = subprocess.run(shell, shell=True, capture_output=True, text=True, env=env(), timeout=60)
    return ("traceback", run.stderr.strip()[-200:]) if run.stderr.strip() else ("clean", run.stdout.strip()[:80])


def _limited_file_size(limit: int):
    def limit_and_ignore():
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit then fails with EFBIG, as on a full disk

    return limit_and_ignore


@case("cli", "a full disk while writing the log")
def _():
    folder = workdir()
    run = subprocess_cli("replay", plan_file(), "--log", folder / "x.mcap", "-q", preexec_fn=_limited_file_size(200_000))
    return one_line_error(run, folder)


@case("cli", "a full disk while writing the plan")
def _():
    folder = workdir()
    run = subprocess_cli("plan", SCENE, "--out", folder / "p.npz", "-q", preexec_fn=_limited_file_size(20_000))
    return one_line_error(run, folder)


@case("cli", "a ball too large for the gripper")
def _():
    import trimesh

    folder = workdir()
    trimesh.creation.uv_sphere(radius=0.12, count=[24, 24]).export(folder / "ball.stl")
    obj = '<body name="object" pos="0 0.6 0.9"><freejoint/><geom type="mesh" mesh="ball" mass="2"/></body>'
    path = write_scene(folder, "ball", start=f"{ROBOT_START} 0 0.6 0.9 1 0 0 0", goal=f"{ROBOT_START} 0.2 0.6 0.9 1 0 0 0",
                       obj=obj, assets=f'<mesh name="ball" file="{folder / "ball.stl"}"/>')
    cache = os.environ["MJCPLAN_CACHE"]
    os.environ["MJCPLAN_CACHE"] = str(folder / "cache")  # annotate it, not read an annotation cached earlier
    try:
        run = cli("plan", path, "--out", folder / "p.npz", "-q")
    finally:
        os.environ["MJCPLAN_CACHE"] = cache
    if run.code == 1 and run.exc is None and "planning failed" in run.out:
        return "clean", run.out.strip()[-120:]
    return one_line_error(run, folder, allowed=("ball.stl", "ball.xml", "cache"))


@case("cli", "a grasp cache folder that cannot be written")
def _():
    folder = workdir()
    (folder / "file").write_text("not a folder")
    cache = os.environ["MJCPLAN_CACHE"]
    os.environ["MJCPLAN_CACHE"] = str(folder / "file" / "cache")
    try:
        run = cli("plan", SCENE, "--out", folder / "p.npz", "-q")
    finally:
        os.environ["MJCPLAN_CACHE"] = cache
    if run.code == 0 and run.exc is None and (folder / "p.npz").is_file():
        return "clean", "planned without the cache"
    return one_line_error(run, folder, allowed=("file",))


@case("cli", "a non-MCAP log")
def _():
    folder = workdir()
    (folder / "fake.mcap").write_text("not a log")
    return one_line_error(cli("inspect", folder / "fake.mcap", "--plot", folder / "x.png"), folder, allowed=("fake.mcap",))


# ---------------------------------------------------------------------------------------------- plan files


def _replay_malformed(**edit) -> tuple[str, str]:
    folder = workdir()
    path = rewrite_plan(folder, **edit)
    return one_line_error(cli("replay", path, "--log", folder / "x.mcap"), folder, allowed=("edited.plan.npz",))


@case("planfile", "an array missing")
def _():
    return _replay_malformed(drop=("trajectory_qpos",))


@case("planfile", "qpos of the wrong width")
def _():
    return _replay_malformed(arrays={"trajectory_qpos": lambda q: q[:, :5]})


@case("planfile", "an object path of six columns")
def _():
    return _replay_malformed(arrays={"plan_object_path": lambda p: p[:, :6]})


@case("planfile", "qpos and object path of different lengths")
def _():
    return _replay_malformed(arrays={"trajectory_qpos": lambda q: q[:10]})


@case("planfile", "a grasp pose of three numbers")
def _():
    return _replay_malformed(arrays={"grasp_tcp_in_object": lambda g: g[:3]})


@case("planfile", "strings where numbers belong")
def _():
    return _replay_malformed(arrays={"trajectory_qpos": lambda q: q.astype(str)})


@case("planfile", "a header without 'success'")
def _():
    def drop(meta):
        del meta["success"]
        return meta

    return _replay_malformed(header=drop)


@case("planfile", "a header that is a JSON list")
def _():
    return _replay_malformed(raw_header=b"[1, 2, 3]")


@case("planfile", "a header that is not JSON")
def _():
    return _replay_malformed(raw_header=b"\xff\x00not json")


@case("planfile", "a truncated plan file")
def _():
    folder = workdir()
    (folder / "cut.npz").write_bytes(plan_file().read_bytes()[:1000])
    return one_line_error(cli("replay", folder / "cut.npz"), folder, allowed=("cut.npz",))


@case("planfile", "an empty plan file")
def _():
    folder = workdir()
    (folder / "empty.npz").write_bytes(b"")
    return one_line_error(cli("replay", folder / "empty.npz"), folder, allowed=("empty.npz",))


@case("planfile", "render a plan with a malformed trajectory")
def _():
    folder = workdir()
    path = rewrite_plan(folder, arrays={"trajectory_qpos": lambda q: q[:, :5]})
    return one_line_error(cli("render", path, "--out", folder / "f.png"), folder, allowed=("edited.plan.npz",))


# ---------------------------------------------------------------------------------------------- API


def _pose():
    return shared_scene(SCENE).start_pose


@case("api", "classify: a pose that is a string")
def _():
    return api_error(lambda: mjcplan.classify(shared_scene(SCENE), "not a pose"))


@case("api", "classify: a pose with a string in it")
def _():
    return api_error(lambda: mjcplan.classify(shared_scene(SCENE), [0, 0, "z", 1, 0, 0, 0]))


@case("api", "classify: a pose that is a dict")
def _():
    return api_error(lambda: mjcplan.classify(shared_scene(SCENE), {"x": 1.0}))


@case("api", "classify: a pose of None")
def _():
    return api_error(lambda: mjcplan.classify(shared_scene(SCENE), None))


@case("api", "classify: thickness 'abc'")
def _():
    return api_error(lambda: mjcplan.classify(shared_scene(SCENE), _pose(), thickness="abc"))


@case("api", "min_hand_force: a pose that is a string")
def _():
    scene = shared_scene(SCENE)
    contacts = mjcplan.classify(scene, _pose(), 0.01).contacts
    return api_error(lambda: mjcplan.min_hand_force(scene, "pose", contacts, np.zeros(3)))


@case("api", "plan: seed -1")
def _():
    return api_error(lambda: mjcplan.plan(shared_scene(SCENE), seed=-1, optimise_motion=False))


@case("api", "plan: seed 1.5")
def _():
    return api_error(lambda: mjcplan.plan(shared_scene(SCENE), seed=1.5, optimise_motion=False))


@case("api", "plan: seed '7'")
def _():
    return api_error(lambda: mjcplan.plan(shared_scene(SCENE), seed="7", optimise_motion=False))


@case("api", "plan: a numpy Generator as the seed")
def _():
    try:
        result = mjcplan.plan(shared_scene(SCENE), seed=np.random.default_rng(0), optimise_motion=False)
    except Exception as err:  # noqa: BLE001
        return "traceback", f"{type(err).__name__}: {err}"
    return ("clean", "planned") if result.success else ("wrong result", result.reason)


@case("api", "plan: thickness None")
def _():
    return api_error(lambda: mjcplan.plan(shared_scene(SCENE), thickness=None, optimise_motion=False))


@case("api", "plan: thickness [0.01]")
def _():
    return api_error(lambda: mjcplan.plan(shared_scene(SCENE), thickness=[0.01], optimise_motion=False))


@case("api", "plan: sampler None")
def _():
    return api_error(lambda: mjcplan.plan(shared_scene(SCENE), sampler=None, optimise_motion=False))


@case("api", "plan: a scene name instead of a Scene")
def _():
    return api_error(lambda: mjcplan.plan(SCENE, optimise_motion=False))


@case("api", "replay: log_rate=0")
def _():
    plan, scene = loaded_plan()
    return api_error(lambda: mjcplan.replay(scene, plan, log_rate=0))


@case("api", "replay: log_rate=nan")
def _():
    plan, scene = loaded_plan()
    return api_error(lambda: mjcplan.replay(scene, plan, log_rate=float("nan")))


@case("api", "replay: grip_force '30'")
def _():
    plan, scene = loaded_plan()
    return api_error(lambda: mjcplan.replay(scene, plan, grip_force="30"))


@case("api", "replay: torque_limits None")
def _():
    plan, scene = loaded_plan()
    return api_error(lambda: mjcplan.replay(scene, plan, torque_limits=None))


@case("api", "replay: a plan file name instead of a plan")
def _():
    _, scene = loaded_plan()
    return api_error(lambda: mjcplan.replay(scene, str(plan_file())))


@case("api", "replay: qpos of the wrong width")
def _():
    plan, scene = fresh_plan()
    plan.robot_trajectory.qpos = plan.robot_trajectory.qpos[:, :5]
    return api_error(lambda: mjcplan.replay(scene, plan))


@case("api", "load_scene(123)")
def _():
    return api_error(lambda: mjcplan.load_scene(123))


@case("api", "load_scene(None)")
def _():
    return api_error(lambda: mjcplan.load_scene(None))


@case("api", "load_scene of a directory")
def _():
    return api_error(lambda: mjcplan.load_scene(workdir()))


@case("api", "load_scene of a missing file")
def _():
    return api_error(lambda: mjcplan.load_scene(workdir() / "nope.xml"))


# ---------------------------------------------------------------------------------------------- the tests


def test_plan_file_keeps_every_array_and_the_scene_fingerprint():
    from mjcplan.files.planfile import load_plan, save_plan

    plan, scene = loaded_plan()
    assert len(plan.static_hand_forces) == len(plan.object_path) > 0
    assert plan.scene_fingerprint == scene.fingerprint
    path = save_plan(plan, scene, workdir() / "again.npz")
    again, scene_path = load_plan(path, scene=scene)
    assert scene_path == str(scene.path.resolve())
    for name in ("object_path", "hand_forces", "hand_torques", "static_hand_forces", "thicknesses", "contact_counts"):
        np.testing.assert_array_equal(getattr(again, name), getattr(plan, name))
    for name in ("qpos", "arm_q", "predicted_torques", "step_times"):
        np.testing.assert_array_equal(getattr(again.robot_trajectory, name), getattr(plan.robot_trajectory, name))
        np.testing.assert_array_equal(getattr(again.baseline_trajectory, name), getattr(plan.baseline_trajectory, name))
    assert again.grasp.index == plan.grasp.index and again.seed == plan.seed and again.stats == plan.stats
    assert listing(path.parent) == ["again.npz"]


def test_a_version_1_plan_file_still_loads_with_a_warning(caplog):
    from mjcplan.files.planfile import check_scene, load_plan

    def version_1(meta):
        return {k: v for k, v in meta.items() if k not in ("format", "version", "scene_fingerprint")}

    path = rewrite_plan(workdir(), drop=("plan_static_hand_forces",), header=version_1)
    plan, _ = load_plan(path)
    assert plan.static_hand_forces.shape == (0, 3)
    check_scene(plan, shared_scene(SCENE), path)
    assert "no scene fingerprint" in caplog.text


def test_fingerprint_ignores_the_file_path_and_sees_an_edit():
    folder = workdir()
    same, moved = write_scene(folder, "same"), write_scene(folder, "moved", table="0 0.771 0")
    fingerprint = shared_scene(SCENE).fingerprint
    assert mjcplan.load_scene(same).fingerprint == fingerprint != mjcplan.load_scene(moved).fingerprint


def test_output_lock_refuses_a_second_holder_and_leaves_nothing():
    from mjcplan.atomic import OutputLock
    from mjcplan.errors import OutputBusy

    target = workdir() / "out.npz"
    with OutputLock([target]):
        with pytest.raises(OutputBusy, match="another mjcplan"):
            OutputLock([target]).acquire()
    assert listing(target.parent) == []
    with OutputLock([target]):  # free again
        pass


def test_atomic_write_removes_its_temp_and_stale_ones_of_dead_processes():
    from mjcplan.atomic import atomic_write

    target = workdir() / "x.png"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True).stdout.strip()
    stale = target.with_name(f".x.png.{dead}-abcdef.partial.png")
    stale.write_text("left by a killed run")
    with pytest.raises(RuntimeError), atomic_write(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert listing(target.parent) == []
    with atomic_write(target) as tmp:
        tmp.write_text("whole")
    assert target.read_text() == "whole" and listing(target.parent) == ["x.png"]


def test_sigterm_raises_interrupted_and_handlers_come_back():
    from mjcplan.atomic import exit_code, signals_as_interrupt
    from mjcplan.errors import Interrupted

    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(Interrupted) as caught, signals_as_interrupt():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(1)
    assert exit_code(caught.value) == 143 and isinstance(caught.value, KeyboardInterrupt)
    assert signal.getsignal(signal.SIGTERM) is before


def test_grasp_annotation_face_budget():
    from mjcplan.errors import ParameterError
    from mjcplan.grasping.annotation import annotate_grasps

    scene = shared_scene(SCENE)
    with pytest.raises(ParameterError, match="decimate"):
        annotate_grasps(scene, use_cache=False, max_faces=10)


def test_jsonl_repair_keeps_whole_rows_and_cuts_torn_ones():
    jsonl = workdir() / "t.jsonl"
    jsonl.write_bytes(_row_line(0) + b"\n" + _row_line(1))
    thickness_table.repair_tail(jsonl)
    assert [r["seed"] for r in thickness_table.load_rows(jsonl)] == [0, 1] and jsonl.read_bytes().endswith(b"\n")
    jsonl.write_bytes(_row_line(0) + b"\n" + _row_line(1)[:30])
    thickness_table.repair_tail(jsonl)
    assert jsonl.read_bytes() == _row_line(0) + b"\n"


@pytest.mark.parametrize("name", list(CASES))
def test_catalogue(name):
    outcome, detail = CASES[name][1]()
    assert outcome == "clean", f"{name}: {outcome}: {detail}"


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description="Run the robustness catalogue and count the outcomes.")
    parser.add_argument("-k", default="", help="only the cases whose id contains this text")
    args = parser.parse_args(argv)
    results = []
    for name, (klass, fn) in CASES.items():
        if args.k not in name:
            continue
        start = time.perf_counter()
        try:
            outcome, detail = fn()
        except Exception as err:  # noqa: BLE001 - a broken case is counted, not fatal
            outcome, detail = "traceback", f"(the case itself failed) {type(err).__name__}: {err}"
        results.append((klass, name, outcome, detail))
        print(f"{outcome:<12} {time.perf_counter() - start:6.1f} s  {name}: {str(detail)[:160]}", flush=True)
    counts = {o: sum(1 for r in results if r[2] == o) for o in OUTCOMES}
    print(f"\n{len(results)} cases: " + ", ".join(f"{n} {o}" for o, n in counts.items()))
    classes = sorted({r[0] for r in results})
    print("\n| class | cases | " + " | ".join(OUTCOMES) + " |\n|---|---|" + "---|" * len(OUTCOMES))
    for klass in classes:
        mine = [r for r in results if r[0] == klass]
        print(f"| {klass} | {len(mine)} | " + " | ".join(str(sum(1 for r in mine if r[2] == o)) for o in OUTCOMES) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
