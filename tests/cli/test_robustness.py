"""Robustness catalogue: hostile inputs and situations, tried as a new user would.

Every case does one hostile thing and returns ``(outcome, detail)``, the outcome one of
``clean``, ``traceback`` (a raw Python error, or messy error output), ``data lost`` (rows or files lost
or mixed up), ``files left`` (a partial or stale output after an error), ``hang`` (an ignored limit,
processes left running) or ``wrong result`` (a silent wrong answer). The tests require ``clean``.

Classes: ``concurrency``, ``signals``, ``jsonl``, ``remove``, ``deadline``, ``silent``, ``cli`` (CLI
tracebacks), ``api`` (raw Python errors through the API, inputs of the wrong shape, type or finiteness),
``planfile`` (malformed plan files); ``overwrite`` (an output that is one of the command's inputs, by
name, link or hard link), ``cache`` (grasp-cache entries that are damaged, and odd ``MJCPLAN_CACHE``
values), ``scene`` (scenes the loader must read as MuJoCo compiled them: unnamed geoms, other moving
bodies, degrees, zero quaternions, NaN, an object in millimetres), ``logs`` (logs and plans that are not
ours or are degenerate), ``bench`` (an executor lost mid-run), ``limits`` (output names the file system
refuses, found before any work). Signal and concurrency cases run real subprocesses; the rest call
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
import stat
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


def _default_sigint() -> None:
    """In the child: Ctrl-C's default action, as a terminal's process has it (a suite run in the background of a
    non-interactive shell inherits SIGINT ignored, and every SIGINT case would then read as a hang)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def spawn(*argv, **options) -> subprocess.Popen:
    options.setdefault("preexec_fn", _default_sigint)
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
    # Both with seed 0, which plans on its first grasp: seed 1 ran out of its time under load (101 s), and a
    # plan that fails writes nothing, so there was nothing to contend for.
    runs = [spawn("plan", "cabinet_lower_table", "--out", out, "--seed", "0", "-q") for _ in range(2)]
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


# ---------------------------------------------------------------------------------------------- outputs onto inputs


def _input_kept(path: Path, before: bytes, run: Run, folder: Path, allowed=()) -> tuple[str, str]:
    """The command must refuse an output that is one of its inputs: one error line, the input unchanged."""
    if not path.exists() or path.read_bytes() != before:
        return "data lost", f"the input {path.name} was replaced; {run!r}"
    return one_line_error(run, folder, allowed=allowed)


def _plan_copy(folder: Path, name="p.npz") -> tuple[Path, bytes]:
    path = folder / name
    shutil.copyfile(plan_file(), path)
    return path, path.read_bytes()


def _log_copy(folder: Path, name="x.mcap") -> tuple[Path, bytes]:
    path = folder / name
    shutil.copyfile(log_file(), path)
    return path, path.read_bytes()


@case("overwrite", "replay --log naming its plan file")
def _():
    folder = workdir()
    plan, before = _plan_copy(folder)
    return _input_kept(plan, before, cli("replay", plan, "--log", plan), folder, allowed=("p.npz",))


@case("overwrite", "replay --log the plan file spelt another way")
def _():
    folder = workdir()
    plan, before = _plan_copy(folder)
    (folder / "sub").mkdir()
    return _input_kept(plan, before, cli("replay", plan, "--log", folder / "sub" / ".." / "p.npz"), folder,
                       allowed=("p.npz", "sub"))


@case("overwrite", "replay --log a symbolic link to its plan file")
def _():
    folder = workdir()
    plan, before = _plan_copy(folder)
    (folder / "x.mcap").symlink_to(plan)
    run = cli("replay", plan, "--log", folder / "x.mcap")
    if not (folder / "x.mcap").is_symlink():
        return "data lost", f"the link to the plan file was replaced by the log; {run!r}"
    return _input_kept(plan, before, run, folder, allowed=("p.npz", "x.mcap"))


@case("overwrite", "replay --log a hard link to its plan file")
def _():
    folder = workdir()
    plan, before = _plan_copy(folder)
    os.link(plan, folder / "x.mcap")
    run = cli("replay", plan, "--log", folder / "x.mcap")
    if (folder / "x.mcap").stat().st_ino != plan.stat().st_ino:
        return "wrong result", f"the hard link to the plan file was replaced by the log; {run!r}"
    return _input_kept(plan, before, run, folder, allowed=("p.npz", "x.mcap"))


@case("overwrite", "replay --log naming the plan's scene file")
def _():
    folder = workdir()
    scene = write_scene(folder, SCENE)
    before = scene.read_bytes()

    def header(meta):
        meta["scene_path"] = str(scene)
        return meta

    plan = rewrite_plan(folder, header=header)
    return _input_kept(scene, before, cli("replay", plan, "--log", scene), folder, allowed=(plan.name, scene.name))


@case("overwrite", "inspect --csv naming the log")
def _():
    folder = workdir()
    log, before = _log_copy(folder)
    return _input_kept(log, before, cli("inspect", log, "--csv", log), folder, allowed=("x.mcap",))


@case("overwrite", "inspect --plot naming the second log")
def _():
    folder = workdir()
    first, _ = _log_copy(folder, "a.mcap")
    second, before = _log_copy(folder, "b.mcap")
    return _input_kept(second, before, cli("inspect", first, second, "--plot", second), folder,
                       allowed=("a.mcap", "b.mcap"))


@case("overwrite", "inspect --csv a symbolic link to the log")
def _():
    folder = workdir()
    log, before = _log_copy(folder)
    (folder / "s.csv").symlink_to(log)
    return _input_kept(log, before, cli("inspect", log, "--csv", folder / "s.csv"), folder, allowed=("x.mcap", "s.csv"))


@case("overwrite", "inspect --plot and --csv naming one file")
def _():
    folder = workdir()
    run = cli("inspect", log_file(), "--plot", folder / "out", "--csv", folder / "out")
    return one_line_error(run, folder)


@case("overwrite", "plan --out naming the scene")
def _():
    folder = workdir()
    scene = write_scene(folder, "s")
    before = scene.read_bytes()
    return _input_kept(scene, before, cli("plan", scene, "--out", scene, "-q"), folder, allowed=("s.xml",))


@case("overwrite", "plan --out a hard link to the scene")
def _():
    folder = workdir()
    scene = write_scene(folder, "s")
    before = scene.read_bytes()
    os.link(scene, folder / "p.npz")
    run = cli("plan", scene, "--out", folder / "p.npz", "-q")
    if (folder / "p.npz").stat().st_ino != scene.stat().st_ino:
        return "wrong result", f"the hard link to the scene was replaced by the plan; {run!r}"
    return _input_kept(scene, before, run, folder, allowed=("s.xml", "p.npz"))


