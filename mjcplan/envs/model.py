"""The replay's physics model: an :class:`mujoco.MjSpec` edit of the scene (supports removed, torque
limits enforced or reported, the friction grip or a weld), with the sensors the environment observes."""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from mjcplan.bodies import ARM_JOINTS, COMPLIANCE_JOINTS, FINGER_JOINTS
from mjcplan.errors import ParameterError, check_number
from mjcplan.poses import compose, inverse
from mjcplan.scene import GRAVITY, Scene

TORQUE_MODES = ("enforced", "reported")
GRASP_MODELS = ("friction", "weld")
ACTION_NAMES = ("base_x", *ARM_JOINTS, "gripper")  # the robot MJCF's actuator order
JOINT_NAMES = ("base_x", *COMPLIANCE_JOINTS, *ARM_JOINTS, *FINGER_JOINTS)  # the robot's qpos order
ARM = slice(3, 10)  # joint1..7 in JOINT_NAMES
NOSLIP_ITERATIONS = 20  # see build_physics_model
IMPRATIO = 10.0  # friction's impedance over the normal's, elliptic cones (see build_physics_model)
OBSERVATION_SHAPES = {"time": (1,), "joint_positions": (12,), "joint_velocities": (12,), "joint_torques": (7,),
                      "ft_wrench": (6,), "tcp_pose": (7,), "object_pose": (7,), "tcp_in_object": (7,),
                      "contact_forces": (2, 3), "contact_points": (2,)}


def check_grip_force(value, name: str = "grip_force") -> float | None:
    """``None`` (the gripper actuator's force range in the MJCF) or a positive, finite force per pad in N;
    the one check the replay, the environment and the CLI share."""
    return None if value is None else check_number(value, name, minimum=0, inclusive=False, what="a positive force in N")


def build_physics_model(scene: Scene, remove=(), torque_limits: str = "enforced", grasp: str = "friction",
                        grip_force: float | None = None, perturbation=None) -> mujoco.MjModel:
    """The replay's (and the environment's) model: an :class:`mujoco.MjSpec` edit of the scene.

    The compliance hinges are live (their stiffness and damping are in the MJCF); the object is a free body;
    environment bodies named in ``remove`` (``("table",)``) are deleted. The grasp is one of

    - ``"friction"`` (the default): nothing but the fingers holds the object. One force-limited servo drives
      the coupled fingers (``gripper`` in the robot MJCF) and squeezes at the grip force (30 N, the MJCF's
      ``gripper_grip_force``; ``grip_force=`` overrides it); the pads collide with the object with their own
      friction (0.6, priority 1, condim 3: up to four corner points per pad face). Contacts use elliptic
      friction cones (the planner's inscribed pyramids lie inside them) and MuJoCo's noslip solver
      (``NOSLIP_ITERATIONS``): MuJoCo's soft contacts otherwise let a static grasp creep under a steady
      tangential load (measured on the 1 kg bar of tests/envs/test_grasp_physics.py held 5 s in the air: 4.4 mm
      of creep without it, 0.13 mm with 5 iterations, 0.04 mm / 0.14 deg with 20), and friction ``IMPRATIO``
      times as stiff as the normal constraint (MuJoCo's ``option/impratio``: above 1 friction is harder than
      the normal force, which prevents slip without raising the friction coefficient; the planner assumes
      Coulomb's stick inside the cone). At MuJoCo's default of 1 the pads crept under a sustained couple:
      tests/scenes/wedge_slide.xml turned 4.1 deg in the hand and the hand reached 46.5 N; at 10, 2.9 deg
      and 18.2 N;
    - ``"weld"``: the rigid-attachment idealisation: a weld ``grasp`` between the gripper and the object
      transmits any force and torque, and the gripper does not collide with the object. The paper's
      table-removed comparison ("the robot followed the same motion") uses it. The environment sets the
      weld's relative pose when it attaches.

    ``torque_limits="enforced"`` keeps the arm motors' force ranges (they saturate, as the real robot's
    would); ``"reported"`` removes them to show the torque the motion needs. The sensors behind the
    environment's observations are added (``obs_*``); the robot's own ``hand_force``/``hand_torque`` stay.
    ``perturbation`` (a :class:`~mjcplan.envs.uncertainty.Perturbation`) then changes the compiled model as it says.
    """
    if torque_limits not in TORQUE_MODES:
        raise ParameterError(f"torque_limits must be one of {', '.join(TORQUE_MODES)}, got {torque_limits!r}")
    if grasp not in GRASP_MODELS:
        raise ParameterError(f"grasp must be one of {', '.join(GRASP_MODELS)}, got {grasp!r}")
    key = (id(scene), tuple(remove), torque_limits, grasp, None if grip_force is None else float(grip_force))
    cached = _COMPILED.get(key)
    if cached is None or cached[0] is not scene:  # an id is reused only after its scene is gone
        if len(_COMPILED) >= COMPILED_MODELS:
            _COMPILED.clear()
        cached = _COMPILED[key] = (scene, _compile(scene, *key[1:]))
    model = copy.copy(cached[1])  # MuJoCo's mj_copyModel: the same numbers, the caller's own
    if perturbation is not None:
        perturbation.apply(model)
    return model


