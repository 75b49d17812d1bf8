"""How a trial's episode starts when the world is not the one the plan assumed (docs/design.md §12).

:func:`perturbed_start`: the object displaced as the :class:`~mjcplan.envs.uncertainty.Perturbation` says,
settled on its support (the robot out of its way), and, for the tolerant execution (``retarget=True``), the
plan re-targeted to the object's pose as observed once before the grasp (the true pose plus the perception
error):

- **the path**: at step i the object's centre of mass is shifted by ``s_i d`` and the object turned by
  ``s_i`` of the rotation ``R`` about it, where ``d``, ``R`` take the planned start to the observed one and
  ``s_i`` falls from 1 at the start to 0 at the goal in proportion to the path's geometric length (the
  largest displacement of the object's hull points, step by step): the hand takes hold where the object is
  and brings it to the planned goal, correcting the offset along the whole motion rather than at once;
- **the robot motion**: the paper's eq. 3 (:func:`~mjcplan.robot.motion.optimise_robot_motion`) solved again
  for the re-targeted hand poses with the planned hand wrench, from the planned start configuration;
- **the hand**: starts at the re-targeted pre-grasp (the free approach is not part of a replay).

Without re-targeting the robot starts where the plan says, whatever the object did. Either way the fingers
start ``FINGER_CLEARANCE`` off the planned width; where the pads would cut the displaced object, they start
as wide as the gripper opens.
"""

from __future__ import annotations

import dataclasses
import weakref
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from mjcplan.bodies import OBJECT_BODY
from mjcplan.envs.model import lean_base
from mjcplan.envs.schedule import FINGER_CLEARANCE
from mjcplan.envs.uncertainty import PAD_GEOMS, Perturbation
from mjcplan.grasping.grasps import GraspCandidate, PoseCheck
from mjcplan.poses import make_pose, rotation
from mjcplan.robot.kinematics import ArmModel
from mjcplan.scene import Scene

SETTLE_TIME = 1.5  # s at most that a displaced object is left to come to rest before the episode
SETTLE_MIN_TIME = 0.1  # s at least
SETTLE_SPEED = 2e-3  # m/s (and 10x that in rad/s): at rest
_ARMS: "weakref.WeakKeyDictionary[Scene, ArmModel]" = weakref.WeakKeyDictionary()  # one IK model per loaded scene


@dataclass
class PerturbedStart:
    plan: object  # the plan the policy follows (re-targeted, or the original)
    initial_qpos: np.ndarray  # the episode's first state
    settled_pose: np.ndarray  # (7,) where the displaced object came to rest
    observed_pose: np.ndarray | None  # (7,) the observation the re-targeting used
    retargeted: bool
    note: str  # why re-targeting was not used, "" when it was (or not asked for)
    fingers_opened: bool

    def to_dict(self, scene: Scene) -> dict:
        start = scene.start_pose
        return {"retargeted": self.retargeted, "note": self.note, "fingers_opened": self.fingers_opened,
                "settled_offset_mm": round(1000 * float(np.linalg.norm(self.settled_pose[:2] - start[:2])), 2)}


def com_position(scene: Scene, pose: np.ndarray) -> np.ndarray:
    return pose[:3] + rotation(pose).apply(scene.object.com)


def move_about_com(scene: Scene, pose: np.ndarray, shift: np.ndarray, turn: Rotation) -> np.ndarray:
    """``pose`` with its centre of mass shifted by ``shift`` and the object turned by ``turn`` about it."""
    com = com_position(scene, pose) + shift
    turned = turn * rotation(pose)
    return make_pose(com - turned.apply(scene.object.com), turned)


def displace(scene: Scene, pose: np.ndarray, dx: float, dy: float, dyaw: float) -> np.ndarray:
    """``pose`` moved by (dx, dy) in the world and turned by ``dyaw`` about the vertical through its CoM."""
    return move_about_com(scene, pose, np.array([dx, dy, 0.0]), Rotation.from_rotvec([0.0, 0.0, dyaw]))


def _hull_points(scene: Scene) -> np.ndarray:
    mesh = scene.object.mesh
    try:
        return np.asarray(mesh.convex_hull.vertices)
    except Exception:  # a degenerate mesh: its bounding box's corners bound it
        low, high = mesh.bounds
        return np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1]) for z in (low[2], high[2])])


def path_fractions(scene: Scene, path: np.ndarray) -> np.ndarray:
    """Per step, the share of the path's geometric length still ahead: 1 at the start, 0 at the goal."""
    points = _hull_points(scene)
    world = np.stack([rotation(p).apply(points) + p[:3] for p in path])
    steps = np.max(np.linalg.norm(np.diff(world, axis=0), axis=2), axis=1)
    total = float(np.sum(steps))
    if len(path) < 2 or total <= 0:
        return np.zeros(len(path))
    fractions = np.clip(1.0 - np.concatenate([[0.0], np.cumsum(steps)]) / total, 0.0, 1.0)
    fractions[-1] = 0.0
    return fractions


