"""The replay against MuJoCo's own stepping, and the demo end to end (sections of benchmarks/components.py).

**Replay** (per built-in task, a seed-0 plan planned once here and saved, each checkout's code in a new
process of its own): ``mj_step`` alone (the replay's model, built by the checkout's ``envs.load`` as
``replay()`` builds it, from the episode's first state, with the controls the replay applied, recorded
once beforehand, for the replay's number of steps: the floor under any replay), then ``replay()`` whole
(model, policy, measurements every step, report) without a log and with its MCAP log. Each is timed
in ``rounds`` rounds, interleaved; the lowest wall time of each is kept, and the ratio to ``mj_step`` is
also given in CPU time (the process's own: what another tenant of a shared machine does not inflate).

**Demo**: ``python -m mjcplan demo`` in a new process, cold (an empty grasp cache, ``MJCPLAN_CACHE``) and
warm (the cache it filled), best of ``rounds``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# Run with a checkout's code: per plan file, the floor, the replay and the replay with its log.
REPLAY_SCRIPT = """
import json, sys, tempfile, time
import mujoco, numpy as np
import mjcplan
from mjcplan.envs.policy import PlanPolicy
from mjcplan.envs.replaying import replay
from mjcplan.envs.task import load
from mjcplan.files.planfile import load_plan

rounds = int(sys.argv[1])
clocks = (time.perf_counter, time.process_time)

def floor(scene, plan):
    policy = PlanPolicy(scene, plan)
    env = load(scene, (), "friction", torque_limits="reported", initial_qpos=policy.initial_qpos, drop_terminates=False)
    model, data = env.physics.model.ptr, env.physics.data.ptr
    steps = int(np.ceil(policy.end_time / model.opt.timestep))
    timestep = env.reset()
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(model, kind))
    mujoco.mj_getState(model, data, state, kind)
    controls = np.empty((steps, model.nu))
    for i in range(steps):
        controls[i] = action = policy(timestep)
        timestep = env.step(action)
    def run():
        mujoco.mj_setState(model, data, state, kind)
        mujoco.mj_forward(model, data)
        for control in controls:
            data.ctrl[:] = control
            mujoco.mj_step(model, data)
    return steps, run

out = {}
with tempfile.TemporaryDirectory() as folder:
    for path in sys.argv[2:]:
        scene = mjcplan.load_scene(json.loads(open(path + ".json").read())["scene"])
        plan, _ = load_plan(path, scene)
        steps, run_floor = floor(scene, plan)
        log = f"{folder}/{scene.name}.mcap"
        runs = {"mj_step": run_floor, "replay": lambda: replay(scene, plan),
                "replay_log": lambda: replay(scene, plan, log_path=log)}
        best = {name: [float("inf"), float("inf")] for name in runs}
        report = replay(scene, plan)  # warm-up (imports, the first model's compile)
        for _ in range(rounds):
            for name, fn in runs.items():
                start = [clock() for clock in clocks]
                fn()
                for k, clock in enumerate(clocks):
                    best[name][k] = min(best[name][k], clock() - start[k])
        out[scene.name] = {"steps": steps, "verdict": report.verdict,
                           **{f"{name}_{unit}": best[name][k] for name in runs for k, unit in enumerate(("wall", "cpu"))}}
print(json.dumps(out))
"""


def plan_files(folder: Path) -> list[Path]:
    """Every built-in task planned once (seed 0, the defaults) and saved in ``folder``."""
    import mjcplan
    from mjcplan.files.planfile import save_plan
    from mjcplan.tasks import builtin_scenes

    paths = []
    for name in builtin_scenes():
        scene = mjcplan.load_scene(name)
        plan = mjcplan.plan(scene, seed=0)
        if not plan.success:
            continue
        path = folder / f"{name}.npz"
        save_plan(plan, scene, path)
        path.with_name(path.name + ".json").write_text(json.dumps({"scene": name}))
        paths.append(path)
    return paths


def replay_process(checkout: Path, paths: list[Path], rounds: int) -> dict:
    run = subprocess.run([sys.executable, "-c", REPLAY_SCRIPT, str(rounds), *map(str, paths)], cwd=checkout,
                         capture_output=True, text=True, timeout=3600, env=dict(os.environ, PYTHONPATH=str(checkout)))
    if run.returncode != 0:
        raise RuntimeError(f"the replay process failed: {run.stderr.strip().splitlines()[-1:]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def replay_table(rounds: int, before: Path | None, root: Path) -> tuple[list[str], dict]:
    with tempfile.TemporaryDirectory(prefix="mjcplan-replay-") as folder:
        paths = plan_files(Path(folder))
        now = replay_process(root, paths, rounds)
        old = replay_process(before, paths, rounds) if before is not None else None
    lines = ["| task | steps | mj_step alone (s) | replay (s) | replay / mj_step: wall, CPU | replay + log (s) | "
             "the log's own (s) |" + (" before: replay (s), / mj_step (CPU) |" if old else ""),
             "|---" * (7 + bool(old)) + "|"]
    for name, r in now.items():
        line = (f"| {name} | {r['steps']} | {r['mj_step_wall']:.2f} | {r['replay_wall']:.2f} | "
                f"{r['replay_wall'] / r['mj_step_wall']:.2f}x, {r['replay_cpu'] / r['mj_step_cpu']:.2f}x | "
                f"{r['replay_log_wall']:.2f} | {r['replay_log_wall'] - r['replay_wall']:.2f} |")
        if old:
            o = old[name]
            line += f" {o['replay_wall']:.2f}, {o['replay_cpu'] / o['mj_step_cpu']:.2f}x |"
        lines.append(line)
    return lines, {"rounds": rounds, "now": now, **({"before": old} if old else {})}


def _demo_times(checkout: Path, rounds: int) -> dict:
    """Best wall time (s) of ``mjcplan demo`` cold (an empty grasp cache) and warm (the cache it filled)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPATH"] = str(checkout)
    best = {"cold": float("inf"), "warm": float("inf")}
    for _ in range(rounds):
        with tempfile.TemporaryDirectory(prefix="mjcplan-demo-") as folder:
            env["MJCPLAN_CACHE"] = f"{folder}/cache"
            for label in ("cold", "warm"):
                start = time.perf_counter()
                subprocess.run([sys.executable, "-m", "mjcplan", "demo", "--out", f"{folder}/{label}", "-q"], env=env,
                               cwd=folder, capture_output=True, check=True, timeout=600)
                best[label] = min(best[label], time.perf_counter() - start)
    return best


def demo_table(rounds: int, before: Path | None, root: Path) -> tuple[list[str], dict]:
    now = _demo_times(root, rounds)
    old = _demo_times(before, rounds) if before is not None else None
    lines = ["| demo | wall (s) |" + (" before (s) |" if old else ""), "|---|---|" + ("---|" if old else "")]
    lines += [f"| {label} | {now[label]:.2f} |" + (f" {old[label]:.2f} |" if old else "") for label in now]
    return lines, {"rounds": rounds, "now": now, **({"before": old} if old else {})}
