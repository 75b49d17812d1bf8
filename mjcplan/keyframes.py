"""The scene's ``start`` and ``goal`` keyframes read and checked: every qpos number written (as the parsed
spec has them: MuJoCo pads a short keyframe), finite, no zero quaternion (MuJoCo would make it the identity),
the robot's joints within their ranges (to a rounding tolerance), and a warning where the goal keyframe
moves the robot (only the object's goal pose is used)."""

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


def written_spec(path: Path) -> mujoco.MjSpec | None:
    """The scene parsed as written (before compiling: keyframes as long as written, quaternions not yet
    normalised, the compiler's settings), or None if the spec API cannot parse what compiled."""
    try:
        with mujoco_warnings():  # the same warnings as the compile's
            return mujoco.MjSpec.from_file(str(path))
    except Exception:  # noqa: BLE001 - the model compiled, so the file parses; be lenient if the spec API differs
        return None


# Below this norm MuJoCo turns a quaternion into the identity when it normalises it (its mjMINVAL is 1e-15).
ZERO_QUATERNION = 1e-9


def _quaternion_adr(model: mujoco.MjModel) -> list[tuple[int, int]]:
    """(joint, qpos address of its quaternion) for the free and ball joints."""
    out = []
    for j in range(model.njnt):
        kind = int(model.jnt_type[j])
        if kind in (int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)):
            out.append((j, int(model.jnt_qposadr[j]) + (3 if kind == int(mujoco.mjtJoint.mjJNT_FREE) else 0)))
    return out


def _check_written(name: str, written, model: mujoco.MjModel, path: Path, names: list) -> None:
    """The keyframe as written: every qpos number, and no zero quaternion (MuJoCo makes one the identity)."""
    count = len(written) if written is not None else model.nq
    if count != model.nq:
        missing = ", ".join(names[count:][:7]) + (", ..." if model.nq - count > 7 else "")
        raise SceneError(f"{path.name}: keyframe '{name}' has {count} qpos numbers, the model has {model.nq}"
                         + (f" (missing: {missing})" if count < model.nq else "")
                         + ": write exactly one number per qpos (MuJoCo would fill missing ones with defaults)")
    if written is None:
        return
    for joint, adr in _quaternion_adr(model):
        quat = np.asarray(written[adr : adr + 4], dtype=float)
        if np.all(np.isfinite(quat)) and np.linalg.norm(quat) < ZERO_QUATERNION:
            label = names[adr].rsplit(" ", 1)[0]
            raise SceneError(f"{path.name}: keyframe '{name}' gives {label} the quaternion {quat.tolist()}: give a unit "
                             "quaternion qw qx qy qz (MuJoCo would silently make a zero one the identity)")


def check_keyframes(model: mujoco.MjModel, path: Path, warnings=(), spec: mujoco.MjSpec | None = None) -> dict[str, np.ndarray]:
    """The 'start' and 'goal' qpos, checked: every number given, finite, no zero quaternion, each limited
    joint within range; then MuJoCo's ``warnings`` from compiling are logged. ``spec``: the scene as written
    (:func:`written_spec`; parsed here when not given)."""
    spec = written_spec(path) if spec is None else spec
    # MuJoCo pads a short keyframe with qpos0; only the parsed spec still knows how many were written
    written = {key.name: list(key.qpos) for key in spec.keys} if spec is not None else {}
    names = _qpos_names(model)
    keys = {}
    for name in ("start", "goal"):
        kid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, name)
        if kid < 0:
            raise SceneError(f"{path} has no keyframe '{name}': add <key name='{name}' qpos='...'/> with the object's {name} pose")
        _check_written(name, written.get(name), model, path, names)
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
    log_warnings(path, warnings)
    return keys


def log_warnings(path: Path, warnings) -> None:
    """MuJoCo's warnings from compiling ``path``, each once, as the loader's warnings."""
    for message in dict.fromkeys(warnings):
        logger.warning("%s: MuJoCo: %s", path.name, message)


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

