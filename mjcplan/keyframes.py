"""The scene's ``start`` and ``goal`` keyframes read and checked: the object's free joint in both, the robot's
joints within their ranges (to a rounding tolerance), and a warning where the goal keyframe moves the robot
(only the object's goal pose is used)."""

from __future__ import annotations

import logging
from pathlib import Path

import mujoco
import numpy as np

from mjcplan.bodies import mujoco_warnings
from mjcplan.errors import SceneError

logger = logging.getLogger("mjcplan.scene")  # the scene loader's warnings, under its name


def _qpos_names(model: mujoco.MjModel) -> list[str]:
    """A name for every qpos number: the joint's, with the component for free and ball joints."""
    names = [""] * model.nq
    for j in range(model.njnt):
        joint = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint #{j}"
        adr = int(model.jnt_qposadr[j])
        kind = int(model.jnt_type[j])
        if kind == int(mujoco.mjtJoint.mjJNT_FREE):
            parts = ("x", "y", "z", "qw", "qx", "qy", "qz")
        elif kind == int(mujoco.mjtJoint.mjJNT_BALL):
            parts = ("qw", "qx", "qy", "qz")
        else:
            parts = ("",)
        for k, part in enumerate(parts):
            names[adr + k] = f"{joint} {part}".strip()
    return names


_SCALAR_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
RANGE_TOLERANCE = 1e-6  # rad or m: keyframes written with rounded limits (0.042 of a 0.042 range) pass


def check_keyframes(model: mujoco.MjModel, path: Path, warnings=()) -> dict[str, np.ndarray]:
    """The 'start' and 'goal' qpos, checked: every number given, finite, each limited joint within range;
    then MuJoCo's ``warnings`` from compiling are logged."""
    try:  # MuJoCo pads a short keyframe with qpos0; only the parsed spec still knows how many were written
        with mujoco_warnings():  # the same warnings as the compile's
            written = {key.name: len(key.qpos) for key in mujoco.MjSpec.from_file(str(path)).keys}
    except Exception:  # noqa: BLE001 - the model compiled, so the file parses; be lenient if the spec API differs
        written = {}
    names = _qpos_names(model)
    keys = {}
    for name in ("start", "goal"):
        kid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, name)
        if kid < 0:
            raise SceneError(f"{path} has no keyframe '{name}': add <key name='{name}' qpos='...'/> with the object's {name} pose")
        count = written.get(name, model.nq)
        if count != model.nq:
            missing = ", ".join(names[count:][:7]) + (", ..." if model.nq - count > 7 else "")
            raise SceneError(f"{path.name}: keyframe '{name}' has {count} qpos numbers, the model has {model.nq}"
                             + (f" (missing: {missing})" if count < model.nq else "")
                             + ": write exactly one number per qpos (MuJoCo would fill missing ones with defaults)")
        qpos = model.key_qpos[kid].copy()
        bad = np.flatnonzero(~np.isfinite(qpos))
        if bad.size:
            raise SceneError(f"{path.name}: keyframe '{name}' qpos[{bad[0]}] ({names[bad[0]]}) is {qpos[bad[0]]}: "
                             "give finite numbers")
        for j in range(model.njnt):
            if not model.jnt_limited[j] or int(model.jnt_type[j]) not in _SCALAR_JOINTS:
                continue
            value = qpos[model.jnt_qposadr[j]]
            low, high = model.jnt_range[j]
            if not low - RANGE_TOLERANCE <= value <= high + RANGE_TOLERANCE:
                joint = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
                raise SceneError(f"{path.name}: keyframe '{name}' sets {joint} = {value:g}, outside its range "
                                 f"[{low:g}, {high:g}]: move it within the range")
        keys[name] = qpos
    for message in dict.fromkeys(warnings):
        logger.warning("%s: MuJoCo: %s", path.name, message)
    return keys


_WARNED_GOAL_ROBOT: set = set()


def warn_goal_robot(model: mujoco.MjModel, adr: np.ndarray, keys: dict, path: Path) -> None:
    """The robot part of keyframe 'goal' (its qpos addresses ``adr``) is not used (the robot's goal
    configuration comes from IK at the goal pose of the object): say so, once per scene file, when it
    differs from 'start''s."""
    differs = np.flatnonzero(np.abs(keys["goal"][adr] - keys["start"][adr]) > RANGE_TOLERANCE)
    if differs.size and path not in _WARNED_GOAL_ROBOT:
        _WARNED_GOAL_ROBOT.add(path)
        names = _qpos_names(model)
        logger.warning("%s: the robot part of keyframe 'goal' (%s) is ignored: the robot starts as in 'start' and "
                       "reaches the goal by IK; only the object's part of 'goal' is used", path.name,
                       ", ".join(names[adr[i]] for i in differs[:4]) + (", ..." if differs.size > 4 else ""))