# The compiled replay models of this process (a scene's, per removal, torque mode, grasp and grip force), each
# kept with its scene: a replay copies one (about 1 ms) instead of parsing and compiling the MJCF again (20-30
# ms a replay; a Monte Carlo worker replays one scene's model with fifty perturbations).
_COMPILED: dict = {}
COMPILED_MODELS = 8


def _compile(scene: Scene, remove: tuple, torque_limits: str, grasp: str, grip_force: float | None) -> mujoco.MjModel:
    """:func:`build_physics_model`'s model, compiled from the scene's MJCF (unperturbed)."""
    spec = mujoco.MjSpec.from_file(str(scene.path))
    environment = set(scene.environment_body_names) - {"world"}
    for name in remove:
        if name not in environment:
            raise ParameterError(f"cannot remove '{name}': the scene's environment bodies are {', '.join(sorted(environment))}")
        spec.delete(spec.body(name))
    if torque_limits == "reported":
        for joint in ARM_JOINTS:
            actuator = spec.actuator(joint)
            actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
            actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    if grasp == "friction":
        spec.option.noslip_iterations = NOSLIP_ITERATIONS
        spec.option.impratio = IMPRATIO
        force = scene.robot.gripper_grip_force if grip_force is None else float(grip_force)
        spec.actuator("gripper").forcerange = [-force, force]
    else:
        for body in ("gripper_base", "left_finger", "right_finger"):
            spec.add_exclude(bodyname1=body, bodyname2="object")
        weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name="grasp", name1="gripper_base", name2="object",
                                 objtype=mujoco.mjtObj.mjOBJ_BODY)
        weld.solref = [0.01, 1.0]
        weld.active = False  # attached by the environment when the hand closes
    _add_observation_sensors(spec)
    return spec.compile()


def _add_observation_sensors(spec: mujoco.MjSpec) -> None:
    """The sensors behind the observations, in the order of ``OBSERVATION_SHAPES`` (after the robot's F/T)."""
    sensor, obj = mujoco.mjtSensor, mujoco.mjtObj
    spec.add_sensor(name="obs_time", type=sensor.mjSENS_CLOCK)
    for kind, key in ((sensor.mjSENS_JOINTPOS, "position"), (sensor.mjSENS_JOINTVEL, "velocity")):
        for joint in JOINT_NAMES:
            spec.add_sensor(name=f"obs_{key}_{joint}", type=kind, objtype=obj.mjOBJ_JOINT, objname=joint)
    for joint in ARM_JOINTS:
        spec.add_sensor(name=f"obs_torque_{joint}", type=sensor.mjSENS_ACTUATORFRC, objtype=obj.mjOBJ_ACTUATOR, objname=joint)
    frames = (("tcp", obj.mjOBJ_SITE, "tcp", obj.mjOBJ_UNKNOWN, ""),
              ("object", obj.mjOBJ_XBODY, "object", obj.mjOBJ_UNKNOWN, ""),  # xbody: the body frame (= its free joint's qpos)
              ("tcp_in_object", obj.mjOBJ_SITE, "tcp", obj.mjOBJ_XBODY, "object"))
    for name, objtype, objname, reftype, refname in frames:
        for kind, part in ((sensor.mjSENS_FRAMEPOS, "pos"), (sensor.mjSENS_FRAMEQUAT, "quat")):
            spec.add_sensor(name=f"obs_{name}_{part}", type=kind, objtype=objtype, objname=objname, reftype=reftype, refname=refname)
    # Contact sensors, net force: [number of contact points, force (3,) of side 1 on side 2, world frame].
    found_and_force, netforce = 1 | 2, 3
    spec.add_sensor(name="obs_hand_contact", type=sensor.mjSENS_CONTACT, objtype=obj.mjOBJ_XBODY, objname="gripper_base",
                    reftype=obj.mjOBJ_BODY, refname="object", intprm=[found_and_force, netforce, 1])
    spec.add_sensor(name="obs_object_contact", type=sensor.mjSENS_CONTACT, objtype=obj.mjOBJ_BODY, objname="object",
                    intprm=[found_and_force, netforce, 1])