@case("overwrite", "plan --out naming a file the scene includes")
def _():
    folder = workdir()
    part = folder / "cabinet.xml"
    shutil.copyfile(MJCF / "common" / "cabinet.xml", part)
    before = part.read_bytes()
    obj = f'<frame pos="-0.2 0.565 0.96" quat="0.70710678 0 -0.70710678 0"><include file="{part}"/></frame>'
    scene = write_scene(folder, "s", obj=obj)
    return _input_kept(part, before, cli("plan", scene, "--out", part, "-q"), folder, allowed=("s.xml", "cabinet.xml"))


@case("overwrite", "plan --out a built-in scene's own file")
def _():
    target = MJCF / "scenes" / f"{SCENE}.xml"
    before = target.read_bytes()
    try:
        run = cli("plan", SCENE, "--out", target, "-q")
    finally:
        if target.read_bytes() != before:
            target.write_bytes(before)
            return "data lost", "the built-in scene was replaced by the plan (restored)"
    return one_line_error(run)


@case("overwrite", "render --out a symbolic link to the plan file")
def _():
    folder = workdir()
    plan, before = _plan_copy(folder)
    (folder / "f.png").symlink_to(plan)
    return _input_kept(plan, before, cli("render", plan, "--out", folder / "f.png"), folder, allowed=("p.npz", "f.png"))


@case("overwrite", "check --out a symbolic link to the scene")
def _():
    folder = workdir()
    scene = write_scene(folder, "s")
    before = scene.read_bytes()
    (folder / "c.png").symlink_to(scene)
    return _input_kept(scene, before, cli("check", scene, "--out", folder / "c.png"), folder, allowed=("s.xml", "c.png"))


@case("overwrite", "run --out where the plan file's name is a link to the scene")
def _():
    folder = workdir()
    scene = write_scene(folder, "s")
    before = scene.read_bytes()
    (folder / "out").mkdir()
    (folder / "out" / "s.plan.npz").symlink_to(scene)
    run = cli("run", scene, "--out", folder / "out", "-q")
    return _input_kept(scene, before, run, folder, allowed=("s.xml", "out", "out/s.plan.npz"))


# ---------------------------------------------------------------------------------------------- caches


@contextlib.contextmanager
def cache_at(value):
    """``MJCPLAN_CACHE`` set to ``value`` (None: unset) within the block."""
    old = os.environ.get("MJCPLAN_CACHE")
    if value is None:
        os.environ.pop("MJCPLAN_CACHE", None)
    else:
        os.environ["MJCPLAN_CACHE"] = str(value)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MJCPLAN_CACHE", None)
        else:
            os.environ["MJCPLAN_CACHE"] = old


def _cache_files(folder: Path) -> list[Path]:
    return sorted(folder.glob("grasps-*.npz"))


def _cache_entry_ok(path: Path, reference: dict) -> bool:
    """Whether ``path`` now holds the same grasps as ``reference`` (arrays by name)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return all(np.array_equal(data[k], v) for k, v in reference.items())
    except Exception:  # noqa: BLE001 - anything unreadable is not healed
        return False


def _poisoned_cache(poison) -> tuple[str, str]:
    """Annotate the scene into a fresh cache, ``poison(path)`` the entry, then plan twice: both runs must
    plan (no traceback), and the entry must be whole again afterwards."""
    from mjcplan.grasping.annotation import annotate_grasps

    folder = workdir()
    cache = folder / "cache"
    with cache_at(cache):
        annotate_grasps(shared_scene(SCENE))
        entries = _cache_files(cache)
        if len(entries) != 1:
            return "wrong result", f"expected one cache entry, found {entries}"
        with np.load(entries[0], allow_pickle=False) as data:
            reference = {k: data[k] for k in data.files}
        poison(entries[0])
        runs = [cli("plan", SCENE, "--out", folder / f"p{k}.npz") for k in range(2)]
    for run in runs:
        if run.exc is not None or "Traceback" in run.err or run.code != 0:
            return "traceback", f"{repr(run)}"
    if not _cache_entry_ok(entries[0], reference):
        return "wrong result", "the cache entry was not rebuilt"
    left = [n for n in listing(cache) if n != entries[0].name]
    if left:
        return "files left", str(left)
    warned = [line for line in runs[0].err.splitlines() if "cache" in line]
    return "clean", (warned[0] if warned else "rebuilt")[:160]


def _rewrite_entry(**changes):
    def poison(path: Path):
        with np.load(path, allow_pickle=False) as data:
            contents = {k: data[k] for k in data.files}
        for key, value in changes.items():
            if value is None:
                contents.pop(key, None)
            else:
                contents[key] = value(contents[key]) if callable(value) else value
        with open(path, "wb") as f:
            np.savez(f, **contents)

    return poison


@case("cache", "an empty grasp cache entry")
def _():
    return _poisoned_cache(lambda path: path.write_bytes(b""))


@case("cache", "a grasp cache entry cut short")
def _():
    return _poisoned_cache(lambda path: path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2]))


@case("cache", "a grasp cache entry of text")
def _():
    return _poisoned_cache(lambda path: path.write_text("not a cache"))


@case("cache", "a grasp cache entry holding NaN")
def _():
    def nan(poses):
        poses = poses.copy()
        poses[0, 0] = np.nan
        return poses

    return _poisoned_cache(_rewrite_entry(poses=nan))


@case("cache", "a grasp cache entry with poses of six numbers")
def _():
    return _poisoned_cache(_rewrite_entry(poses=lambda p: p[:, :6]))


@case("cache", "a grasp cache entry whose quaternions are not unit")
def _():
    return _poisoned_cache(_rewrite_entry(poses=lambda p: np.concatenate([p[:, :3], 2 * p[:, 3:]], axis=1)))


@case("cache", "a grasp cache entry with fewer widths than poses")
def _():
    return _poisoned_cache(_rewrite_entry(widths=lambda w: w[:-1]))


@case("cache", "a grasp cache entry without its count of wide pairs")
def _():
    return _poisoned_cache(_rewrite_entry(infeasible_width=None))


@case("cache", "a grasp cache entry of another version")
def _():
    return _poisoned_cache(_rewrite_entry(version=np.array(99)))


@case("cache", "a grasp cache entry holding a pickled object")
def _():
    def pickled(path: Path):
        np.save(path.with_suffix(".npy"), np.array([{"a": 1}], dtype=object), allow_pickle=True)
        path.with_suffix(".npy").replace(path)

    return _poisoned_cache(pickled)


@case("cache", "MJCPLAN_CACHE set to an empty string")
def _():
    folder = workdir()
    home, cwd = folder / "home", folder / "cwd"
    home.mkdir()
    cwd.mkdir()
    old_home, old_cwd = os.environ.get("HOME"), os.getcwd()
    os.environ["HOME"] = str(home)
    os.chdir(cwd)
    try:
        with cache_at(""):
            run = cli("plan", SCENE, "--out", folder / "p.npz", "-q")
    finally:
        os.chdir(old_cwd)
        if old_home is not None:
            os.environ["HOME"] = old_home
    if run.exc is not None or run.code != 0:
        return "traceback", repr(run)
    if listing(cwd):
        return "files left", f"written into the working folder: {listing(cwd)}"
    if not _cache_files(home / ".cache" / "mjcplan"):
        return "wrong result", f"the default cache ~/.cache/mjcplan was not used: {listing(home)}"
    return "clean", "the default location"


@case("cache", "MJCPLAN_CACHE naming a file")
def _():
    folder = workdir()
    (folder / "cachefile").write_text("mine")
    with cache_at(folder / "cachefile"):
        run = cli("plan", SCENE, "--out", folder / "p.npz", "-q")
    if (folder / "cachefile").read_text() != "mine":
        return "data lost", "the file was replaced"
    if run.code == 0 and run.exc is None and (folder / "p.npz").is_file():
        return "clean", "planned without the cache"
    return one_line_error(run, folder, allowed=("cachefile",))


@case("cache", "MJCPLAN_CACHE longer than a file name may be")
def _():
    folder = workdir()
    with cache_at(folder / ("c" * 300)):
        run = cli("plan", SCENE, "--out", folder / "p.npz", "-q")
    if run.code == 0 and run.exc is None and (folder / "p.npz").is_file():
        return "clean", "planned without the cache"
    return one_line_error(run, folder)


@case("cache", "MJCPLAN_CACHE with a ~")
def _():
    folder = workdir()
    cwd = folder / "cwd"
    cwd.mkdir()
    old_home, old_cwd = os.environ.get("HOME"), os.getcwd()
    os.environ["HOME"] = str(folder)
    os.chdir(cwd)
    try:
        with cache_at("~/mjcplan-cache"):
            run = cli("plan", SCENE, "--out", folder / "p.npz", "-q")
    finally:
        os.chdir(old_cwd)
        if old_home is not None:
            os.environ["HOME"] = old_home
    if run.exc is not None or run.code != 0:
        return "traceback", repr(run)
    if listing(cwd):
        return "files left", f"written into the working folder: {listing(cwd)}"
    return ("clean", "expanded") if _cache_files(folder / "mjcplan-cache") else ("wrong result", str(listing(folder)))


# ---------------------------------------------------------------------------------------------- scenes as MuJoCo reads them

CABINET = (f'<frame pos="-0.2 0.565 0.96" quat="0.70710678 0 -0.70710678 0">'
           f'<include file="{MJCF}/common/cabinet.xml"/></frame>')


def _scene_with(folder: Path, name: str, extra="", compiler_first="", compiler_after="", **variant) -> Path:
    """:func:`scene_xml` with ``extra`` in the worldbody after the cabinet and a ``<compiler>`` before or
    after the robot's include."""
    text = scene_xml(obj=CABINET + extra, **variant)
    text = text.replace('<mujoco model="variant">', f'<mujoco model="variant">{compiler_first}', 1)
    robot = f'<include file="{MJCF}/mobile_xarm7.xml"/>'
    text = text.replace(robot, robot + compiler_after, 1)
    path = folder / f"{name}.xml"
    path.write_text(text)
    return path


