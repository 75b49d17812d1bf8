"""Plan files: a :class:`~mjcplan.planning.plan.ManipulationPlan` saved as ``.npz`` so ``mjcplan replay`` and
``mjcplan render`` can use it later.

Format (version 2): a JSON ``header`` (``format``, ``version``, the scene's path, name and
:attr:`~mjcplan.scene.Scene.fingerprint`, the plan's scalars, the grasp's and each trajectory's scalars)
and every array of the plan (``plan_<field>``: object path, hand forces and torques, the static QP's
hand forces, thicknesses, contact counts), of the grasp (``grasp_tcp_in_object``) and of each
trajectory (``trajectory_<field>``, ``baseline_<field>``). Arrays are taken from the dataclasses'
fields, so a field added there is saved too.

:func:`load_plan` checks what it reads: the header's keys and types, every array numeric, the known
ones of the right shape (poses of 7 numbers, one row per path step) and finite where NaN would replay
as nonsense; a malformed file is one :class:`PlanFileError` line. :func:`check_scene` refuses a scene
whose fingerprint is not the plan's (another scene, or this one edited since), and a trajectory whose
width is not the scene's ``nq``. Version 1 files (no version, no fingerprint) still load; their scene
cannot be checked and a warning says so. The file is written under a unique temporary name and
renamed (:func:`mjcplan.atomic.atomic_write`).
"""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path

import numpy as np

from mjcplan.atomic import atomic_write, refuse_inputs
from mjcplan.errors import PlanFileError
from mjcplan.grasping.grasps import Grasp
from mjcplan.planning.plan import GraspAttempt, ManipulationPlan
from mjcplan.robot.motion import RobotTrajectory

FORMAT = "mjcplan-plan"
VERSION = 3  # 3: the grasp attempts as GraspAttempt.to_dict() rows ("attempts"); 2 had "grasp_outcomes"
logger = logging.getLogger(__name__)

# Known arrays: trailing shape (None = any length), whether they must be finite, whether one row per step.
_SHAPES = {
    "object_path": ((7,), True, True), "hand_forces": ((3,), True, True), "hand_torques": ((3,), True, True),
    "static_hand_forces": ((3,), True, True), "thicknesses": ((), True, True), "contact_counts": ((), False, True),
    "qpos": ((None,), True, True), "arm_q": ((None,), True, True), "predicted_torques": ((7,), False, True),
    "torque_limits": ((7,), True, False), "position_errors": ((), False, True), "rotation_errors": ((), False, True),
    "step_times": ((), False, True),
}
_HEADER_TYPES = {"scene_name": str, "success": bool, "reason": str, "thickness_mode": str, "sampler": str,
                 "stats": dict}


def _array_fields(cls) -> list[str]:
    """The fields of a dataclass that hold arrays (by their default or their annotation)."""
    names = []
    for f in dataclasses.fields(cls):
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        if isinstance(default, np.ndarray) or "ndarray" in str(f.type):
            names.append(f.name)
    return names


def save_plan(plan: ManipulationPlan, scene, path) -> Path:
    """Write ``plan`` to ``path``. ``scene``: the :class:`~mjcplan.scene.Scene` it was planned in (or its
    file, which is then loaded to take its fingerprint)."""
    from mjcplan.scene import Scene, load_scene

    path = Path(path)
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    from mjcplan.scenefiles import scene_files

    refuse_inputs([(path, "plan file")], scene_files(scene.path))  # never over the scene or a file it includes
    arrays = {f"plan_{k}": np.asarray(getattr(plan, k)) for k in _array_fields(ManipulationPlan)}
    header = {"format": FORMAT, "version": VERSION, "scene_path": str(Path(scene.path).resolve()),
              "scene_fingerprint": scene.fingerprint, "scene_name": plan.scene_name, "success": plan.success,
              "reason": plan.reason, "thickness_mode": plan.thickness_mode, "sampler": plan.sampler, "seed": plan.seed,
              "stats": plan.stats, "attempts": [a.to_dict() for a in plan.attempts]}
    if plan.grasp is not None:
        arrays["grasp_tcp_in_object"] = np.asarray(plan.grasp.tcp_in_object)
        header["grasp"] = {"width": plan.grasp.width, "depth": plan.grasp.depth, "index": plan.grasp.index}
    for label, trajectory in (("trajectory", plan.robot_trajectory), ("baseline", plan.baseline_trajectory)):
        if trajectory is not None:
            for k in _array_fields(RobotTrajectory):
                arrays[f"{label}_{k}"] = np.asarray(getattr(trajectory, k))
            header[label] = {f.name: getattr(trajectory, f.name) for f in dataclasses.fields(RobotTrajectory)
                             if f.name not in _array_fields(RobotTrajectory)}
    arrays["header"] = np.frombuffer(json.dumps(header, default=_plain).encode(), dtype=np.uint8)
    with atomic_write(path) as tmp, open(tmp, "wb") as f:  # a file object: np.savez would append .npz to a name
        np.savez(f, **arrays)
    return path


