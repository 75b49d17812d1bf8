"""Checks of a scene as MuJoCo compiled it, not as its XML reads (docs/design.md §2): where the compiled model
cannot be what its author meant, the loader refuses it with one :class:`~mjcplan.errors.SceneError` line.

- **Angles are radians.** MuJoCo compiles the whole model with the last ``<compiler angle>`` it reads. The
  robot file sets radians; a scene that sets degrees anywhere either has its own angles read as radians
  (``euler="0 0 30"`` becomes 30 rad) or, set after the robot's include, the robot's read as degrees. An
  angle of more than a full turn (an ``euler`` or ``axisangle`` as written, a hinge's range) cannot be
  meant as radians either.
- **One free body.** The planner moves body ``object`` and nothing else; the crust and the force QP take
  every other geom outside the robot as fixed environment. A body outside the robot that has a joint, or is
  a mocap body, would move or be moved, and its own contacts would be counted as the object's.
- **Finite numbers.** MuJoCo compiles a NaN in a position or a quaternion with only a warning; every float
  array of the compiled model must be finite.
- **Options the planner models.** Gravity straight down at the planner's g (its statics use that
  constant), contacts and constraints enabled, every option finite; robot parameters positive.
- **The object's scale.** An object larger than the robot's whole workspace (the base's slide plus twice
  the arm's reach) cannot be manipulated by it, and is most likely a mesh in millimetres: its grasp
  annotation alone would ask for gigabytes. Refused before any such work.
- **Geoms by id.** :func:`matching_geoms` checks that two models built from one scene (the scene and a
  planning model edited from it) list the same environment geoms in the same order, named or not.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from mjcplan.bodies import OBJECT_BODY, robot_bodies
from mjcplan.errors import SceneError
from mjcplan.scenefiles import compiler_angles

# Prefix of a compiled array -> the kind of element its rows are (for the message naming the bad number).
_KINDS = {
    "body": mujoco.mjtObj.mjOBJ_BODY, "geom": mujoco.mjtObj.mjOBJ_GEOM, "jnt": mujoco.mjtObj.mjOBJ_JOINT,
    "site": mujoco.mjtObj.mjOBJ_SITE, "cam": mujoco.mjtObj.mjOBJ_CAMERA, "light": mujoco.mjtObj.mjOBJ_LIGHT,
    "mesh": mujoco.mjtObj.mjOBJ_MESH, "mat": mujoco.mjtObj.mjOBJ_MATERIAL, "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR,
    "sensor": mujoco.mjtObj.mjOBJ_SENSOR, "tendon": mujoco.mjtObj.mjOBJ_TENDON, "eq": mujoco.mjtObj.mjOBJ_EQUALITY,
    "key": mujoco.mjtObj.mjOBJ_KEY, "pair": mujoco.mjtObj.mjOBJ_PAIR,
}
_COUNTS = {"body": "nbody", "geom": "ngeom", "jnt": "njnt", "site": "nsite", "cam": "ncam", "light": "nlight",
           "mesh": "nmesh", "mat": "nmat", "actuator": "nu", "sensor": "nsensor", "tendon": "ntendon", "eq": "neq",
           "key": "nkey", "pair": "npair"}


def check_angles(spec: mujoco.MjSpec | None, path: Path) -> None:
    """Refuse a scene whose angles MuJoCo did not compile as radians, or that sets degrees anywhere."""
    degrees = [where for where, value in compiler_angles(path) if value.strip().lower() == "degree"]
    compiled_degrees = spec is not None and bool(spec.compiler.degree)
    if not degrees and not compiled_degrees:
        return
    where = Path(degrees[0]).name if degrees else path.name
    effect = ("the robot's angles (joint ranges, frames) would be read as degrees" if compiled_degrees else
              "MuJoCo compiles the whole model with the last <compiler angle> it reads, the robot file's radian, so "
              "euler=\"0 0 30\" would be 30 rad")
    raise SceneError(f"{path.name}: angles must be radians: {where} sets <compiler angle=\"degree\"/>, and {effect}: "
                     "remove it and write every angle (euler, axisangle, joint ranges) in radians")


FULL_TURN = 2 * np.pi + 1e-3  # rad: no orientation needs more; 30 (meant as degrees) is 4.8 turns


def check_angle_values(spec: mujoco.MjSpec | None, model: mujoco.MjModel, path: Path) -> None:
    """Refuse an angle that cannot be meant as radians (more than a full turn): an ``euler`` or ``axisangle``
    of a body, geom, site, frame or camera as written (the parsed spec), a hinge's range as compiled."""
    kinds = {"bodies": "body", "geoms": "geom", "sites": "site", "frames": "frame", "cameras": "camera"}
    for kind, label in kinds.items() if spec is not None else ():
        for element in getattr(spec, kind):
            alt = element.alt
            if alt.type == mujoco.mjtOrientation.mjORIENTATION_EULER:
                written, angles, attribute = alt.euler, np.asarray(alt.euler), "euler"
            elif alt.type == mujoco.mjtOrientation.mjORIENTATION_AXISANGLE:
                written, angles, attribute = alt.axisangle, np.asarray(alt.axisangle)[3:], "axisangle"
            else:
                continue
            largest = float(np.max(np.abs(angles)))
            if largest > FULL_TURN:
                what = f"{label} '{element.name}'" if element.name else f"an unnamed {label}"
                raise SceneError(f"{path.name}: angles must be radians: {what} has {attribute} "
                                 f"\"{' '.join(f'{v:g}' for v in written)}\", more than a full turn: write it in "
                                 f"radians ({largest:g} degrees = {np.radians(largest):.4g} rad)")
    for joint in range(model.njnt):
        hinge = model.jnt_type[joint] == mujoco.mjtJoint.mjJNT_HINGE and model.jnt_limited[joint]
        if hinge and np.any(np.abs(model.jnt_range[joint]) > FULL_TURN):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
            raise SceneError(f"{path.name}: angles must be radians: hinge '{name}' has the range "
                             f"{' '.join(f'{v:g}' for v in model.jnt_range[joint])}, more than a full turn")


