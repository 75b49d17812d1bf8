"""Load a task: one MJCF scene file -> :class:`Scene` (the paper's "user-defined input" box of Fig. 2).

A scene (docs/design.md §2) ``<include>``s the robot ``mjcf/mobile_xarm7.xml`` and adds its environment and the
object to move. The loader recognises, by name:

- the object: body ``object`` with a free joint; its mass, centre of mass and inertia come from the MJCF,
  its geoms (boxes or meshes) are the object model, also returned as one ``trimesh.Trimesh``;
- the environment: every geom that belongs neither to the robot nor to the object, by id (named or not), on
  bodies that are fixed: another body with a joint (or a mocap body) is refused, the planner assumes one
  free body (:mod:`mjcplan.modelcheck`, which also refuses degrees, NaN and an object larger than the
  robot's workspace, such as a mesh in millimetres);
- keyframes ``start`` and ``goal``: the object's start and goal poses, and the robot's initial configuration
  (from ``start``; the robot part of ``goal`` is ignored, with a warning when it differs from ``start``'s);
  each must give every qpos number (MuJoCo would pad a short one with the model's defaults, which silently
  puts the object back at its body pose), all finite, no zero quaternion (MuJoCo would make it the
  identity), every limited joint within its range;
- the robot: joints ``base_x``, ``compliance_x``, ``compliance_y``, ``joint1``..``joint7``, sites ``tcp`` and
  ``ft_sensor``, the arm actuators' force ranges (= joint torque limits) and ``<custom><numeric>`` parameters;
  the finger pads, box geoms ``left_pad`` and ``right_pad``: their size in the TCP frame and their sliding
  friction are the grasp model's numbers (:class:`~mjcplan.contact.grasp_wrench.GraspWrenchModel`);
- optionally, the goal's tolerance and symmetry: ``<custom><numeric>`` entries ``goal_position_tolerance``,
  ``goal_rotation_tolerance``, ``goal_symmetry_axis`` (:mod:`mjcplan.goals`), :attr:`Scene.goal_tolerance`.

Anything missing raises :class:`~mjcplan.errors.SceneError` with one line that says what and how to fix it.

:attr:`Scene.fingerprint` is a digest of the compiled model (bodies, joints, geoms, meshes, actuators,
keyframes, parameters; not colours, not file paths): a plan file records it, and a replay refuses a
plan made for another scene, or for this scene before an edit.
"""

from __future__ import annotations

import functools
import logging
import os
import re
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import trimesh

from mjcplan.bodies import (
    ARM_JOINTS,
    COMPLIANCE_JOINTS,
    FINGER_JOINTS,
    OBJECT_BODY,
    PAD_GEOMS,
    body_geoms,
    environment_geoms,
    geom_mesh,
    model_fingerprint,
    mujoco_warnings,
    robot_bodies,
    robot_root,
)
from mjcplan.errors import ParameterError, SceneError, short
from mjcplan.goals import GoalTolerance, read_goal_tolerance
from mjcplan.keyframes import check_keyframes, log_warnings, warn_goal_robot, written_spec
from mjcplan.modelcheck import (
    check_angle_values,
    check_angles,
    check_finite,
    check_object_scale,
    check_one_free_body,
    check_options,
    check_robot_numbers,
)
from mjcplan.poses import as_pose
from mjcplan.tasks import scene_path

ROBOT_NUMERICS = (
    "payload",
    "compliance_range_x",
    "compliance_range_y",
    "base_step",
    "tcp_reach",
    "gripper_max_opening",
    "gripper_grip_force",
)
GRAVITY = 9.80665
logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class RobotInfo:
    """Indices and parameters of the mobile xArm7 inside a scene model."""

    arm_qpos_adr: np.ndarray  # (7,) qpos addresses of joint1..7
    arm_dof_adr: np.ndarray  # (7,) dof addresses of joint1..7
    base_qpos_adr: int
    base_dof_adr: int
    compliance_qpos_adr: np.ndarray  # (2,)
    compliance_dof_adr: np.ndarray  # (2,)
    finger_qpos_adr: np.ndarray  # (2,) half-openings
    tcp_site: int
    ft_site: int
    torque_limits: np.ndarray  # (7,) N m, from the arm actuators' force ranges
    payload: float  # kg
    compliance_range: np.ndarray  # (2,) rad, about the base's x and y
    base_step: float  # m, largest base_x change per path step
    tcp_reach: float  # m, TCP distance from the shoulder at full stretch
    gripper_max_opening: float  # m
    gripper_grip_force: float  # N, what each finger pushes with
    pad_half_size: np.ndarray  # (2,) m, half-extents of a pad's face along the TCP's x and z
    pad_centre: np.ndarray  # (2,) m, the pad face's centre along the TCP's x and z
    pad_friction: float  # sliding friction of the pads (the lower of the two geoms' friction[0])
    base_range: np.ndarray  # (2,) m, base_x joint range
    shoulder_offset: np.ndarray  # (3,) shoulder (J2 axis point) relative to the base_x carrier, m
    body_ids: frozenset
    geom_ids: np.ndarray
    finger_geom_ids: np.ndarray

    @property
    def max_hand_force(self) -> float:
        """The payload as a force, N."""
        return self.payload * GRAVITY