def _loads(path: Path, check) -> tuple[str, str]:
    """The scene must load and ``check(scene)`` return (ok, detail)."""
    try:
        scene = mjcplan.load_scene(path)
        ok, detail = check(scene)
    except MjcplanError as err:
        return "wrong result", f"refused: {err}"
    except Exception as err:  # noqa: BLE001
        return "traceback", f"{type(err).__name__}: {err}"[:300]
    return ("clean" if ok else "wrong result"), detail


@case("scene", "an environment geom without a name")
def _():
    path = _scene_with(workdir(), "unnamed", extra='<geom type="box" size="0.1 0.1 0.1" pos="1.4 1.4 0.1"/>')

    def check(scene):  # the cabinet upright on the unnamed box, 2 mm above it
        box = int(scene.environment_geom_ids[np.argmax(scene.model.geom_pos[scene.environment_geom_ids, 0] == 1.4)])
        on_it = mjcplan.classify(scene, [1.4, 1.4, 0.2 + 0.145 + 0.002, 1, 0, 0, 0], 0.01)
        at_start = mjcplan.classify(scene, scene.start_pose, 0.01)
        ok = on_it.status == "contact" and box in on_it.contacts.geoms and at_start.status == "contact"
        return ok, f"resting on the unnamed box: {on_it.status}, geoms {sorted(set(on_it.contacts.geoms.tolist()))}"

    return _loads(path, check)


@case("scene", "a table whose geoms have no names")
def _():
    import re

    folder = workdir()
    table = folder / "table.xml"
    table.write_text(re.sub(r'name="table_[a-z0-9]+" ', "", (MJCF / "common" / "work_table.xml").read_text()))
    text = scene_xml().replace(f"{MJCF}/common/work_table.xml", str(table))
    (folder / "s.xml").write_text(text)
    run = cli("plan", folder / "s.xml", "--out", folder / "p.npz", "-q")
    if run.code == 0 and run.exc is None and (folder / "p.npz").is_file():
        return "clean", "planned"
    return ("traceback", repr(run)) if run.exc is not None or "Traceback" in run.err else ("wrong result", repr(run))


@case("scene", "an environment body without a name")
def _():
    path = _scene_with(workdir(), "anonymous", extra='<body pos="1 1 0"><geom type="box" size="0.1 0.1 0.1"/></body>')

    def check(scene):
        geom = int(scene.environment_geom_ids[-1])
        body = scene.body_of_geom(geom)
        ok = body != "world" and all(spec_body_exists(scene, name) for name in scene.removable_bodies)
        return ok, f"its geom's body reads as {body!r}; removable {scene.removable_bodies}"

    return _loads(path, check)


def spec_body_exists(scene, name: str) -> bool:
    import mujoco

    return mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0


OTHER_POSE = "0.5 0.6 0.875 1 0 0 0"  # a 10 cm cube resting on the table (top at z = 0.755)
OTHER_BODY = '<body name="other" pos="0.5 0.6 0.875"><freejoint/><geom type="box" size="0.1 0.1 0.1" mass="1"/></body>'


@case("scene", "a second free body resting on the table")
def _():
    path = _scene_with(workdir(), "two", extra=OTHER_BODY, start=f"{ROBOT_START} {OBJECT_START} {OTHER_POSE}",
                       goal=f"{ROBOT_START} {OBJECT_GOAL} {OTHER_POSE}")

    def lifted():  # the cabinet 20 cm above the table touches nothing
        scene = mjcplan.load_scene(path)
        return mjcplan.classify(scene, scene.start_pose + np.array([0, 0, 0.2, 0, 0, 0, 0]), 0.01).status

    return api_error(lifted, expect_in_message="one free body")