def _body_name(model: mujoco.MjModel, body: int) -> str:
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or f"#{body} (unnamed)"


def check_one_free_body(model: mujoco.MjModel, path: Path) -> None:
    """Refuse a body outside the robot, other than ``object``, that can move: it has a joint or is mocap."""
    obj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
    fixed = set(robot_bodies(model)) | {obj}
    if obj >= 0 and model.body_gravcomp[obj] != 0:
        raise SceneError(f"{path.name}: body 'object' has gravcomp=\"{model.body_gravcomp[obj]:g}\": the planner's "
                         "statics weigh the object in full, as the replay must: remove gravcomp")
    for joint in range(model.njnt):
        body = int(model.jnt_bodyid[joint])
        if body not in fixed:
            kind = mujoco.mjtJoint(int(model.jnt_type[joint])).name.removeprefix("mjJNT_").lower()
            raise SceneError(f"{path.name}: body '{_body_name(model, body)}' has a {kind} joint: the planner assumes one "
                             "free body, 'object', and a fixed environment: remove that joint (the body is then "
                             "environment) or make it part of the object")
    for body in range(model.nbody):
        if model.body_mocapid[body] >= 0 and body not in fixed:
            raise SceneError(f"{path.name}: body '{_body_name(model, body)}' is a mocap body: the planner assumes one "
                             "free body, 'object', and a fixed environment: remove mocap=\"true\"")


def _element(model: mujoco.MjModel, field: str, row: int) -> str:
    prefix = field.split("_", 1)[0]
    if prefix == "dof" and row < model.nv:
        prefix, row = "jnt", int(model.dof_jntid[row])
    if prefix not in _KINDS or getattr(model, field).shape[0] != getattr(model, _COUNTS[prefix]):
        return field
    name = mujoco.mj_id2name(model, _KINDS[prefix], row)
    return f"{field} of {_KINDS[prefix].name.removeprefix('mjOBJ_').lower()} " + (f"'{name}'" if name else f"#{row} (unnamed)")