@dataclass(frozen=True, eq=False)
class ObjectInfo:
    """The object to move: body ``object`` of the scene."""

    body_id: int
    geom_ids: np.ndarray
    qpos_adr: int
    dof_adr: int
    mass: float  # kg
    com: np.ndarray  # (3,) centre of mass in the object frame
    inertia: np.ndarray  # (3,) principal moments, kg m^2
    mesh: trimesh.Trimesh  # union of the object's geoms, object frame

    @property
    def weight(self) -> float:
        return self.mass * GRAVITY


@dataclass(frozen=True, eq=False)
class Scene:
    """A loaded task. ``model`` is the scene compiled as written (robot, environment, object)."""

    path: Path
    name: str
    model: mujoco.MjModel
    robot: RobotInfo
    object: ObjectInfo
    environment_geom_ids: np.ndarray
    start_pose: np.ndarray  # (7,) object pose at keyframe "start"
    goal_pose: np.ndarray  # (7,) object pose at keyframe "goal"
    start_qpos: np.ndarray  # (nq,) the whole "start" keyframe (robot initial configuration)
    goal_tolerance: GoalTolerance = GoalTolerance()  # the scene's <custom> goal entries (mjcplan.goals)

    def geom_name(self, geom_id: int) -> str:
        return mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, geom_id) or f"geom{geom_id}"

    def body_of_geom(self, geom_id: int) -> str:
        """The name of the body ``geom_id`` belongs to: ``world``, the body's name, or ``body<id>`` when unnamed."""
        body = int(self.model.geom_bodyid[geom_id])
        return "world" if body == 0 else mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}"

    @property
    def environment_body_names(self) -> tuple[str, ...]:
        names = {self.body_of_geom(g) for g in self.environment_geom_ids}
        return tuple(sorted(names))

    @property
    def removable_bodies(self) -> tuple[str, ...]:
        """The environment bodies a replay may remove (``remove=``): every named one but ``world``."""
        bodies = {int(self.model.geom_bodyid[g]) for g in self.environment_geom_ids} - {0}
        return tuple(sorted(filter(None, (mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, b) for b in bodies))))

    @functools.cached_property
    def fingerprint(self) -> str:
        """A digest of the compiled model (see the module docstring)."""
        return model_fingerprint(self.model)




def _compile(path: Path) -> tuple[mujoco.MjModel, list[str]]:
    """The compiled model and MuJoCo's warnings while compiling it (shown once the keyframes are checked:
    a NaN there has a clearer error of its own)."""
    try:
        with mujoco_warnings() as warnings:
            return mujoco.MjModel.from_xml_path(str(path)), warnings
    except ValueError as err:
        text = str(err)
        # MuJoCo's first line names the error; for an XML parse error the second says which (the mismatched element).
        lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
        first = lines[0] if lines else text
        if len(lines) > 1 and "XML parse error" in first:
            first = f"{first} {lines[1]}"[:240]
        if "invalid qpos size" in text:
            first += " (a keyframe's qpos lists every joint's coordinates: does body 'object' have its <freejoint/>?)"
        line = re.search(r"[Ll]ine(?: number)?[= ](\d+)", text)
        where = f" (line {line.group(1)})" if line else ""
        if "mass and inertia of moving bodies" in text or "mass, inertia or density are negative" in text:
            raise SceneError(
                f"{path}: a moving body has a non-positive mass{where}: give body 'object' geoms a positive "
                "mass or density"
            ) from None
        raise SceneError(f"{path} is not valid MJCF{where}: {first}") from None


def _joint(model: mujoco.MjModel, path: Path, name: str) -> int:
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0:
        raise SceneError(f"{path}: robot joint '{name}' is missing: <include> mjcf/mobile_xarm7.xml in the scene")
    return jid