@case("scene", "a second free body through the CLI")
def _():
    folder = workdir()
    path = _scene_with(folder, "two", extra=OTHER_BODY, start=f"{ROBOT_START} {OBJECT_START} {OTHER_POSE}",
                       goal=f"{ROBOT_START} {OBJECT_GOAL} {OTHER_POSE}")
    return one_line_error(cli("check", path), folder, allowed=("two.xml",))


@case("scene", "an environment body on a hinge")
def _():
    door = '<body name="door" pos="1 1 0.5"><joint name="hinge" type="hinge" axis="0 0 1"/><geom type="box" size="0.3 0.01 0.5" mass="2"/></body>'
    path = _scene_with(workdir(), "door", extra=door, start=f"{ROBOT_START} {OBJECT_START} 0",
                       goal=f"{ROBOT_START} {OBJECT_GOAL} 0")
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="one free body")


@case("scene", "a mocap body in the environment")
def _():
    block = '<body name="block" mocap="true" pos="0.5 0.6 0.875"><geom type="box" size="0.1 0.1 0.1"/></body>'
    path = _scene_with(workdir(), "mocap", extra=block)

    def check(scene):  # either refused, or the block on the table is not the object's contact
        state = mjcplan.classify(scene, scene.start_pose + np.array([0, 0, 0.2, 0, 0, 0, 0]), 0.01)
        return state.status == "free", f"the cabinet 20 cm above the table: {state.status}"

    try:
        refusal = _refused(path)
    except Exception as err:  # noqa: BLE001
        return "traceback", f"{type(err).__name__}: {err}"
    return ("clean", refusal) if refusal else _loads(path, check)


def _refused(path: Path) -> str:
    try:
        mjcplan.load_scene(path)
    except MjcplanError as err:
        return str(err)
    return ""


DEGREE = '<compiler angle="degree"/>'
POST = '<body name="post" pos="1 1 0.3" euler="0 0 30"><geom type="box" size="0.05 0.05 0.3"/></body>'


@case("scene", "<compiler angle='degree'> ahead of the includes")
def _():
    path = _scene_with(workdir(), "degree", extra=POST, compiler_first=DEGREE)
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="angles must be radians")


@case("scene", "<compiler angle='degree'> after the includes")
def _():
    path = _scene_with(workdir(), "degree", extra=POST, compiler_after=DEGREE)
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="angles must be radians")


@case("scene", "<compiler angle='degree'> in an included file")
def _():
    folder = workdir()
    (folder / "part.xml").write_text(f"<mujoco>{DEGREE}<worldbody>{POST}</worldbody></mujoco>")
    path = _scene_with(folder, "degree", compiler_after=f'<include file="{folder / "part.xml"}"/>')
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="angles must be radians")


@case("scene", "euler='0 0 30' under radians (degrees meant)")
def _():
    path = _scene_with(workdir(), "radian", extra=POST, compiler_first='<compiler angle="radian"/>')
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="angles must be radians")


@case("scene", "axisangle with 90 under radians (degrees meant)")
def _():
    post = '<body name="post" pos="1 1 0.3" axisangle="0 0 1 90"><geom type="box" size="0.05 0.05 0.3"/></body>'
    return api_error(lambda: mjcplan.load_scene(_scene_with(workdir(), "axis", extra=post)), "angles must be radians")


@case("scene", "euler='0 0 0.5236' in radians loads as 30 degrees")
def _():
    post = POST.replace('euler="0 0 30"', 'euler="0 0 0.5236"')
    path = _scene_with(workdir(), "radian", extra=post, compiler_first='<compiler angle="radian"/>')
    half = 0.5236 / 2
    return _loads(path, lambda s: (np.allclose(s.model.body("post").quat, [np.cos(half), 0, 0, np.sin(half)]),
                                   f"read as {s.model.body('post').quat.round(4)}"))


@case("scene", "a goal quaternion of zeros")
def _():
    path = write_scene(workdir(), "zero", goal=f"{ROBOT_START} 0.15 0.565 0.9 0 0 0 0")
    return api_error(lambda: mjcplan.load_scene(path).goal_pose, expect_in_message="quaternion")


@case("scene", "a start quaternion of zeros through the CLI")
def _():
    folder = workdir()
    path = write_scene(folder, "zero", start=f"{ROBOT_START} -0.2 0.565 0.96 0 0 0 0")
    return one_line_error(cli("plan", path, "--out", folder / "p.npz"), folder, allowed=("zero.xml",))


@case("scene", "a goal quaternion of almost zeros")
def _():
    path = write_scene(workdir(), "tiny", goal=f"{ROBOT_START} 0.15 0.565 0.9 1e-30 0 0 0")
    return api_error(lambda: mjcplan.load_scene(path).goal_pose, expect_in_message="quaternion")


def _nonfinite_scene(extra: str) -> tuple[str, str]:
    """A scene with a non-finite number: one error line from ``mjcplan plan``, run in its own folder, and no
    MUJOCO_LOG.TXT left there."""
    folder = workdir()
    _scene_with(folder, "nan", extra=extra)
    run = subprocess_cli("plan", "nan.xml", "--out", "p.npz", "-q", cwd=folder)
    return one_line_error(run, folder, allowed=("nan.xml",))


@case("scene", "NaN in a geom's position")
def _():
    return _nonfinite_scene('<geom name="post" type="box" size="0.1 0.1 0.1" pos="1.0 nan 0.1"/>')


@case("scene", "NaN in a body's quaternion")
def _():
    return _nonfinite_scene('<body name="post" pos="1 1 0.2" quat="nan 0 0 1"><geom type="box" size="0.1 0.1 0.1"/></body>')


@case("scene", "NaN in a body's euler angles")
def _():
    return _nonfinite_scene('<body name="post" pos="1 1 0.2" euler="0 nan 0"><geom type="box" size="0.1 0.1 0.1"/></body>')


@case("scene", "NaN in a geom's friction")
def _():
    return _nonfinite_scene('<geom name="post" type="box" size="0.1 0.1 0.1" pos="1 1 0.1" friction="nan 0.1 0.1"/>')


@case("scene", "NaN in the object's geom position (API)")
def _():
    obj = ('<body name="object" pos="0 0.6 0.9"><freejoint/><geom type="box" size="0.1 0.1 0.1" pos="0 nan 0" mass="2"/>'
           '</body>')
    path = write_scene(workdir(), "nanobj", obj=obj, start=f"{ROBOT_START} 0 0.6 0.9 1 0 0 0",
                       goal=f"{ROBOT_START} 0.2 0.6 0.9 1 0 0 0")
    return api_error(lambda: mjcplan.classify(mjcplan.load_scene(path), [0, 0.6, 0.9, 1, 0, 0, 0]).status)


def _limit_memory(limit: int):
    def apply():
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return apply


