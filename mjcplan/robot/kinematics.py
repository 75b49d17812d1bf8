"""The robot's planning-time kinematic model: what grasp filtering and motion optimisation move.

Built from the scene with :class:`mujoco.MjSpec` edits (no XML strings):

- the compliance hinges are removed, so the base is rigid (the paper keeps them at 0 while planning);
- the finger joints stay, but no task moves them: :meth:`ArmModel.set_fingers` puts them at the grasp
  width and the IK holds them there (collision checks then see the fingers where they will be);
- the object becomes a mocap body, placed at any pose to check the robot against it; the fingers and the
  palm are excluded from colliding with it (they hold it);
- actuators, sensors and keyframes are dropped.

What is left has ``nq = 10``: ``base_x``, ``joint1..7`` and the two finger slides. :meth:`ArmModel.solve_tcp` is a mink
differential-IK loop to a TCP pose; :meth:`ArmModel.robot_collisions` lists robot contacts.
"""

from __future__ import annotations

import copy
import weakref
from dataclasses import dataclass

import daqp
import mink
import mujoco
import numpy as np
import qpsolvers

from mjcplan.bodies import (
    ARM_JOINTS,
    COMPLIANCE_JOINTS,
    FINGER_JOINTS,
    OBJECT_BODY,
    body_geoms,
    environment_geoms,
    robot_bodies,
    without_textures,
)
from mjcplan.poses import compose, inverse, quat_angle, to_se3
from mjcplan.robot.limits import JointTorqueLimit
from mjcplan.scene import Scene

GRIPPER_BODIES = ("gripper_base", "left_finger", "right_finger")


@dataclass(frozen=True)
class IKResult:
    success: bool
    q: np.ndarray  # (8,) base_x, joint1..7
    position_error: float  # m
    rotation_error: float  # rad
    iterations: int


# Iterations per IK solve. Measured over the full grasp filter of the nine scenes in mjcf/scenes (2326
# solves, three seeds per pose): the solves that converged took 5 iterations (median), 1044 of 1049
# within 60; a solve past that is wandering (TCP errors of 0.1-0.9 m for dozens of steps, the full mink
# step overshooting) and lands by chance, which is what the next seed is for. At 200, the failing solves
# were 0.55 s of the unload's first plan. At 60 every scene's candidates come out in the same order, with
# the same configurations but for three whose seed changed (plank_pivot's 2nd, crate_tumble's 32nd, 36th).
IK_MAX_ITERATIONS = 60

# The compiled planning model per loaded scene (a ``Scene`` of another file or other poses is another key):
# compiling it costs about 25 ms, a copy of it 2 ms. Each ArmModel gets its own copy, so no one shares state.
_PLANNING_MODELS: "weakref.WeakKeyDictionary[Scene, mujoco.MjModel]" = weakref.WeakKeyDictionary()


def planning_model(scene: Scene) -> mujoco.MjModel:
    """A copy of the scene's planning model (see the module docstring), compiled once per ``Scene``."""
    model = _PLANNING_MODELS.get(scene)
    if model is None:
        model = _PLANNING_MODELS[scene] = _compile_planning_model(scene)
    return copy.copy(model)


def ik_velocity(configuration: mink.Configuration, tasks: list, dt: float, damping: float, limits: list) -> np.ndarray:
    """``mink.solve_ik(configuration, tasks, dt, "daqp", damping=damping, limits=limits)``, the same velocity
    bit for bit, without its check of the configuration against the joint ranges (which, with
    ``safety_break`` off as here, only logs at DEBUG) and, for the inequality-only problems every caller
    here builds, without qpsolvers' wrapper. :class:`mink.NoSolutionFound` when daqp finds none."""
    problem = mink.build_ik(configuration, tasks, dt, damping, limits)
    if problem.G is None or problem.A is not None or problem.lb is not None or problem.ub is not None:
        result = qpsolvers.solve_problem(problem, solver="daqp")
        if not result.found:
            raise mink.NoSolutionFound("daqp")
        return result.x / dt
    # Inequalities only (the limits), as every caller here has: daqp called with the arrays qpsolvers'
    # wrapper would build for them (upper h, lower -1e30, every sense 0), without its repacking of the
    # problem and its Solution: the same velocity, 49 instead of 67 µs a call (the flip's arm).
    x, _, exitflag, _ = daqp.solve(problem.P, problem.q, problem.G, problem.h, np.full(len(problem.h), -1e30),
                                   np.zeros(len(problem.h), dtype=np.intc))
    if exitflag <= 0:
        raise mink.NoSolutionFound("daqp")
    return x / dt