def _robot(model: mujoco.MjModel, path: Path) -> RobotInfo:
    base = _joint(model, path, "base_x")
    arm = [_joint(model, path, n) for n in ARM_JOINTS]
    comp = [_joint(model, path, n) for n in COMPLIANCE_JOINTS]
    fingers = [_joint(model, path, n) for n in FINGER_JOINTS]
    sites = {}
    for name in ("tcp", "ft_sensor"):
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise SceneError(f"{path}: robot site '{name}' is missing: <include> mjcf/mobile_xarm7.xml")
        sites[name] = sid
    numerics = {}
    for name in ROBOT_NUMERICS:
        nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
        if nid < 0:
            raise SceneError(f"{path}: robot parameter <numeric name='{name}'> is missing from <custom>")
        numerics[name] = float(model.numeric_data[model.numeric_adr[nid]])
    check_robot_numbers(numerics, path)
    limits = np.zeros(7)
    for i, jid in enumerate(arm):
        act = [a for a in range(model.nu) if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and model.actuator_trnid[a, 0] == jid]
        if not act:
            raise SceneError(f"{path}: arm joint '{ARM_JOINTS[i]}' has no actuator: its force range is the torque limit")
        limits[i] = float(np.max(np.abs(model.actuator_forcerange[act[0]])))
    root = robot_root(model)
    bodies = robot_bodies(model)
    geoms = body_geoms(model, bodies)
    finger_bodies = {int(model.jnt_bodyid[j]) for j in fingers}
    finger_geoms = np.array([g for g in geoms if model.geom_bodyid[g] in finger_bodies], dtype=int)
    # The shoulder (a point on the J2 axis) relative to the base_x carrier, with the hinges at zero.
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    mujoco.mj_kinematics(model, data)
    link2 = int(model.jnt_bodyid[arm[1]])
    shoulder = data.xpos[link2] - data.xpos[root]
    pad_half_size, pad_centre, pad_friction = _pads(model, data, path, sites["tcp"], fingers)
    return RobotInfo(
        arm_qpos_adr=np.array([model.jnt_qposadr[j] for j in arm]),
        arm_dof_adr=np.array([model.jnt_dofadr[j] for j in arm]),
        base_qpos_adr=int(model.jnt_qposadr[base]),
        base_dof_adr=int(model.jnt_dofadr[base]),
        compliance_qpos_adr=np.array([model.jnt_qposadr[j] for j in comp]),
        compliance_dof_adr=np.array([model.jnt_dofadr[j] for j in comp]),
        finger_qpos_adr=np.array([model.jnt_qposadr[j] for j in fingers]),
        tcp_site=sites["tcp"],
        ft_site=sites["ft_sensor"],
        torque_limits=limits,
        payload=numerics["payload"],
        compliance_range=np.array([numerics["compliance_range_x"], numerics["compliance_range_y"]]),
        base_step=numerics["base_step"],
        tcp_reach=numerics["tcp_reach"],
        gripper_max_opening=numerics["gripper_max_opening"],
        gripper_grip_force=numerics["gripper_grip_force"],
        pad_half_size=pad_half_size,
        pad_centre=pad_centre,
        pad_friction=pad_friction,
        base_range=model.jnt_range[base].copy(),
        shoulder_offset=shoulder.copy(),
        body_ids=frozenset(bodies),
        geom_ids=geoms,
        finger_geom_ids=finger_geoms,
    )


def _pads(model: mujoco.MjModel, data: mujoco.MjData, path: Path, tcp_site: int, fingers: list) -> tuple:
    """The pads' face in the TCP frame, from ``data`` at qpos0 (fingers at zero opening).

    Each finger slides along the TCP's ±y by its joint value q; a pad's inner face must then lie at
    y = ±q (at qpos0, y = 0), its face spanning the TCP's x and z: the grasp model puts the faces at
    y = ±w/2 for a grasp of width w, so anything else is refused rather than modelled wrongly."""
    tcp_rot = data.site_xmat[tcp_site].reshape(3, 3)
    extents, centres, friction = [], [], []
    for name, finger, side in zip(PAD_GEOMS, fingers, (1.0, -1.0)):
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if gid < 0 or model.geom_type[gid] != mujoco.mjtGeom.mjGEOM_BOX:
            raise SceneError(f"{path}: the finger pad '{name}' (a box geom) is missing: <include> mjcf/mobile_xarm7.xml")
        relative = tcp_rot.T @ data.geom_xmat[gid].reshape(3, 3)
        extent = np.abs(relative) @ model.geom_size[gid]  # half-extents along the TCP's axes
        centre = tcp_rot.T @ (data.geom_xpos[gid] - data.site_xpos[tcp_site])
        inner_face = centre[1] - side * extent[1]
        axis = tcp_rot.T @ data.xmat[model.jnt_bodyid[finger]].reshape(3, 3) @ model.jnt_axis[finger]
        if abs(inner_face) > 1e-6 or not np.allclose(axis, [0.0, side, 0.0], atol=1e-6):
            raise SceneError(f"{path}: pad '{name}' must open along the TCP's {'+' if side > 0 else '-'}y with its inner "
                             f"face at y = 0 when closed (found y = {inner_face * 1000:.1f} mm)")
        extents.append(extent[[0, 2]])
        centres.append(centre[[0, 2]])
        friction.append(float(model.geom_friction[gid, 0]))
    if not np.allclose(extents[0], extents[1]) or not np.allclose(centres[0], centres[1]):
        raise SceneError(f"{path}: pads 'left_pad' and 'right_pad' must face each other with the same size")
    return extents[0], centres[0], min(friction)