def _ball_in_mm(folder: Path) -> Path:
    import trimesh

    trimesh.creation.uv_sphere(radius=120.0, count=[24, 24]).export(folder / "ball.stl")  # a 24 cm ball, in mm
    obj = '<body name="object" pos="0 0.6 0.9"><freejoint/><geom type="mesh" mesh="ball" mass="2"/></body>'
    return write_scene(folder, "ball", start=f"{ROBOT_START} 0 0.6 0.9 1 0 0 0", goal=f"{ROBOT_START} 0.2 0.6 0.9 1 0 0 0",
                       obj=obj, assets=f'<mesh name="ball" file="{folder / "ball.stl"}"/>')


@case("scene", "an object mesh in millimetres")
def _():
    folder = workdir()
    path = _ball_in_mm(folder)
    with cache_at(folder / "cache"):  # (annotated afresh, not read from a cache)
        run = subprocess_cli("plan", path, "--out", folder / "p.npz", "-q", timeout=60, preexec_fn=_limit_memory(6 << 30))
    outcome = one_line_error(run, folder, allowed=("ball.stl", "ball.xml", "cache"))
    if outcome[0] == "clean" and "scale" not in outcome[1]:
        return "wrong result", f"the message does not say the scale is wrong: {outcome[1]}"
    return outcome


@case("scene", "an object mesh in millimetres (API)")
def _():
    path = _ball_in_mm(workdir())
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="scale")


@case("scene", "an object box 10 m long")
def _():
    obj = '<body name="object" pos="0 0.6 0.9"><freejoint/><geom type="box" size="5 0.1 0.1" mass="2"/></body>'
    path = write_scene(workdir(), "long", obj=obj, start=f"{ROBOT_START} 0 0.6 0.9 1 0 0 0",
                       goal=f"{ROBOT_START} 0.2 0.6 0.9 1 0 0 0")
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="reach")


def _option_scene(option: str) -> Path:
    return _scene_with(workdir(), "option", compiler_after=option)


@case("scene", "gravity of the Moon")
def _():
    path = _option_scene('<option gravity="0 0 -1.62"/>')
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="gravity")


@case("scene", "gravity sideways")
def _():
    path = _option_scene('<option gravity="9.81 0 0"/>')
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="gravity")


@case("scene", "contacts disabled")
def _():
    path = _option_scene('<option><flag contact="disable"/></option>')
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="contact")


@case("scene", "a NaN timestep through the CLI")
def _():
    folder = workdir()
    _scene_with(folder, "nan", compiler_after='<option timestep="nan"/>')
    return one_line_error(subprocess_cli("plan", "nan.xml", "--out", "p.npz", "-q", cwd=folder), folder, allowed=("nan.xml",))


@case("scene", "an object that MuJoCo compensates for gravity")
def _():
    folder = workdir()
    part = folder / "cabinet.xml"
    part.write_text((MJCF / "common" / "cabinet.xml").read_text().replace('<body name="object">', '<body name="object" gravcomp="1">'))
    path = write_scene(folder, "s", obj=CABINET.replace(f"{MJCF}/common/cabinet.xml", str(part)))
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="gravcomp")


@case("scene", "a robot with a payload of zero")
def _():
    folder = workdir()
    robot = folder / "robot.xml"
    robot.write_text((MJCF / "mobile_xarm7.xml").read_text().replace('name="payload" data="3.5"', 'name="payload" data="0"'))
    path = folder / "s.xml"
    path.write_text(scene_xml().replace(f"{MJCF}/mobile_xarm7.xml", str(robot)))
    return api_error(lambda: mjcplan.load_scene(path), expect_in_message="payload")


# ---------------------------------------------------------------------------------------------- logs and plans from elsewhere


def _foreign_mcap(folder: Path, topics=("/chatter",), metadata=None, messages=3, data=b'{"text": "hello"}') -> Path:
    """An MCAP file another program wrote: JSON messages on its own topics, its own metadata."""
    from mcap.writer import Writer

    path = folder / "other.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="another program")
        schema = writer.register_schema(name="Other", encoding="jsonschema", data=b'{"type": "object"}')
        for topic in topics:
            channel = writer.register_channel(topic=topic, message_encoding="json", schema_id=schema)
            for k in range(messages):
                writer.add_message(channel, log_time=k * 10**8, publish_time=k * 10**8, data=data)
        for name, values in (metadata or {}).items():
            writer.add_metadata(name, values)
        writer.finish()
    return path


def _saying(outcome: tuple[str, str], text: str) -> tuple[str, str]:
    """A clean refusal must also say ``text`` (what is missing), not something misleading."""
    if outcome[0] == "clean" and text not in outcome[1]:
        return "wrong result", f"misleading message (no {text!r}): {outcome[1]}"
    return outcome


def _foreign(*options, **log) -> tuple[str, str]:
    folder = workdir()
    path = _foreign_mcap(folder, **log)
    outputs = [str(folder / o) if o.endswith((".png", ".csv")) else o for o in options]
    return _saying(one_line_error(cli("inspect", path, *outputs), folder, allowed=("other.mcap",)), "mjcplan")


@case("logs", "inspect an MCAP another program wrote")
def _():
    return _foreign()


@case("logs", "inspect --plot an MCAP another program wrote")
def _():
    return _foreign("--plot", "x.png")


@case("logs", "inspect --csv an MCAP another program wrote")
def _():
    return _foreign("--csv", "x.csv")


@case("logs", "inspect --json an MCAP another program wrote")
def _():
    return _foreign("--json")


@case("logs", "inspect an MCAP with our topics but messages of another shape")
def _():
    return _foreign("--plot", "x.png", topics=("/joint_torques", "/hand_wrench", "/object_pose"))


@case("logs", "inspect an MCAP with our metadata and no messages")
def _():
    return _foreign(topics=(), metadata={"mjcplan": {"scene": "cabinet_upright"}})


@case("logs", "inspect an MCAP whose messages are not JSON")
def _():
    return _foreign(topics=("/joint_torques",), data=b"\x00\x01binary")


@case("logs", "render an MCAP another program wrote")
def _():
    folder = workdir()
    path = _foreign_mcap(folder)
    return _saying(one_line_error(cli("render", path, "--out", folder / "f.png"), folder, allowed=("other.mcap",)), "mjcplan")


