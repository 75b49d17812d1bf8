"""Monte Carlo verification (docs/design.md §12): a plan replayed ``trials`` times, each in a world drawn
from an :class:`~mjcplan.envs.uncertainty.Uncertainty`, and the share that succeeds with its 95 % Wilson
interval.

**A trial's success is the task's outcome** (``TRIAL_CLAUSES`` of the replay's verdict): every joint torque
within its limit (the motors' limits enforced, as on the robot), the hand's force within the payload, no
slip in the hand beyond 5 mm / 3° after the pads took hold, and after release the object at the goal (within
its tolerance), at rest, let go. Where the grasp landed is reported, not failed by itself: a displaced object
is grasped where it lies.

Trials are independent: trial ``k`` of seed ``s`` draws its world from its own generator
(:func:`~mjcplan.envs.uncertainty.draw`), so it is the same trial whichever process runs it, in whichever
order; ``mjcplan replay PLAN --perturb-seed k --seed s`` replays exactly it. Rows go to a JSONL file one per
trial as they finish; a rerun with the same plan, uncertainty, seed, execution, scene model and mjcplan code skips the trials it has.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mjcplan.envs.measurements import (
    PAYLOAD_MARGIN,
    RELEASE_FORCE_TOLERANCE,
    SLIP_ROTATION_TOLERANCE,
    SLIP_TOLERANCE,
    ReplayReport,
)
from mjcplan.envs.replaying import replay
from mjcplan.envs.uncertainty import Uncertainty, draw
from mjcplan.errors import MjcplanError, ParameterError
from mjcplan.scene import Scene, load_scene

TRIAL_CLAUSES = ("torque", "payload", "slip", "rest")
MAX_TRIALS = 100_000


def trial_failures(report: ReplayReport) -> tuple[str, ...]:
    return tuple(c for c in report.failures if c in TRIAL_CLAUSES)


def severity(report: ReplayReport) -> float:
    """How far the worst clause went, in units of its tolerance (above 1: failed)."""
    return float(max(np.max(report.peak_torque_ratio), report.peak_hand_force / (PAYLOAD_MARGIN * report.payload_force),
                     report.in_hand_slip / SLIP_TOLERANCE, report.in_hand_rotation / SLIP_ROTATION_TOLERANCE,
                     report.rest_position_error / report.goal_position_tolerance,
                     report.rest_rotation_error / report.goal_rotation_tolerance,
                     report.hand_force_after_release / RELEASE_FORCE_TOLERANCE))


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """The 95 % Wilson score interval of a success rate (E. B. Wilson, JASA 22(158), 1927)."""
    if trials <= 0:
        return 0.0, 1.0
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return max(0.0, centre - half), min(1.0, centre + half)


def plan_signature(plan) -> str:
    """A short digest of what a replay of ``plan`` depends on (path, grasp, trajectory)."""
    digest = hashlib.sha256()
    for array in (plan.object_path, plan.robot_trajectory.qpos, plan.robot_trajectory.hand_forces, plan.grasp.tcp_in_object):
        digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
    return digest.hexdigest()[:16]


def run_trial(scene: Scene, plan, uncertainty: Uncertainty, seed: int, trial: int, retarget: bool = True,
              log_path=None, grip_force: float | None = None) -> dict:
    """One trial as a JSON-ready row (see the module docstring); ``grip_force``: the nominal grip force per pad
    (N; default the MJCF's), which the trial's ``grip_force`` factor scales."""
    perturbation = draw(uncertainty, seed, trial)
    t0 = time.perf_counter()
    report = replay(scene, plan, perturbation=perturbation, retarget=retarget, torque_limits="enforced", log_path=log_path,
                    grip_force=grip_force,
                    metadata={"perturbation": json.dumps(perturbation.to_dict()), "perturb_seed": trial, "verify_seed": seed})
    failures = trial_failures(report)
    return {"trial": trial, "seed": seed, "ok": not failures, "failures": list(failures),
            "severity": round(severity(report), 4), "perturbation": perturbation.to_dict(),
            "execution": report.execution, "measured": _measured(report), "log_path": report.log_path,
            "wall_time": round(time.perf_counter() - t0, 3)}


def _measured(report: ReplayReport) -> dict:
    return {"peak_torque_ratio": [round(float(x), 4) for x in report.peak_torque_ratio],
            "peak_hand_force": round(report.peak_hand_force, 2), "payload_force": round(report.payload_force, 2),
            "in_hand_slip_mm": round(report.in_hand_slip * 1000, 2), "in_hand_rotation_deg": round(math.degrees(report.in_hand_rotation), 2),
            "grasp_offset_mm": round(report.grasp_offset * 1000, 2),
            "rest_position_error_cm": round(report.rest_position_error * 100, 2),
            "rest_rotation_error_deg": round(math.degrees(report.rest_rotation_error), 2),
            "hand_force_after_release": round(report.hand_force_after_release, 2)}


@dataclass
class VerifyResult:
    scene_name: str
    trials: int
    seed: int
    retarget: bool
    uncertainty: Uncertainty
    rows: list = field(default_factory=list)  # run_trial's rows, by trial
    jsonl: Path | None = None

    @property
    def successes(self) -> int:
        return sum(bool(r["ok"]) for r in self.rows)

    @property
    def success_rate(self) -> float:
        return self.successes / max(len(self.rows), 1)

    @property
    def interval(self) -> tuple[float, float]:
        return wilson_interval(self.successes, len(self.rows))

    def clause_counts(self) -> dict:
        counts = {c: 0 for c in TRIAL_CLAUSES}
        for row in self.rows:
            for clause in row["failures"]:
                counts[clause] += 1
        return {c: n for c, n in counts.items() if n}

    def worst(self, n: int = 3) -> list:
        failed = [r for r in self.rows if not r["ok"]] or list(self.rows)
        return sorted(failed, key=lambda r: -r["severity"])[:n]

    def to_dict(self) -> dict:
        low, high = self.interval
        return {"scene": self.scene_name, "trials": len(self.rows), "successes": self.successes,
                "success_rate": round(self.success_rate, 4), "wilson_95": [round(low, 4), round(high, 4)],
                "seed": self.seed, "retarget": self.retarget, "failures": self.clause_counts(),
                "uncertainty": self.uncertainty.to_dict(), "worst": [r["trial"] for r in self.worst()],
                "jsonl": str(self.jsonl) if self.jsonl else None}


def check_trials(trials) -> int:
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or not 1 <= trials <= MAX_TRIALS:
        raise ParameterError(f"trials must be a whole number from 1 to {MAX_TRIALS}, got {trials!r}")
    return int(trials)


def _config(scene: Scene, plan, uncertainty: Uncertainty, seed: int, retarget: bool) -> dict:
    return {"scene": scene.name, "plan": plan_signature(plan), "seed": seed, "retarget": retarget,
            "uncertainty": uncertainty.to_dict(), "code": code_signature(), "model": model_signature(scene)}


def model_signature(scene: Scene) -> str:
    """A digest of the scene's compiled model (MuJoCo's own binary of it): the robot's and the scene's MJCF
    as they are now, masses, friction and gains included."""
    import mujoco

    buffer = np.empty(mujoco.mj_sizeModel(scene.model), dtype=np.uint8)
    mujoco.mj_saveModel(scene.model, None, buffer)
    return hashlib.sha256(buffer).hexdigest()[:16]


@functools.cache
def code_signature() -> dict:
    """What the trials were run with: MuJoCo's version and a digest of mjcplan's code (the replay's model
    and controller, and the planner a re-targeted trial may re-plan with). A trials file resumes only under
    the same: trials replayed before a change of the physics (say, its friction's ``impratio``) are not
    counted with trials after it."""
    import mujoco

    package = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(path.read_bytes())
    return {"mujoco": mujoco.__version__, "mjcplan": digest.hexdigest()[:16]}


def _trial_row(line: bytes) -> dict | None:
    """The trial row on one line, or None for anything that is not a whole one."""
    try:
        row = json.loads(line)
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    return row if isinstance(row, dict) and "trial" in row and "config" in row else None


def _load_rows(jsonl: Path, config: dict) -> dict:
    """The finished trials in ``jsonl`` (whole rows only) of this verification; another one's is refused."""
    rows = {}
    if not jsonl.is_file():
        return rows
    for line in jsonl.read_bytes().split(b"\n"):
        row = _trial_row(line)
        if row is None:
            continue
        if row["config"] != config:
            raise MjcplanError(f"{jsonl} holds trials of another verification (plan, uncertainty, seed, execution, "
                               "the scene's model or mjcplan's code differ): give another --out folder, or delete "
                               "that file to start again")
        rows.setdefault(row["trial"], {k: v for k, v in row.items() if k != "config"})
    return rows


_WORKER: dict = {}


def _worker_init(scene_path: str, plan_bytes: bytes, uncertainty: Uncertainty, seed: int, retarget: bool,
                 grip_force: float | None) -> None:
    """In each worker process: the scene loaded and compiled once, the plan, the settings (reused by every trial)."""
    import pickle
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the driver's to handle
    _WORKER.update(scene=load_scene(scene_path), plan=pickle.loads(plan_bytes), uncertainty=uncertainty, seed=seed,
                   retarget=retarget, grip_force=grip_force)


def _worker_trial(trial: int) -> dict:
    w = _WORKER
    return run_trial(w["scene"], w["plan"], w["uncertainty"], w["seed"], trial, w["retarget"], grip_force=w["grip_force"])


def _rows(scene, plan, uncertainty, seed, retarget, todo, jobs, grip_force):
    """The rows of the trials ``todo``, as they finish: here (``jobs`` 1) or in ``jobs`` processes."""
    if jobs <= 1 or len(todo) <= 1:
        for trial in todo:
            yield run_trial(scene, plan, uncertainty, seed, trial, retarget, grip_force=grip_force)
        return
    import pickle

    with ProcessPoolExecutor(max_workers=min(jobs, len(todo)), initializer=_worker_init,
                             initargs=(str(scene.path), pickle.dumps(plan), uncertainty, seed, retarget, grip_force)) as pool:
        futures = [pool.submit(_worker_trial, trial) for trial in todo]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            for future in futures:
                future.cancel()


def verify(scene: Scene, plan, uncertainty: Uncertainty = Uncertainty(), trials: int = 50, seed: int = 0, *,
           retarget: bool = True, jobs: int = 1, jsonl=None, progress=None, grip_force: float | None = None) -> VerifyResult:
    """Replay ``plan`` in ``trials`` worlds drawn from ``uncertainty`` (see the module docstring).

    ``retarget``: the tolerant execution (the plan re-targeted to the object's observed pose,
    :mod:`mjcplan.envs.execution`); ``False`` executes the plan as made. ``jobs``: worker processes, each
    loading the scene once. ``jsonl``: a file for the rows (appended as trials finish; trials already in it
    are not run again). ``progress(done, total)`` is called after each trial. ``grip_force``: the nominal grip
    force per pad in N (default the MJCF's)."""
    from mjcplan.atomic import OutputLock, check_output, repair_jsonl_tail

    if not isinstance(scene, Scene):
        raise ParameterError(f"scene must be a Scene (mjcplan.load_scene), not {type(scene).__name__}")
    if not isinstance(uncertainty, Uncertainty):
        raise ParameterError(f"uncertainty must be an mjcplan.Uncertainty, not {type(uncertainty).__name__}")
    if getattr(plan, "robot_trajectory", None) is None or plan.grasp is None:
        raise ParameterError("the plan has no robot trajectory to verify: plan with optimise_motion=True and check plan.success")
    trials = check_trials(trials)
    draw(uncertainty, seed, 0)  # checks the seed
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise ParameterError(f"jobs must be a whole number >= 1, got {jobs!r}")
    from mjcplan.envs.model import check_grip_force

    check_grip_force(grip_force)
    config = _config(scene, plan, uncertainty, int(seed), bool(retarget))
    config["grip_force"] = grip_force
    result = VerifyResult(scene.name, trials, int(seed), bool(retarget), uncertainty)
    jsonl = check_output(Path(jsonl), "trials file") if jsonl is not None else None
    result.jsonl = jsonl
    lock = OutputLock([jsonl], holder="mjcplan verify") if jsonl is not None else OutputLock([])
    with lock:
        if jsonl is not None:  # a verification killed mid-row left a torn line: cut it, or the next row is glued on
            repair_jsonl_tail(jsonl, lambda line: _trial_row(line) is not None)
        done = _load_rows(jsonl, config) if jsonl is not None else {}
        done = {k: row for k, row in done.items() if k < trials}
        todo = [k for k in range(trials) if k not in done]
        out = open(jsonl, "a") if jsonl is not None else None
        try:
            for row in _rows(scene, plan, uncertainty, int(seed), bool(retarget), todo, int(jobs), grip_force):
                done[row["trial"]] = row
                if out is not None:
                    out.write(json.dumps({**row, "config": config}) + "\n")
                    out.flush()
                    os.fsync(out.fileno())
                if progress is not None:
                    progress(len(done), trials)
        finally:
            if out is not None:
                out.close()
    result.rows = [done[k] for k in sorted(done)]
    return result