def _plain(value):
    """JSON for numpy scalars and arrays in stats."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return float(value)


def load_plan(path, scene=None) -> tuple[ManipulationPlan, str]:
    """(plan, scene path) from a plan file, checked (see the module docstring); with ``scene``, also
    :func:`check_scene`. One-line :class:`PlanFileError` for a missing, foreign or malformed file."""
    path = Path(path)
    if path.is_dir():
        raise PlanFileError(f"plan file '{path}' is a folder: pass the .npz written by 'mjcplan plan'")
    if not path.is_file():
        raise PlanFileError(f"plan file '{path}' not found: write one with 'mjcplan plan SCENE --out PLAN.npz'")
    foreign = f"'{path}' is not an mjcplan plan file (.npz written by 'mjcplan plan')"
    try:
        with np.load(path, allow_pickle=False) as data:
            header = json.loads(bytes(data["header"]).decode())
            arrays = {}
            for k in data.files:
                if k != "header":
                    try:
                        arrays[k] = data[k]
                    except ValueError:  # an object array: it would need pickle, which a plan file never uses
                        raise PlanFileError(f"{path}: array '{k}' is not numeric: write the plan again with 'mjcplan plan'") from None
    except PlanFileError:
        raise
    except Exception:  # noqa: BLE001 - not a zip, no header, not JSON: all mean "not ours"
        raise PlanFileError(foreign) from None
    plan = _build(path, header, arrays)
    if scene is not None:
        check_scene(plan, scene, path)
    return plan, header.get("scene_path", "")


def _malformed(path, what) -> PlanFileError:
    return PlanFileError(f"{path} is malformed: {what}: write it again with 'mjcplan plan'")


def _checked(path, name: str, value, steps: int | None) -> np.ndarray:
    """``value`` as a numeric array of the shape ``name`` must have (``steps`` rows for per-step arrays)."""
    if value.dtype.kind not in "biuf":
        raise _malformed(path, f"array '{name}' holds {value.dtype} values, not numbers")
    field = name.split("_", 1)[1]
    trailing, finite, per_step = _SHAPES.get(field, (None, False, False))
    if trailing is not None:
        rest = value.shape[1:] if per_step else value.shape
        if value.ndim != len(trailing) + per_step or any(want is not None and have != want for have, want in zip(rest, trailing)):
            raise _malformed(path, f"array '{name}' has shape {value.shape}")
        optional = field == "static_hand_forces" and len(value) == 0  # plans made without the static QP's forces
        if per_step and steps is not None and len(value) != steps and not optional:
            raise _malformed(path, f"array '{name}' has {len(value)} rows, the object path {steps}")
    if finite and value.dtype.kind == "f" and not np.all(np.isfinite(value)):
        raise _malformed(path, f"array '{name}' contains NaN or infinite values")
    return value


def _build(path, header, arrays) -> ManipulationPlan:
    if not isinstance(header, dict):
        raise _malformed(path, "its header is not a JSON object")
    version = header.get("version", 1)
    if header.get("format", FORMAT) != FORMAT or not isinstance(version, int):
        raise PlanFileError(f"'{path}' is not an mjcplan plan file (format {header.get('format')!r})")
    if version > VERSION:
        raise PlanFileError(f"{path} is a version {version} plan file, this mjcplan reads up to version {VERSION}: upgrade mjcplan")
    for key, kind in _HEADER_TYPES.items():
        if not isinstance(header.get(key), kind):
            raise _malformed(path, f"header '{key}' is {'missing' if key not in header else type(header[key]).__name__}")
    seed = header.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        raise _malformed(path, f"header 'seed' is {seed!r}")
    if "plan_object_path" not in arrays:
        raise _malformed(path, "the array 'plan_object_path' is missing")
    steps = len(_checked(path, "plan_object_path", arrays["plan_object_path"], None))
    plan = ManipulationPlan(header["success"], header["reason"], header["scene_name"], header["thickness_mode"],
                            header["sampler"], seed, stats=header["stats"], attempts=_attempts(path, header))
    for k in _array_fields(ManipulationPlan):
        if f"plan_{k}" in arrays:
            setattr(plan, k, _checked(path, f"plan_{k}", arrays[f"plan_{k}"], steps))
        elif k != "static_hand_forces":  # version 1 files did not save it; its default (no rows) stands
            raise _malformed(path, f"the array 'plan_{k}' is missing")
    if "grasp" in header:
        grasp = header["grasp"]
        tcp = arrays.get("grasp_tcp_in_object")
        if not isinstance(grasp, dict) or tcp is None or tcp.shape != (7,) or tcp.dtype.kind != "f" or not np.all(np.isfinite(tcp)):
            raise _malformed(path, "the grasp is not a finite pose of 7 numbers with width, depth and index")
        try:
            plan.grasp = Grasp(tcp, float(grasp["width"]), float(grasp["depth"]), int(grasp["index"]))
        except (KeyError, TypeError, ValueError):
            raise _malformed(path, f"the grasp header is {grasp!r}") from None
    trajectory_arrays = _array_fields(RobotTrajectory)
    for label, attribute in (("trajectory", "robot_trajectory"), ("baseline", "baseline_trajectory")):
        if label not in header:
            continue
        scalars = header[label]
        if not isinstance(scalars, dict):
            raise _malformed(path, f"header '{label}' is {scalars!r}")
        values = {}
        for k in trajectory_arrays:
            if f"{label}_{k}" not in arrays:
                raise _malformed(path, f"the array '{label}_{k}' is missing")
            values[k] = _checked(path, f"{label}_{k}", arrays[f"{label}_{k}"], steps)
        try:
            setattr(plan, attribute, RobotTrajectory(**scalars, **values))
        except TypeError as err:
            raise _malformed(path, f"the {label}: {err}") from None
    plan.scene_fingerprint = header.get("scene_fingerprint")  # for check_scene; not a ManipulationPlan field
    return plan


def check_scene(plan: ManipulationPlan, scene, path="the plan") -> None:
    """Refuse ``scene`` if it is not the one ``plan`` (loaded from a file) was made in."""
    expected = getattr(plan, "scene_fingerprint", None)
    if expected is None:
        logger.warning("%s has no scene fingerprint (a version 1 plan file): cannot check that %s is the scene it "
                       "was planned in", path, scene.path)
    elif expected != scene.fingerprint:
        raise PlanFileError(f"{path} was planned in another scene than {scene.path} (fingerprint {expected}, the "
                            f"scene's {scene.fingerprint}; edited since?): plan again with 'mjcplan plan {scene.path}'")
    for label in ("robot_trajectory", "baseline_trajectory"):
        trajectory = getattr(plan, label)
        if trajectory is not None and trajectory.qpos.ndim == 2 and trajectory.qpos.shape[1] != scene.model.nq:
            raise PlanFileError(f"{path}: the trajectory has {trajectory.qpos.shape[1]} numbers per step, the scene's "
                                f"qpos {scene.model.nq}: plan again")


def _attempts(path: Path, header: dict) -> tuple:
    """The grasp attempts of a plan file's header (version 2 files wrote them as "grasp_outcomes")."""
    rows = header.get("attempts", header.get("grasp_outcomes"))
    if not isinstance(rows, list):
        raise _malformed(path, "header 'attempts' is " + ("missing" if rows is None else type(rows).__name__))
    try:
        return tuple(GraspAttempt.from_dict(row) for row in rows)
    except (KeyError, TypeError, ValueError) as err:
        raise _malformed(path, f"a grasp attempt in its header is unreadable ({err})") from None