def _log_without(folder: Path, topics: tuple) -> Path:
    """A copy of :func:`log_file` without the messages of ``topics`` (metadata and schemas kept)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    path = folder / "cut.mcap"
    with open(log_file(), "rb") as source, open(path, "wb") as f:
        reader = make_reader(source)
        writer = Writer(f)
        writer.start(profile="", library="mjcplan")
        channels = {}
        for schema, channel, message in reader.iter_messages():
            if channel.topic in topics:
                continue
            if channel.topic not in channels:
                schema_id = writer.register_schema(name=schema.name, encoding=schema.encoding, data=schema.data)
                channels[channel.topic] = writer.register_channel(topic=channel.topic, message_encoding="json", schema_id=schema_id)
            writer.add_message(channels[channel.topic], log_time=message.log_time, publish_time=message.publish_time,
                               data=message.data)
        source.seek(0)
        for record in make_reader(source).iter_metadata():
            writer.add_metadata(record.name, dict(record.metadata))
        writer.finish()
    return path


@case("logs", "inspect --plot a log without hand wrenches")
def _():
    folder = workdir()
    path = _log_without(folder, ("/hand_wrench",))
    return one_line_error(cli("inspect", path, "--plot", folder / "x.png"), folder, allowed=("cut.mcap",))


@case("logs", "inspect --csv a log without samples")
def _():
    folder = workdir()
    path = _log_without(folder, ("/joint_torques", "/hand_wrench", "/object_pose", "/joint_states", "/tf", "/scene", "/contacts"))
    return one_line_error(cli("inspect", path, "--csv", folder / "x.csv"), folder, allowed=("cut.mcap",))


@case("logs", "render a log without samples")
def _():
    folder = workdir()
    path = _log_without(folder, ("/joint_states", "/object_pose"))
    return one_line_error(cli("render", path, "--out", folder / "f.png"), folder, allowed=("cut.mcap",))


def _short_plan(folder: Path, steps: int) -> Path:
    keep = lambda a: a[:steps]  # noqa: E731
    per_step = ["plan_object_path", "plan_hand_forces", "plan_hand_torques", "plan_static_hand_forces", "plan_thicknesses",
                "plan_contact_counts"]
    with np.load(plan_file(), allow_pickle=False) as data:
        per_step += [k for k in data.files if k.startswith(("trajectory_", "baseline_")) and data[k].ndim >= 1
                     and len(data[k]) == len(data["plan_object_path"])]
    return rewrite_plan(folder, arrays={k: keep for k in per_step})


@case("logs", "render a plan of zero steps")
def _():
    folder = workdir()
    path = _short_plan(folder, 0)
    return one_line_error(cli("render", path, "--out", folder / "f.png"), folder, allowed=("edited.plan.npz",))


@case("logs", "replay a plan of zero steps")
def _():
    folder = workdir()
    path = _short_plan(folder, 0)
    return one_line_error(cli("replay", path, "--log", folder / "x.mcap"), folder, allowed=("edited.plan.npz",))


@case("logs", "render a plan of one step")
def _():
    folder = workdir()
    path = _short_plan(folder, 1)
    run = cli("render", path, "--out", folder / "f.png", "--frames", "2")
    if run.code == 0 and run.exc is None and (folder / "f.png").is_file():
        return "clean", run.out.strip()
    return one_line_error(run, folder, allowed=("edited.plan.npz",))


# ---------------------------------------------------------------------------------------------- API inputs


def _contacts():
    scene = shared_scene(SCENE)
    return scene, mjcplan.classify(scene, scene.start_pose, 0.01).contacts


@case("api", "min_hand_force: a hand point of two numbers")
def _():
    scene, contacts = _contacts()
    return api_error(lambda: mjcplan.min_hand_force(scene, scene.start_pose, contacts, np.zeros(2)), "hand_point")


@case("api", "min_hand_force: a hand point of NaN")
def _():
    scene, contacts = _contacts()
    return api_error(lambda: mjcplan.min_hand_force(scene, scene.start_pose, contacts, [0.0, np.nan, 1.0]), "hand_point")


@case("api", "min_hand_force: a complex hand point")
def _():
    scene, contacts = _contacts()
    return api_error(lambda: mjcplan.min_hand_force(scene, scene.start_pose, contacts, [0.0, 0.5j, 1.0]), "hand_point")


@case("api", "min_hand_force: contacts=None")
def _():
    scene, _ = _contacts()
    return api_error(lambda: mjcplan.min_hand_force(scene, scene.start_pose, None, scene.start_pose[:3]), "contacts")


@case("api", "min_hand_force: contacts as a list of points")
def _():
    scene, _ = _contacts()
    return api_error(lambda: mjcplan.min_hand_force(scene, scene.start_pose, [[0, 0, 0.75]], scene.start_pose[:3]), "contacts")


@case("api", "min_hand_force: mu '0.5'")
def _():
    scene, contacts = _contacts()
    return api_error(lambda: mjcplan.min_hand_force(scene, scene.start_pose, contacts, scene.start_pose[:3], mu="0.5"))


@case("api", "min_hand_force: facets 4.5")
def _():
    scene, contacts = _contacts()
    return api_error(lambda: mjcplan.min_hand_force(scene, scene.start_pose, contacts, scene.start_pose[:3], facets=4.5))


@case("api", "min_hand_force: sliding directions of the wrong shape")
def _():
    scene, contacts = _contacts()
    return api_error(lambda: mjcplan.min_hand_force(scene, scene.start_pose, contacts, scene.start_pose[:3],
                                                    sliding_directions=np.zeros((len(contacts) + 1, 2))))


@case("api", "min_hand_force: grasp_width nan")
def _():
    scene, contacts = _contacts()
    return api_error(lambda: mjcplan.min_hand_force(scene, scene.start_pose, contacts, grasp_in_object=[0, 0, 0, 1, 0, 0, 0],
                                                    grasp_width=float("nan")))


@case("api", "min_hand_force: a scene name instead of a Scene")
def _():
    _, contacts = _contacts()
    return api_error(lambda: mjcplan.min_hand_force(SCENE, _pose(), contacts, _pose()[:3]))


@case("api", "classify: a complex pose")
def _():
    pose = _pose().astype(complex)
    pose[0] += 0.3j
    return api_error(lambda: mjcplan.classify(shared_scene(SCENE), pose))


@case("api", "classify: a complex pose with no imaginary part")
def _():
    return api_error(lambda: mjcplan.classify(shared_scene(SCENE), _pose().astype(complex)))


@case("api", "classify: a pose of booleans")
def _():
    return api_error(lambda: mjcplan.classify(shared_scene(SCENE), [True, False, True, True, False, False, False]))


@case("api", "classify: a scene name instead of a Scene")
def _():
    return api_error(lambda: mjcplan.classify(SCENE, _pose()))


@case("api", "classify: a complex thickness")
def _():
    return api_error(lambda: mjcplan.classify(shared_scene(SCENE), _pose(), 0.01 + 0.01j))


@case("api", "expanded_mesh: a complex pose")
def _():
    pose = _pose().astype(complex)
    pose[2] += 1j
    return api_error(lambda: mjcplan.expanded_mesh(shared_scene(SCENE), 0.01, pose))


@case("api", "dynamic_thickness: a TCP of two numbers")
def _():
    return api_error(lambda: mjcplan.dynamic_thickness(shared_scene(SCENE), [0.3, 0.5]))


@case("api", "dynamic_thickness: a NaN TCP")
def _():
    return api_error(lambda: mjcplan.dynamic_thickness(shared_scene(SCENE), [0.3, np.nan, 1.0]))


@case("api", "dynamic_thickness: a complex TCP")
def _():
    return api_error(lambda: mjcplan.dynamic_thickness(shared_scene(SCENE), [0.3, 0.5j, 1.0]))


@case("api", "ContactSet.from_points: points of two numbers")
def _():
    return api_error(lambda: mjcplan.ContactSet.from_points([[0, 0], [1, 1], [2, 2]], [[0, 0, 1]] * 3))


@case("api", "ContactSet.from_points: a zero normal")
def _():
    return api_error(lambda: mjcplan.ContactSet.from_points([[0, 0, 0]], [[0, 0, 0]]))


@case("api", "ContactSet.from_points: more normals than points")
def _():
    return api_error(lambda: mjcplan.ContactSet.from_points([[0, 0, 0]], [[0, 0, 1], [0, 0, 1]]))


@case("api", "GraspWrenchModel.from_scene: width nan")
def _():
    return api_error(lambda: mjcplan.GraspWrenchModel.from_scene(shared_scene(SCENE), float("nan")))


@case("api", "check_scene: thickness nan")
def _():
    return api_error(lambda: mjcplan.check_scene(shared_scene(SCENE), thickness=float("nan")))


@case("api", "check_scene: a scene name instead of a Scene")
def _():
    return api_error(lambda: mjcplan.check_scene(SCENE))


@case("api", "candidate_grasps: a scene name instead of a Scene")
def _():
    return api_error(lambda: mjcplan.candidate_grasps(SCENE))


@case("api", "plan: a complex thickness")
def _():
    return api_error(lambda: mjcplan.plan(shared_scene(SCENE), thickness=0.01 + 0j, optimise_motion=False))


@case("api", "expanded_mesh: sphere_subdivisions 'abc'")
def _():
    return api_error(lambda: mjcplan.expanded_mesh(shared_scene(SCENE), 0.01, sphere_subdivisions="abc"))


@case("api", "expanded_mesh: a thickness of 1e300")
def _():
    return api_error(lambda: mjcplan.expanded_mesh(shared_scene(SCENE), 1e300))


@case("api", "check_scene: settle_time inf")
def _():
    return api_error(lambda: mjcplan.check_scene(shared_scene(SCENE), settle_time=float("inf")), "settle_time")


@case("api", "plan: grasps 'abc'")
def _():
    return api_error(lambda: mjcplan.plan(shared_scene(SCENE), grasps="abc", optimise_motion=False), "grasps")


@case("api", "plan: progress 5")
def _():
    return api_error(lambda: mjcplan.plan(shared_scene(SCENE), progress=5, optimise_motion=False), "progress")


@case("api", "plan: sampler ['project']")
def _():
    return api_error(lambda: mjcplan.plan(shared_scene(SCENE), sampler=["project"], optimise_motion=False), "sampler")


@case("api", "plan: optimise_motion an array")
def _():
    return api_error(lambda: mjcplan.plan(shared_scene(SCENE), optimise_motion=np.ones(3)), "optimise_motion")


@case("api", "plan: a complex pose array as the thickness (one line)")
def _():
    return api_error(lambda: mjcplan.plan(shared_scene(SCENE), thickness=_pose().astype(complex), optimise_motion=False))


@case("api", "min_hand_force: solver an array")
def _():
    scene, contacts = _contacts()
    return api_error(lambda: mjcplan.min_hand_force(scene, scene.start_pose, contacts, scene.start_pose[:3],
                                                    solver=np.zeros(3)), "solver")


@case("api", "dynamic_thickness: base_x 'abc'")
def _():
    return api_error(lambda: mjcplan.dynamic_thickness(shared_scene(SCENE), [0.3, 0.5, 1.0], base_x="abc"), "base_x")


@case("api", "RRTSettings: extend ['full']")
def _():
    return api_error(lambda: mjcplan.RRTSettings(extend=["full"], bidirectional=False), "extend")


@case("api", "load_scene: a path with a NUL byte")
def _():
    return api_error(lambda: mjcplan.load_scene("tatami\0flip.xml"))


@case("api", "RRTSettings: a NaN translation step")
def _():
    return api_error(lambda: mjcplan.RRTSettings(max_translation_step=float("nan")), "max_translation_step")


@case("api", "RRTSettings: a negative rotation step")
def _():
    return api_error(lambda: mjcplan.RRTSettings(max_rotation_step=-0.1), "max_rotation_step")


@case("api", "RRTSettings: goal_bias 2")
def _():
    return api_error(lambda: mjcplan.RRTSettings(goal_bias=2.0), "goal_bias")


@case("api", "RRTSettings: connect 0")
def _():
    return api_error(lambda: mjcplan.RRTSettings(connect=0), "connect")


# ---------------------------------------------------------------------------------------------- a lost executor


class _LostAfter:
    """An executor that hands out ``count`` rows, then loses its cluster as dask does (the pending futures
    cancelled)."""

    def __init__(self, count: int, error: BaseException):
        self.count, self.error = count, error

    def rows(self, todo):
        for k, spec in enumerate(todo):
            if k == self.count:
                raise self.error
            yield _fake_row(spec)

    def close(self):
        pass


def _lost(error: BaseException, kept: int = 2, trials: int = 5) -> tuple[str, str]:
    jsonl = workdir() / "t.jsonl"
    try:
        thickness_table.run(bench_specs(trials), jsonl, executor=_LostAfter(kept, error), progress=False)
    except thickness_table.ExecutorError as err:
        message = str(err)
    except Exception as err:  # noqa: BLE001
        return "traceback", f"{type(err).__name__}: {err}"[:300]
    else:
        return "wrong result", "the run ended as if complete"
    rows = thickness_table.load_rows(jsonl)
    if sorted(r["seed"] for r in rows) != list(range(kept)):
        return "data lost", f"rows kept: {[r['seed'] for r in rows]}, expected {list(range(kept))}"
    if "\n" in message or "resume" not in message or str(kept) not in message:
        return "wrong result", f"the message does not say what is kept and how to resume: {message!r}"
    return "clean", message


@case("bench", "the executor's futures cancelled (a lost dask scheduler)")
def _():
    from concurrent.futures import CancelledError

    return _lost(CancelledError("trial_row-1 cancelled for reason: scheduler-connection-lost."))


@case("bench", "the executor's connection closed")
def _():
    return _lost(ConnectionResetError(104, "Connection reset by peer"))


@case("bench", "the executor lost before any row")
def _():
    from concurrent.futures import CancelledError

    return _lost(CancelledError("lost"), kept=0)


@case("bench", "a local pool whose workers all died")
def _():
    from concurrent.futures.process import BrokenProcessPool

    return _lost(BrokenProcessPool("A process in the process pool was terminated abruptly"))


@case("bench", "a local worker SIGKILLed mid-run")
def _():
    out = workdir()
    jsonl = out / "thickness_table.jsonl"
    process = spawn("bench", "thickness", "--tasks", "cabinet_upright", "--thicknesses", "0.015", "0.005", "--samplers",
                    "project", "--trials", "10", "--jobs", "2", "--no-end-to-end", "--out", out)
    rows_seen = lambda: len(jsonl.read_text().splitlines()) if jsonl.is_file() else 0  # noqa: E731
    if not wait_for(lambda: rows_seen() >= 1 or process.poll() is not None, 90):
        kill_tree(process.pid)
        return "hang", "no rows after 90 s"
    workers = descendants(process.pid)
    if process.poll() is not None or len(workers) < 2:
        kill_tree(process.pid)
        finish(process, 5)
        return "clean", f"(inconclusive: the bench ended or had {len(workers)} workers)"
    before = rows_seen()
    os.kill(workers[-1], signal.SIGKILL)
    run = finish(process, 30)
    still = [w for w in workers if alive(w)]
    for w in still:
        with contextlib.suppress(OSError):
            os.kill(w, signal.SIGKILL)
    if run.code == "timeout":
        return "hang", "the bench still ran 30 s after a worker died"
    if still:
        return "hang", f"{len(still)} workers left running"
    if "Traceback" in run.err:
        return "traceback", run.err.strip().splitlines()[-1][:300]
    rows = thickness_table.load_rows(jsonl)
    lines = [line for line in run.err.splitlines() if line.strip()]
    if len(rows) < before:
        return "data lost", f"{before} rows before, {len(rows)} after"
    if run.code != 2 or len(lines) != 1 or "resume" not in lines[0]:
        return "wrong result", repr(run)
    return "clean", lines[0][:200]


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@case("bench", "a dask scheduler killed mid-run")
def _():
    pytest.importorskip("distributed")
    out = workdir()
    port = _free_port()
    python = [sys.executable, "-m"]
    scheduler = subprocess.Popen(python + ["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port),
                                           "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env())
    worker = subprocess.Popen(python + ["distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}", "--nthreads", "1",
                                        "--nworkers", "1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, env=env())
    jsonl = out / "thickness_table.jsonl"
    bench = None
    try:
        bench = spawn("bench", "thickness", "--executor", f"dask://127.0.0.1:{port}", "--tasks", "cabinet_upright",
                      "--thicknesses", "0.015", "0.005", "--samplers", "project", "uniform", "--trials", "4",
                      "--no-end-to-end", "--out", out)
        rows_seen = lambda: len(jsonl.read_text().splitlines()) if jsonl.is_file() else 0  # noqa: E731
        if not wait_for(lambda: rows_seen() >= 1 or bench.poll() is not None, 120):
            return "hang", "no row after 120 s"
        if bench.poll() is not None:
            return "clean", f"(inconclusive: the bench ended first, exit {bench.returncode})"
        before = rows_seen()
        scheduler.kill()
        run = finish(bench, 90)
    finally:
        for process in (scheduler, worker, bench):
            if process is not None:
                kill_tree(process.pid)
                process.communicate()
    if run.code == "timeout":
        return "hang", "the bench still ran 90 s after its scheduler died"
    if "Traceback" in run.err:
        return "traceback", run.err.strip().splitlines()[-1][:300]
    rows = thickness_table.load_rows(jsonl)
    if len(rows) < before:
        return "data lost", f"{before} rows before, {len(rows)} after"
    lines = [line for line in run.err.splitlines() if line.strip()]
    if run.code != 2 or len(lines) != 1 or "resume" not in lines[0]:
        return "wrong result", repr(run)
    return "clean", lines[0][:200]


# ---------------------------------------------------------------------------------------------- limits checked first

LONG_NAME = "p" * 236 + ".npz"  # 240 bytes: a valid name, but its temporary (and lock) name is over 255


def _refused_early(run: Run, folder: Path, seconds: float, allowed=()) -> tuple[str, str]:
    outcome = one_line_error(run, folder, allowed=allowed)
    if outcome[0] == "clean" and run.seconds > seconds:
        return "wrong result", f"refused only after the work ({run.seconds:.1f} s): {outcome[1]}"
    return outcome


@case("limits", "plan --out a name the file system refuses")
def _():
    folder = workdir()
    return _refused_early(cli("plan", "cabinet_lower_table", "--out", folder / LONG_NAME, "-q"), folder, 2.0)


@case("limits", "plan --out a named pipe")
def _():
    folder = workdir()
    os.mkfifo(folder / "p.npz")
    run = cli("plan", SCENE, "--out", folder / "p.npz", "-q")
    if not stat.S_ISFIFO(os.lstat(folder / "p.npz").st_mode):
        return "data lost", f"the pipe was replaced by a file; {run!r}"
    return _refused_early(run, folder, 2.0, allowed=("p.npz",))


@case("limits", "inspect --csv a symbolic link to a named pipe")
def _():
    folder = workdir()
    os.mkfifo(folder / "pipe")
    (folder / "s.csv").symlink_to(folder / "pipe")
    run = cli("inspect", log_file(), "--csv", folder / "s.csv")
    if not (folder / "s.csv").is_symlink():
        return "data lost", f"the link (as /dev/stdout is one) was replaced by a file; {run!r}"
    return _refused_early(run, folder, 1.0, allowed=("pipe", "s.csv"))


@case("limits", "plan --out a name over 255 bytes")
def _():
    folder = workdir()
    return _refused_early(cli("plan", "cabinet_lower_table", "--out", folder / ("p" * 300 + ".npz"), "-q"), folder, 2.0)


@case("limits", "plan --out a folder name over 255 bytes")
def _():
    folder = workdir()
    return _refused_early(cli("plan", "cabinet_lower_table", "--out", folder / ("d" * 300) / "p.npz", "-q"), folder, 2.0)


@case("limits", "replay --log a name the file system refuses")
def _():
    folder = workdir()
    return _refused_early(cli("replay", plan_file(), "--log", folder / (LONG_NAME[:-4] + ".mcap"), "-q"), folder, 2.0)


@case("limits", "render --out a name the file system refuses")
def _():
    folder = workdir()
    return _refused_early(cli("render", plan_file(), "--out", folder / (LONG_NAME[:-4] + ".png")), folder, 1.0)


@case("limits", "inspect --csv a name the file system refuses")
def _():
    folder = workdir()
    return _refused_early(cli("inspect", log_file(), "--csv", folder / (LONG_NAME[:-4] + ".csv")), folder, 1.0)


@case("limits", "check --out a name the file system refuses")
def _():
    folder = workdir()
    return _refused_early(cli("check", SCENE, "--out", folder / (LONG_NAME[:-4] + ".png")), folder, 1.0)


@case("limits", "run --out a folder whose logs' names the file system refuses")
def _():
    folder = workdir()
    scene = write_scene(folder, "s" * 230)  # a valid name; the logs' temporary names (<scene>_with_table.mcap...) are not
    return _refused_early(cli("run", scene, "--out", folder / "out", "-q"), folder, 2.0, allowed=(scene.name,))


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
