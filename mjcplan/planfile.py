"""Plan files: a :class:`~mjcplan.pipeline.ManipulationPlan` saved as ``.npz`` (arrays + a JSON header) so
``mjcplan replay`` and ``mjcplan render`` can use it later. Written under a temporary name and renamed."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .errors import MjcplanError
from .grasps import Grasp
from .motion import RobotTrajectory
from .pipeline import ManipulationPlan

_TRAJECTORY_ARRAYS = ("qpos", "arm_q", "predicted_torques", "torque_limits", "hand_forces", "hand_torques",
                      "position_errors", "rotation_errors", "step_times")
_PLAN_ARRAYS = ("object_path", "hand_forces", "hand_torques", "thicknesses", "contact_counts")


def save_plan(plan: ManipulationPlan, scene_path, path) -> Path:
    path = Path(path)
    arrays = {f"plan_{k}": getattr(plan, k) for k in _PLAN_ARRAYS}
    header = {"scene_path": str(Path(scene_path).resolve()), "scene_name": plan.scene_name, "success": plan.success,
              "reason": plan.reason, "thickness_mode": plan.thickness_mode, "sampler": plan.sampler, "seed": plan.seed,
              "stats": plan.stats, "grasp_outcomes": plan.grasp_outcomes}
    if plan.grasp is not None:
        arrays["grasp_tcp_in_object"] = plan.grasp.tcp_in_object
        header["grasp"] = {"width": plan.grasp.width, "depth": plan.grasp.depth, "index": plan.grasp.index}
    for label, trajectory in (("trajectory", plan.robot_trajectory), ("baseline", plan.baseline_trajectory)):
        if trajectory is not None:
            for k in _TRAJECTORY_ARRAYS:
                arrays[f"{label}_{k}"] = getattr(trajectory, k)
            header[label] = {"success": trajectory.success, "reason": trajectory.reason, "torque_limited": trajectory.torque_limited}
    arrays["header"] = np.frombuffer(json.dumps(header, default=float).encode(), dtype=np.uint8)
    tmp = path.with_name(path.name + ".partial.npz")
    try:
        np.savez(tmp, **arrays)
        os.replace(tmp, path)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        raise MjcplanError(f"cannot write the plan {path}: {err.strerror}: choose a writable folder") from None
    return path


def load_plan(path) -> tuple[ManipulationPlan, str]:
    """(plan, scene path) from a plan file; one-line errors for a missing or foreign file."""
    path = Path(path)
    if not path.is_file():
        raise MjcplanError(f"plan file '{path}' not found: write one with 'mjcplan plan SCENE --out PLAN.npz'")
    try:
        data = np.load(path, allow_pickle=False)
        header = json.loads(bytes(data["header"]).decode())
    except Exception:
        raise MjcplanError(f"'{path}' is not an mjcplan plan file (.npz written by 'mjcplan plan')") from None
    plan = ManipulationPlan(header["success"], header["reason"], header["scene_name"], header["thickness_mode"],
                            header["sampler"], header["seed"], stats=header["stats"], grasp_outcomes=header["grasp_outcomes"])
    for k in _PLAN_ARRAYS:
        setattr(plan, k, data[f"plan_{k}"])
    if "grasp" in header:
        g = header["grasp"]
        plan.grasp = Grasp(data["grasp_tcp_in_object"], g["width"], g["depth"], g["index"])
    for label, attribute in (("trajectory", "robot_trajectory"), ("baseline", "baseline_trajectory")):
        if label in header:
            arrays = {k: data[f"{label}_{k}"] for k in _TRAJECTORY_ARRAYS}
            setattr(plan, attribute, RobotTrajectory(success=header[label]["success"], reason=header[label]["reason"],
                                                     torque_limited=header[label]["torque_limited"], **arrays))
    return plan, header["scene_path"]