def _compile_planning_model(scene: Scene) -> mujoco.MjModel:
    spec = without_textures(mujoco.MjSpec.from_file(str(scene.path)))  # never rendered
    for name in COMPLIANCE_JOINTS:
        spec.delete(spec.joint(name))
    for element in list(spec.actuators) + list(spec.sensors) + list(spec.keys):
        spec.delete(element)
    obj = spec.body("object")
    for joint in list(obj.joints):
        spec.delete(joint)
    obj.mocap = True
    for body in GRIPPER_BODIES:
        spec.add_exclude(bodyname1=body, bodyname2="object")
    return spec.compile()


class ArmModel:
    """See the module docstring."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.model = planning_model(scene)
        self.data = mujoco.MjData(self.model)
        self.base_qpos = int(self.model.joint("base_x").qposadr[0])
        self.arm_qpos = np.array([self.model.joint(n).qposadr[0] for n in ARM_JOINTS])
        self.arm_dof = np.array([self.model.joint(n).dofadr[0] for n in ARM_JOINTS])
        self.finger_qpos = np.array([self.model.joint(n).qposadr[0] for n in FINGER_JOINTS])
        self.finger_opening = scene.robot.gripper_max_opening
        self.tcp_site = self.model.site("tcp").id
        self.object_mocap = int(self.model.body("object").mocapid[0])
        self.robot_bodies = robot_bodies(self.model)
        self.robot_geoms = body_geoms(self.model, self.robot_bodies)
        self.is_robot_geom = np.zeros(self.model.ngeom, dtype=bool)
        self.is_robot_geom[self.robot_geoms] = True
        self.gripper_geoms = body_geoms(self.model, [self.model.body(b).id for b in GRIPPER_BODIES])
        self.object_geoms = body_geoms(self.model, [self.model.body(OBJECT_BODY).id])
        self.environment_geoms = environment_geoms(self.model)
        self._torques = JointTorqueLimit(self.model, "tcp", self.arm_dof, scene.robot.torque_limits)
        self.configuration = mink.Configuration(self.model)
        self.q_rest = self.rest_configuration()
        self._ik_problems: dict = {}
        self._rest_gripper = None  # (q_rest bytes, inverse TCP pose, gripper geom positions, matrices) at q_rest
        self._rbound = np.where(self.model.geom_rbound > 0, self.model.geom_rbound, np.inf)
        self.static_environment = bool(np.all(self.model.body_weldid[self.model.geom_bodyid[self.environment_geoms]] == 0))
        self.environment_names = {int(g): self.model.geom(int(g)).name or f"geom{g}" for g in self.environment_geoms}
        self.joint_range = self.model.jnt_range[[self.model.joint(n).id for n in ("base_x",) + ARM_JOINTS]].copy()

    # ------------------------------------------------------------------ configurations

    def rest_configuration(self) -> np.ndarray:
        """The robot part of the scene's ``start`` keyframe, in this model's qpos layout."""
        scene = self.scene
        q = np.zeros(self.model.nq)
        q[self.base_qpos] = scene.start_qpos[scene.robot.base_qpos_adr]
        q[self.arm_qpos] = scene.start_qpos[scene.robot.arm_qpos_adr]
        q[self.finger_qpos] = self.finger_opening / 2.0
        return q

    def set_fingers(self, opening: float) -> None:
        """Fingers at ``opening`` (m between the pads) for every later IK solve and collision check."""
        self.finger_opening = float(np.clip(opening, 0.0, self.scene.robot.gripper_max_opening))
        self.q_rest[self.finger_qpos] = self.finger_opening / 2.0

    def with_fingers(self, q: np.ndarray) -> np.ndarray:
        q = np.array(q, dtype=float)
        q[self.finger_qpos] = self.finger_opening / 2.0
        return q

    def to_scene_qpos(self, q: np.ndarray, object_pose: np.ndarray | None = None, finger_opening: float | None = None) -> np.ndarray:
        """This model's configuration as a full scene qpos (hinges 0, fingers at ``finger_opening``/2)."""
        scene = self.scene
        qpos = scene.start_qpos.copy()
        qpos[scene.robot.compliance_qpos_adr] = 0.0
        qpos[scene.robot.base_qpos_adr] = q[self.base_qpos]
        qpos[scene.robot.arm_qpos_adr] = q[self.arm_qpos]
        opening = q[self.finger_qpos].mean() * 2.0 if finger_opening is None else finger_opening
        qpos[scene.robot.finger_qpos_adr] = opening / 2.0
        if object_pose is not None:
            adr = scene.object.qpos_adr
            qpos[adr : adr + 7] = object_pose
        return qpos

    def set_object(self, pose: np.ndarray) -> None:
        self.data.mocap_pos[self.object_mocap] = pose[:3]
        self.data.mocap_quat[self.object_mocap] = pose[3:7]

    def tcp_pose_error(self, q: np.ndarray, target: np.ndarray) -> tuple[float, float]:
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)
        return self.site_error(self.data, target)

    def site_error(self, data: mujoco.MjData, target: np.ndarray) -> tuple[float, float]:
        """(m, rad) from the TCP of ``data`` (this model's, kinematics done: a mink Configuration's after
        ``update``) to ``target``: :meth:`tcp_pose_error` without running the kinematics again."""
        pos = data.site_xpos[self.tcp_site]
        return float(np.linalg.norm(pos - target[:3])), quat_angle(target[3:7], _mat_to_quat(data.site_xmat[self.tcp_site]))

    # ------------------------------------------------------------------ IK

    def solve_tcp(
        self,
        target: np.ndarray,
        q_init: np.ndarray,
        max_iterations: int = IK_MAX_ITERATIONS,
        position_tolerance: float = 5e-4,
        rotation_tolerance: float = np.radians(0.3),
        dt: float = 0.1,
        posture_cost: float = 1e-3,
    ) -> IKResult:
        """Differential IK (mink, daqp) to put the TCP at ``target``; joints within range, base along x."""
        config = self.configuration
        config.update(self.with_fingers(q_init))
        frame, posture, limits = self._ik_problem(posture_cost)
        frame.set_target(to_se3(target))
        posture.set_target(self.q_rest)
        pos_err = rot_err = np.inf
        for iteration in range(1, max_iterations + 1):
            velocity = ik_velocity(config, [frame, posture], dt, 1e-4, limits)
            # config.integrate_inplace, without its kinematics: the update below redoes them anyway.
            mujoco.mj_integratePos(self.model, config.data.qpos, velocity, dt)
            config.update(self.with_fingers(config.q))  # the fingers hold the grasp width
            pos_err, rot_err = self.site_error(config.data, target)
            if pos_err < position_tolerance and rot_err < rotation_tolerance:
                return IKResult(True, config.q.copy(), pos_err, rot_err, iteration)
            if iteration > 30 and np.linalg.norm(velocity) < 1e-4:
                break  # stalled: a joint limit or the reach stops it
        return IKResult(False, config.q.copy(), pos_err, rot_err, max_iterations)

    def _ik_problem(self, posture_cost: float):
        """:meth:`solve_tcp`'s tasks and limits, built once per posture cost (they keep nothing between
        solves but the targets, which every solve sets)."""
        problem = self._ik_problems.get(posture_cost)
        if problem is None:
            frame = mink.FrameTask("tcp", "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3)
            posture = mink.PostureTask(self.model, cost=posture_cost)
            problem = self._ik_problems[posture_cost] = (frame, posture, [mink.ConfigurationLimit(self.model)])
        return problem

    # ------------------------------------------------------------------ statics

    def joint_torques(self, q: np.ndarray, hand_force: np.ndarray) -> np.ndarray:
        """Static arm torques τ(q) = g(q) + J(q)ᵀ F_h (7,), F_h the force the hand applies to the object
        (:meth:`mjcplan.robot.limits.JointTorqueLimit.torques` with no hand torque)."""
        self._torques.set_wrench(hand_force)
        return self._torques.torques(q)

    # ------------------------------------------------------------------ collisions

    def robot_collisions(self, q: np.ndarray, object_pose: np.ndarray | None = None, depth: float = 0.0) -> list[tuple[str, str]]:
        """(robot geom, other geom) pairs penetrating deeper than ``depth`` at ``q``; the object is
        included when ``object_pose`` is given (fingers and palm excluded), else moved far away."""
        self.set_object(object_pose if object_pose is not None else np.array([0, 0, -100.0, 1, 0, 0, 0]))
        self.data.qpos[:] = self.with_fingers(q)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)
        hits = []
        for i in range(self.data.ncon):
            contact = self.data.contact[i]
            if contact.dist >= -depth:
                continue
            g1, g2 = contact.geom1, contact.geom2
            if self.is_robot_geom[g1] == self.is_robot_geom[g2]:
                continue
            robot, other = (g1, g2) if self.is_robot_geom[g1] else (g2, g1)
            name = "object" if other in self.object_geoms else (self.model.geom(other).name or f"geom{other}")
            hits.append((self.model.geom(robot).name, name))
        return hits

    def gripper_collisions_at(self, tcp_pose: np.ndarray, object_pose: np.ndarray | None = None) -> list[str]:
        """Environment geoms the gripper alone would penetrate with its TCP at ``tcp_pose`` (no arm, no IK):
        a cheap first test before solving IK."""
        return sorted(name for name, distance in self.gripper_distances_at(tcp_pose, object_pose).items() if distance < 0)

    def gripper_distances_at(self, tcp_pose: np.ndarray, object_pose: np.ndarray | None = None,
                             distmax: float = 0.01) -> dict[str, float]:
        """{environment geom: the smallest signed distance (m) of any gripper geom to it} for the geoms within
        ``distmax`` of the gripper alone with its TCP at ``tcp_pose``; negative is penetration."""
        return self.gripper_distances_many(np.asarray(tcp_pose, dtype=float)[None], object_pose, distmax)[0]

    def gripper_distances_many(self, tcp_poses: np.ndarray, object_pose: np.ndarray | None = None,
                               distmax: float = 0.01) -> list[dict[str, float]]:
        """:meth:`gripper_distances_at` for each TCP pose of ``tcp_poses`` (n, 7), the fingers as they are
        set: the gripper's geoms moved rigidly from the rest pose to every TCP at once, then MuJoCo's
        distance only for the pairs whose bounding spheres come within ``distmax``."""
        from scipy.spatial.transform import Rotation

        self.set_object(object_pose if object_pose is not None else np.array([0, 0, -100.0, 1, 0, 0, 0]))
        tcp_inverse, geom_pos, geom_mat = self._gripper_at_rest()
        moves = np.array([compose(tcp, tcp_inverse) for tcp in tcp_poses]).reshape(-1, 7)
        matrices = Rotation.from_quat(moves[:, [4, 5, 6, 3]]).as_matrix()  # as rotation(move) gives each
        positions = (matrices[:, None] @ geom_pos[None, :, :, None])[..., 0] + moves[:, None, :3]  # (n, gripper, 3)
        frames = (matrices[:, None] @ geom_mat.reshape(1, -1, 3, 3)).reshape(len(moves), -1, 9)
        # A pair whose bounding spheres are more than distmax apart is farther than distmax: mj_geomDistance
        # would return distmax, which is not kept. (A plane's rbound is 0: always asked.)
        environment = self.data.geom_xpos[self.environment_geoms]
        gaps = (np.linalg.norm(positions[:, :, None] - environment[None, None], axis=3)
                - self._rbound[self.gripper_geoms][None, :, None] - self._rbound[self.environment_geoms][None, None])
        out: list[dict[str, float]] = [{} for _ in range(len(moves))]
        fromto = np.zeros(6)
        for n, g, e in zip(*np.nonzero(gaps <= distmax)):  # not the object: fingers and palm may touch what they hold
            geom, other = int(self.gripper_geoms[g]), int(self.environment_geoms[e])
            self.data.geom_xpos[geom] = positions[n, g]
            self.data.geom_xmat[geom] = frames[n, g]
            distance = mujoco.mj_geomDistance(self.model, self.data, geom, other, distmax, fromto)
            if distance < distmax:
                name = self.environment_names[other]
                out[n][name] = min(distance, out[n].get(name, np.inf))
        return out

    def _gripper_at_rest(self):
        """(inverse TCP pose, gripper geom positions (k, 3), matrices (k, 9)) at ``q_rest``, with the
        environment's geoms placed at ``q_rest``. The kinematics run once per ``q_rest`` (the fingers'
        opening changes it) when the environment is welded to the world: any kinematics of this data then
        leave its geoms where they are at ``q_rest``."""
        key = self.q_rest.tobytes()
        if self._rest_gripper is None or self._rest_gripper[0] != key or not self.static_environment:
            self.data.qpos[:] = self.q_rest
            mujoco.mj_kinematics(self.model, self.data)
            tcp_now = np.concatenate([self.data.site_xpos[self.tcp_site], _mat_to_quat(self.data.site_xmat[self.tcp_site])])
            self._rest_gripper = (key, inverse(tcp_now), self.data.geom_xpos[self.gripper_geoms].copy(),
                                  self.data.geom_xmat[self.gripper_geoms].copy())
        return self._rest_gripper[1:]


def _mat_to_quat(mat9: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mat9)
    return quat