def retarget_path(scene: Scene, path: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """The path re-targeted to an object observed at ``observed`` (see the module docstring)."""
    shift = com_position(scene, observed) - com_position(scene, path[0])
    turn = (rotation(observed) * rotation(path[0]).inv()).as_rotvec()
    return np.stack([move_about_com(scene, pose, s * shift, Rotation.from_rotvec(s * turn))
                     for pose, s in zip(path, path_fractions(scene, path))])


def retarget_plan(scene: Scene, plan, observed: np.ndarray):
    """(the plan re-targeted to ``observed``, "") or (None, why not)."""
    from mjcplan.robot.motion import optimise_robot_motion

    trajectory = plan.robot_trajectory
    path = retarget_path(scene, np.asarray(plan.object_path, dtype=float), observed)
    arm = _ARMS.get(scene) or _ARMS.setdefault(scene, ArmModel(scene))
    arm.set_fingers(plan.grasp.width)
    ik = arm.solve_tcp(plan.grasp.tcp_pose(path[0]), np.asarray(trajectory.arm_q[0], dtype=float))
    if not ik.success:
        return None, f"no IK at the observed start ({ik.position_error * 1000:.1f} mm off): the plan as made"
    start = PoseCheck("feasible", "", q=ik.q)
    candidate = GraspCandidate(plan.grasp, start, start, float("nan"), float("nan"), float("nan"))
    motion = optimise_robot_motion(scene, candidate, path, trajectory.hand_forces, trajectory.hand_torques,
                                   torque_limit=trajectory.torque_limited)
    if not motion.success:
        return None, f"re-targeted robot motion failed ({motion.reason}): the plan as made"
    return dataclasses.replace(plan, object_path=path, robot_trajectory=motion), ""


def settle(model: mujoco.MjModel, qpos: np.ndarray, scene: Scene) -> np.ndarray:
    """``qpos`` with the object as it comes to rest from where it is, the robot held still where the episode
    starts it (the base leaning under its own weight): where the hand's palm or a pad touches the displaced
    object, the object is pushed clear here, before the episode, not by an impulse in its first step."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    robot = scene.robot
    lean_base(model, data, robot.compliance_qpos_adr, robot.compliance_dof_adr)
    held = data.qpos.copy()
    adr, dof = scene.object.qpos_adr, scene.object.dof_adr
    keep = np.ones(model.nq, dtype=bool)
    keep[adr : adr + 7] = False
    still = np.ones(model.nv, dtype=bool)
    still[dof : dof + 6] = False
    for step in range(int(SETTLE_TIME / model.opt.timestep)):
        mujoco.mj_step(model, data)
        data.qpos[keep], data.qvel[still] = held[keep], 0.0
        speed, spin = np.linalg.norm(data.qvel[dof : dof + 3]), np.linalg.norm(data.qvel[dof + 3 : dof + 6])
        if step * model.opt.timestep >= SETTLE_MIN_TIME and speed < SETTLE_SPEED and spin < 10 * SETTLE_SPEED:
            break
    settled = qpos.copy()
    settled[adr : adr + 7] = data.qpos[adr : adr + 7]
    settled[adr + 3 : adr + 7] /= np.linalg.norm(settled[adr + 3 : adr + 7])
    return settled


def clear_fingers(model: mujoco.MjModel, qpos: np.ndarray, scene: Scene) -> tuple[np.ndarray, bool]:
    """``qpos`` with the fingers as wide as the gripper opens where its pads would cut the object."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    pads = {model.geom(name).id for name in PAD_GEOMS}
    body = model.body(OBJECT_BODY).id
    for contact in data.contact[: data.ncon]:
        pair = {int(contact.geom1), int(contact.geom2)}
        if pair & pads and any(model.geom_bodyid[g] == body for g in pair) and contact.dist < FINGER_CLEARANCE / 2:
            opened = qpos.copy()
            opened[scene.robot.finger_qpos_adr] = scene.robot.gripper_max_opening / 2.0
            return opened, True
    return qpos, False


def perturbed_start(scene: Scene, model: mujoco.MjModel, plan, initial_qpos: np.ndarray, perturbation: Perturbation,
                    retarget: bool = True) -> PerturbedStart:
    """See the module docstring. ``model`` is the episode's (perturbed) physics model; ``initial_qpos`` the
    plan's nominal first state (``PlanPolicy.initial_qpos``)."""
    adr = scene.object.qpos_adr
    qpos = np.array(initial_qpos, dtype=float)
    true = displace(scene, scene.start_pose, perturbation.dx, perturbation.dy, perturbation.dyaw)
    qpos[adr : adr + 7] = true
    observed, note, followed = None, "", plan
    if retarget:
        observed = displace(scene, true, perturbation.perceived_dx, perturbation.perceived_dy, perturbation.perceived_dyaw)
        retargeted, note = retarget_plan(scene, plan, observed)
        if retargeted is not None:
            followed = retargeted
            robot = np.ones(model.nq, dtype=bool)
            robot[adr : adr + 7] = False
            robot[scene.robot.finger_qpos_adr] = False
            qpos[robot] = retargeted.robot_trajectory.qpos[0][robot]
    fingers = scene.robot.finger_qpos_adr
    planned = qpos[fingers].copy()
    qpos[fingers] = scene.robot.gripper_max_opening / 2.0
    qpos = settle(model, qpos, scene)
    qpos[fingers] = planned
    qpos, opened = clear_fingers(model, qpos, scene)
    return PerturbedStart(followed, qpos, qpos[adr : adr + 7].copy(), observed, followed is not plan, note, opened)