def _object(model: mujoco.MjModel, path: Path) -> ObjectInfo:
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
    if body < 0:
        raise SceneError(f"{path} has no body named 'object': name the body of the object to move 'object'")
    joints = [j for j in range(model.njnt) if model.jnt_bodyid[j] == body]
    if len(joints) != 1 or model.jnt_type[joints[0]] != mujoco.mjtJoint.mjJNT_FREE:
        raise SceneError(f"{path}: body 'object' needs exactly one free joint: add <freejoint/> to it")
    if any(model.body_parentid[b] == body for b in range(model.nbody)):
        raise SceneError(f"{path}: body 'object' has child bodies: put all of the object's geoms in that one body")
    geoms = body_geoms(model, [body])
    if geoms.size == 0:
        raise SceneError(f"{path}: body 'object' has no geoms: its geoms are the object model")
    mass = float(model.body_mass[body])
    if not mass > 0:
        raise SceneError(f"{path}: body 'object' has mass {mass}: give its geoms a positive mass or density")
    mesh = trimesh.util.concatenate([geom_mesh(model, g) for g in geoms])
    # body_ipos is the CoM in the body frame; the free joint's frame is the body frame.
    return ObjectInfo(
        body_id=body,
        geom_ids=geoms,
        qpos_adr=int(model.jnt_qposadr[joints[0]]),
        dof_adr=int(model.jnt_dofadr[joints[0]]),
        mass=mass,
        com=model.body_ipos[body].copy(),
        inertia=model.body_inertia[body].copy(),
        mesh=mesh,
    )


def load_scene(path) -> Scene:
    """Load and check a scene file, or a built-in task by name (``"tatami_flip"``, see :mod:`mjcplan.tasks`);
    see the module docstring for what a scene must contain."""
    if not isinstance(path, (str, Path)):
        raise SceneError(f"a scene is a built-in task name or an MJCF file path, not {type(path).__name__} {short(path)}")
    if "\0" in str(path):
        raise SceneError(f"scene {short(str(path))} has a NUL character: pass an MJCF file or a built-in task name")
    if os.path.isdir(path):
        raise SceneError(f"scene '{path}' is a folder: pass an MJCF file or a built-in task name")
    path = scene_path(path)
    model, warnings = _compile(path)
    spec = written_spec(path)
    check_angles(spec, path)  # first: degrees read as radians break the checks below in misleading ways
    check_angle_values(spec, model, path)
    obj = _object(model, path)
    robot = _robot(model, path)
    if robot.body_ids & {obj.body_id}:
        raise SceneError(f"{path}: body 'object' is inside the robot's tree: make it a child of <worldbody>")
    check_one_free_body(model, path)
    keys = check_keyframes(model, path, spec=spec)
    check_finite(model, path)
    check_options(model, path, GRAVITY)
    check_object_scale(obj.mesh.extents, robot.tcp_reach, robot.base_range, path)
    log_warnings(path, warnings)  # only for a scene that loads: a refused one has its own line
    robot_adr = np.concatenate([[robot.base_qpos_adr], robot.compliance_qpos_adr, robot.arm_qpos_adr, robot.finger_qpos_adr])
    warn_goal_robot(model, robot_adr, keys, path)
    poses = {
        name: as_pose(qpos[obj.qpos_adr : obj.qpos_adr + 7], name=f"{path.name}: keyframe '{name}' object pose")
        for name, qpos in keys.items()
    }
    env = environment_geoms(model)
    if env.size == 0:
        raise SceneError(f"{path} has no environment geoms: the object needs something to rest on")
    return Scene(
        path=path,
        name=path.stem,
        model=model,
        robot=robot,
        object=obj,
        environment_geom_ids=env,
        start_pose=poses["start"],
        goal_pose=poses["goal"],
        start_qpos=keys["start"],
        goal_tolerance=read_goal_tolerance(model, path),
    )


def require_scene(scene, where: str) -> Scene:
    """``scene`` if it is a :class:`Scene`, else a one-line :class:`ParameterError` for the API function ``where``."""
    if not isinstance(scene, Scene):
        raise ParameterError(f"{where} takes a Scene, not {type(scene).__name__} {str(scene)[:60]!r}: load it with "
                             "mjcplan.load_scene(name_or_path) first")
    return scene


@functools.lru_cache(maxsize=None)
def shared_scene(name_or_path: str) -> Scene:
    """The scene loaded once per process and kept: benchmark trials and cluster workers reuse it, and with
    it the grasp candidates the planner caches per scene. Treat it as read-only."""
    return load_scene(name_or_path)