HINGE_SETTLE_ITERATIONS = 4


def lean_base(model: mujoco.MjModel, data: mujoco.MjData, hinge_q, hinge_v) -> None:
    """The compliance hinges of ``data`` bent as far as the robot's own weight bends them: the fixed point of
    k θ = -bias(θ), which converges in a few iterations (the robot stood there before: upright, it would sag)."""
    stiffness = model.jnt_stiffness[[model.dof_jntid[d] for d in hinge_v]]
    for _ in range(HINGE_SETTLE_ITERATIONS):
        mujoco.mj_forward(model, data)
        data.qpos[hinge_q] = -data.qfrc_bias[hinge_v] / stiffness


def set_weld(model: mujoco.MjModel, data: mujoco.MjData, eq: int) -> None:
    """Weld relpose = the object's pose in the gripper frame, as it is in ``data`` now."""
    b1, b2 = model.eq_obj1id[eq], model.eq_obj2id[eq]
    relative = compose(inverse(np.concatenate([data.xpos[b1], data.xquat[b1]])), np.concatenate([data.xpos[b2], data.xquat[b2]]))
    model.eq_data[eq, 0:3] = 0.0  # anchor at body2's origin
    model.eq_data[eq, 3:6] = relative[:3]
    model.eq_data[eq, 6:10] = relative[3:]
    model.eq_data[eq, 10] = 1.0  # torque scale


def as_slice(indices):
    """A slice where the indices are consecutive (numpy copies slices several times faster than index lists)."""
    indices = np.asarray(indices)
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices



class HandSensor:
    """The hand's wrench on the object from the flange F/T sensor (the observations ``ft_wrench`` and
    ``tcp_pose``), for the replay's measurements and the controller's release alike.

    The sensor reads the force the flange exerts on the gripper subtree (at rest, holding nothing, +m_g g
    upwards). Quasi-statically the gripper is in balance between that, its weight at its centre of mass c_g
    and the object's reaction, so the hand's wrench on the object about the TCP p_t is F_h = F_s − m_g g ẑ
    and τ_h = τ_s + (p_s − p_t) × F_s + (c_g − p_t) × (−m_g g ẑ). The sensor frame and c_g are fixed in the
    TCP frame: the sites sit on one body and the fingers open symmetrically."""

    def __init__(self, model: mujoco.MjModel, robot):
        gripper = model.body("gripper_base").id
        if not (model.site_bodyid[robot.ft_site] == model.site_bodyid[robot.tcp_site] == gripper):
            raise ParameterError("the F/T site and the TCP must both be on the robot's gripper_base body")
        self.gripper_mass = float(model.body_subtreemass[gripper])
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        tcp_rot = data.site_xmat[robot.tcp_site].reshape(3, 3)
        tcp_pos = data.site_xpos[robot.tcp_site]
        self.ft_rot_in_tcp = tcp_rot.T @ data.site_xmat[robot.ft_site].reshape(3, 3)
        self.ft_pos_in_tcp = tcp_rot.T @ (data.site_xpos[robot.ft_site] - tcp_pos)
        self.com_in_tcp = tcp_rot.T @ (data.subtree_com[gripper] - tcp_pos)
        self.weight = np.array([0.0, 0.0, -self.gripper_mass * GRAVITY])
        self._rotation = np.empty((3, 3))

    def wrenches(self, tcp_quats: np.ndarray, ft_wrenches: np.ndarray):
        """From the TCP's quaternions (N, 4) and the F/T readings (N, 6): (sensor force, sensor torque in the
        world frame, hand force on the object, hand torque about the TCP, the grasp wrench at the TCP in the
        gripper frame (N, 6)), N rows each."""
        tcp_rot, sensor_force, sensor_torque, hand_force, hand_torque = self._world(tcp_quats, ft_wrenches)
        in_gripper = tcp_rot.transpose(0, 2, 1) @ np.stack([hand_force, hand_torque], axis=2)  # (N, 3, 2)
        grasp_wrench = in_gripper.transpose(0, 2, 1).reshape(-1, 6)
        return sensor_force, sensor_torque, hand_force, hand_torque, grasp_wrench

    def hand_force(self, tcp_quat: np.ndarray, ft_wrench: np.ndarray) -> np.ndarray:
        """(3,) the hand force on the object of one reading: :meth:`wrenches`' numbers, without the rest."""
        return self._one(tcp_quat, ft_wrench)[1]

    def hand_force_torque(self, tcp_quat: np.ndarray, ft_wrench: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(3,), (3,) the hand force on the object and its torque about the TCP (world frame) of one reading:
        :meth:`wrenches`' numbers, without the grasp wrench."""
        rotation, force, sensor_force, sensor_torque = self._one(tcp_quat, ft_wrench)
        lever, com = (rotation @ self.ft_pos_in_tcp).tolist(), (rotation @ self.com_in_tcp).tolist()
        f, w = sensor_force.tolist(), self.weight.tolist()
        torque = sensor_torque + np.array(_cross(lever, f)) + np.array(_cross(com, w))
        return force, torque

    def _one(self, tcp_quat: np.ndarray, ft_wrench: np.ndarray):
        """One reading's (TCP rotation (3, 3), hand force, sensor force, sensor torque): the operations of
        :meth:`_world` on one row (the per-step controller's: a third of the batched call's time)."""
        rotation = self._rotation
        mujoco.mju_quat2Mat(rotation.reshape(9), tcp_quat)
        sensor = (rotation @ self.ft_rot_in_tcp) @ ft_wrench.reshape(2, 3).T  # (3, 2)
        return rotation, sensor[:, 0] + self.weight, sensor[:, 0], sensor[:, 1]

    def _world(self, tcp_quats: np.ndarray, ft_wrenches: np.ndarray):
        """(the TCP's rotations (N, 3, 3), sensor force, sensor torque, hand force, hand torque), world frame,
        N rows each: one computation for all of the above."""
        tcp_rot = np.empty((len(tcp_quats), 9))
        for row, quat in zip(tcp_rot, tcp_quats):
            mujoco.mju_quat2Mat(row, quat)
        tcp_rot = tcp_rot.reshape(-1, 3, 3)
        sensor = (tcp_rot @ self.ft_rot_in_tcp) @ ft_wrenches.reshape(-1, 2, 3).transpose(0, 2, 1)  # (N, 3, 2)
        sensor_force, sensor_torque = sensor[:, :, 0], sensor[:, :, 1]
        hand_force = sensor_force + self.weight
        hand_torque = (sensor_torque + _cross_rows(tcp_rot @ self.ft_pos_in_tcp, sensor_force)
                       + _cross_rows(tcp_rot @ self.com_in_tcp, self.weight))
        return tcp_rot, sensor_force, sensor_torque, hand_force, hand_torque


def _cross(a: list, b: list) -> list:
    """a × b of two 3-lists, in floats: :func:`_cross_rows`' operations on one row."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b row by row, (N, 3) with (N, 3) or (3,) (numpy's cross costs some 20 µs a call, ten times this)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=1)