def check_finite(model: mujoco.MjModel, path: Path) -> None:
    """Refuse a compiled model with a NaN or an infinity in any of its float arrays."""
    fields = [f for f in dir(model) if not f.startswith("_")]
    for field in sorted(fields, key=lambda f: f.split("_", 1)[0] not in _KINDS):  # elements' own arrays first
        try:
            values = getattr(model, field)
        except Exception:  # noqa: BLE001 - a property MuJoCo cannot give for this model
            continue
        if isinstance(values, np.ndarray) and values.dtype.kind == "f" and values.size and not np.all(np.isfinite(values)):
            row = int(np.argwhere(~np.isfinite(values))[0][0]) if values.ndim else 0
            raise SceneError(f"{path.name}: MuJoCo compiled a NaN or an infinity into {_element(model, field, row)}: "
                             "give finite numbers (positions, orientations, sizes, masses, friction)")


def check_options(model: mujoco.MjModel, path: Path, gravity: float) -> None:
    """Refuse ``<option>`` settings the planner does not model: a NaN in any of them, gravity other than
    ``gravity`` m/s² straight down (within 1 %: MuJoCo's default is 9.81), contacts or constraints disabled."""
    for field in dir(model.opt):
        value = getattr(model.opt, field, None) if not field.startswith("_") else None
        if isinstance(value, (float, np.ndarray)) and np.asarray(value).dtype.kind == "f" and not np.all(np.isfinite(value)):
            raise SceneError(f"{path.name}: MuJoCo compiled a NaN or an infinity into <option> {field}: give finite numbers")
    g = np.asarray(model.opt.gravity, dtype=float)
    if np.linalg.norm(g[:2]) > 0.01 * gravity or not abs(-g[2] - gravity) <= 0.01 * gravity:
        raise SceneError(f"{path.name}: <option gravity> is {' '.join(f'{v:g}' for v in g)}: the planner's statics assume "
                         f"0 0 -{gravity:g} (straight down, m/s^2): remove the gravity setting")
    for flag in ("mjDSBL_CONTACT", "mjDSBL_CONSTRAINT"):
        if model.opt.disableflags & int(getattr(mujoco.mjtDisableBit, flag)):
            name = flag.removeprefix("mjDSBL_").lower()
            raise SceneError(f"{path.name}: <option><flag {name}=\"disable\"/> turns off what the planner and the replay "
                             "rest on (MuJoCo's contacts): remove it")


def check_robot_numbers(numerics: dict, path: Path) -> None:
    """Refuse robot parameters (``<custom><numeric>``) that cannot be: a payload, a reach, a base step, an
    opening or a grip force of zero or less, a negative compliance range."""
    for name, value in numerics.items():
        minimum_ok = value >= 0 if name.startswith("compliance_range") else value > 0
        if not (np.isfinite(value) and minimum_ok):
            raise SceneError(f"{path.name}: robot parameter '{name}' is {value:g}: it must be "
                             f"{'>= 0' if name.startswith('compliance_range') else '> 0'} (see mjcf/mobile_xarm7.xml)")


def check_object_scale(extents: np.ndarray, tcp_reach: float, base_range: np.ndarray, path: Path) -> None:
    """Refuse an object whose bounding box (``extents``, m) spans more than the robot's workspace."""
    workspace = float(base_range[1] - base_range[0]) + 2.0 * tcp_reach
    largest = float(np.max(extents))
    if largest > workspace:
        raise SceneError(f"{path.name}: body 'object' is {largest:.3g} m across, more than the robot's whole reach "
                         f"({workspace:.2f} m: the base's slide and twice the arm's reach): check its scale (a mesh in "
                         "millimetres needs scale=\"0.001 0.001 0.001\" on its <mesh>)")


def matching_geoms(model_a: mujoco.MjModel, geoms_a, model_b: mujoco.MjModel, geoms_b) -> bool:
    """Whether ``geoms_a`` of ``model_a`` and ``geoms_b`` of ``model_b`` are the same geoms in the same order:
    the same names (unnamed ones too), types and sizes."""
    geoms_a, geoms_b = np.asarray(geoms_a, dtype=int), np.asarray(geoms_b, dtype=int)
    if geoms_a.shape != geoms_b.shape:
        return False
    for a, b in zip(geoms_a.tolist(), geoms_b.tolist()):
        if (mujoco.mj_id2name(model_a, mujoco.mjtObj.mjOBJ_GEOM, a) != mujoco.mj_id2name(model_b, mujoco.mjtObj.mjOBJ_GEOM, b)
                or model_a.geom_type[a] != model_b.geom_type[b]
                or not np.allclose(model_a.geom_size[a], model_b.geom_size[b])):
            return False
    return True
