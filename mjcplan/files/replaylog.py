"""MCAP logs of a replay (docs/design.md §10): JSON messages, every channel with a complete JSON schema. The
``foxglove.*`` channels carry Foxglove's official schemas (:mod:`mjcplan.files.foxglove_schemas`, verbatim), so
Foxglove's panels show them without set-up.

| topic | schema | content |
|---|---|---|
| ``/joint_states`` | ``foxglove.JointStates`` | name, position, velocity, effort of every robot joint |
| ``/joint_torques`` | ``mjcplan.JointTorques`` | arm actuator torques, their limits, their ratios |
| ``/hand_wrench`` | ``mjcplan.HandWrench`` | flange F/T sensor (world frame), the hand force on the object, the planner's prediction |
| ``/object_pose`` | ``mjcplan.ObjectPose`` | replay phase, object pose, the planned pose, the tracking error |
| ``/contacts`` | ``mjcplan.Contacts`` | every environment-object contact: point, normal, force on the object |
| ``/tf`` | ``foxglove.FrameTransforms`` | every body (MJCF names) from its parent body, ``world`` the root; ``tcp`` from ``gripper_base`` |
| ``/scene`` | ``foxglove.SceneUpdate`` | every collision geom, frame-locked to its body; support forces at the contacts and the hand force at the TCP as arrows (a fifth of the rate) |

**3D scene.** Geometry is static in its body's frame, so each body with collision geoms is one entity
whose ``frame_id`` is the body's name and which follows ``/tf``; every ``/scene`` message carries all of
them again (a seek shows the whole scene at the next message) plus the two arrow entities. Boxes are
cubes, spheres and ellipsoids spheres, cylinders cylinders, capsules a cylinder and two spheres, meshes
triangle lists, planes a thin square; height fields and SDFs are not drawn. An arrow starts at its point
and points along its force (the pose's +x, as Foxglove draws arrows), 1 cm per N.

**Numbers.** No NaN or infinity is written: :meth:`LogWriter.write` writes a NaN as 0 and ±inf as the
largest finite float with its sign, counts them per topic (:attr:`LogWriter.nonfinite`) and records the
total as ``nonfinite_values`` in the ``mjcplan.report`` metadata. The summary carries no empty index
group (no attachment index: the logs have no attachments), which strict MCAP checkers flag.

Plan metadata (scene, seed, thickness mode, sampler, grasp, variant, versions) goes in a metadata record
``mjcplan``. :class:`LogWriter` writes to a temporary name unique to the writer beside the log
(:func:`mjcplan.atomic.temp_path`) and renames on :meth:`LogWriter.close`, so an interrupted run never
leaves a file that looks whole, and two writers of one log never share a file; used as a context manager,
an exception removes the partial file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from mjcplan.bodies import OBJECT_BODY, body_geoms, environment_geoms, robot_bodies
from mjcplan.files.logfile import LogWriter, pose_dict, quat_wxyz, stamp, vec3
from mjcplan.files.scene_entities import FORCE_SCALE, HAND_COLOUR, SUPPORT_COLOUR, entity, force_arrow, geom_primitives
from mjcplan.poses import rotation_angle

# --- The replay's channels --------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ReplaySample:
    """What the replay measured at one log instant (world frame unless named otherwise)."""

    time: float  # s
    phase: str  # close | move | hold | release | rest
    torque: np.ndarray  # (7,) arm actuator torques, N m
    torque_limits: np.ndarray  # (7,) N m
    predicted_torque: np.ndarray  # (7,) the motion stage's τ = g + Jᵀ w, N m
    sensor_force: np.ndarray  # (3,) flange F/T force, world frame, N
    sensor_torque: np.ndarray  # (3,) flange F/T torque, world frame, N m
    hand_force: np.ndarray  # (3,) the hand's force on the object, N
    predicted_force: np.ndarray  # (3,) the planner's hand force, N
    payload_force: float  # N
    object_pose: np.ndarray  # (7,)
    planned_pose: np.ndarray  # (7,)
    path_index: int
    grasp_wrench: np.ndarray  # (6,) force, torque the fingers apply to the object at the TCP, gripper frame
    in_hand_slip: float  # m, TCP move in the object frame since the pads took hold (close: from the planned grasp)
    in_hand_rotation: float  # rad


def json_list(values) -> str:
    return "[" + ", ".join(f"{float(v):.4f}" for v in values) + "]"


SCENE_EVERY = 5  # log samples between /scene updates


class ReplayLogger:
    """Turns replay samples into the channels of the module docstring, written through :class:`LogWriter`."""

    def __init__(self, path, metadata: dict, model, scene):
        self.model = model
        robot = scene.robot
        obj_body = model.body(OBJECT_BODY).id
        self.obj_geoms = [int(g) for g in body_geoms(model, [obj_body])]
        robot_parts = robot_bodies(model)
        self.env_geom_names = {int(g): mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
                               for g in environment_geoms(model)}
        self.tcp = robot.tcp_site
        self.joints = [(model.joint(j).name, int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])) for j in range(model.njnt)
                       if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE]
        # /tf: every body from its parent (body ids are ordered parents first), the TCP from its body.
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in range(model.nbody)]
        self.bodies = np.arange(1, model.nbody)
        self.parents = model.body_parentid[1:].copy()
        self.frame_pairs = [(names[p], names[b]) for b, p in zip(self.bodies, self.parents)]
        self.tcp_frame = (names[model.site_bodyid[self.tcp]], "tcp", vec3(model.site_pos[self.tcp]), quat_wxyz(model.site_quat[self.tcp]))
        # /scene: one entity per body with collision geoms, in the body's frame. Static: serialised once,
        # without its timestamp, which each /scene message puts in front.
        bodies = []
        for b in range(model.nbody):
            geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b and (model.geom_contype[g] or model.geom_conaffinity[g])]
            shapes: dict = {}
            for g in geoms:
                for kind, items in geom_primitives(model, g).items():
                    shapes.setdefault(kind, []).extend(items)
            if shapes:
                part = "robot" if b in robot_parts else "object" if b == obj_body else "environment"
                geom_names = ", ".join(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}" for g in geoms)
                body_entity = entity(None, names[b], names[b], True, {"part": part, "geoms": geom_names}, **shapes)
                del body_entity["timestamp"]
                bodies.append(body_entity)
        self.writer = LogWriter(path, metadata)
        self.geometry = [self.writer.dumps("/scene", body_entity)[1:] for body_entity in bodies]  # '"frame_id":...}'
        self._quats = np.zeros((len(self.bodies), 4))
        self.samples = 0

    @property
    def counts(self) -> dict:
        return self.writer.counts

    def close(self, summary: dict | None = None) -> Path:
        return self.writer.close(summary)

    def abort(self) -> None:
        self.writer.abort()

    def log(self, data, sample: ReplaySample) -> None:
        model, writer, t = self.model, self.writer, sample.time
        ts = stamp(t)
        qpos, qvel, effort = data.qpos.tolist(), data.qvel.tolist(), data.qfrc_actuator.tolist()
        writer.write("/joint_states", t, {"timestamp": ts, "joints": [
            {"name": name, "position": qpos[qa], "velocity": qvel[va], "effort": effort[va]} for name, qa, va in self.joints]})
        limits = np.asarray(sample.torque_limits)
        writer.write("/joint_torques", t, {"timestamp": ts, "names": [f"joint{i}" for i in range(1, 8)],
                                            "torque": np.asarray(sample.torque).tolist(), "limit": limits.tolist(),
                                            "ratio": (np.abs(sample.torque) / limits).tolist(),
                                            "predicted": np.asarray(sample.predicted_torque).tolist()})
        writer.write("/hand_wrench", t, {"timestamp": ts, "sensor_force": vec3(sample.sensor_force),
                                          "sensor_torque": vec3(sample.sensor_torque), "hand_force": vec3(sample.hand_force),
                                          "hand_force_norm": float(np.linalg.norm(sample.hand_force)),
                                          "predicted_force": vec3(sample.predicted_force),
                                          "predicted_force_norm": float(np.linalg.norm(sample.predicted_force)),
                                          "payload_force": float(sample.payload_force),
                                          "grasp_force": vec3(sample.grasp_wrench[:3]),
                                          "grasp_torque": vec3(sample.grasp_wrench[3:])})
        obj_pose, planned = sample.object_pose, sample.planned_pose
        writer.write("/object_pose", t, {"timestamp": ts, "phase": sample.phase,
                                          "pose": pose_dict(obj_pose[:3], obj_pose[3:]),
                                          "planned": pose_dict(planned[:3], planned[3:]),
                                          "position_error": float(np.linalg.norm(obj_pose[:3] - planned[:3])),
                                          "rotation_error": rotation_angle(obj_pose, planned),
                                          "path_index": int(sample.path_index),
                                          "in_hand_slip": float(sample.in_hand_slip),
                                          "in_hand_rotation": float(sample.in_hand_rotation)})
        contacts, points, forces = [], [], []
        total = np.zeros(3)
        wrench = np.zeros(6)
        obj_geoms = set(self.obj_geoms)
        for i in range(data.ncon):
            c = data.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if g1 in obj_geoms and g2 in self.env_geom_names:
                env, sign = g2, -1.0
            elif g2 in obj_geoms and g1 in self.env_geom_names:
                env, sign = g1, 1.0
            else:
                continue
            mujoco.mj_contactForce(model, data, i, wrench)
            frame = c.frame.reshape(3, 3)
            force = sign * (frame.T @ wrench[:3])  # environment on object
            normal = sign * frame[0]
            total += force
            points.append(c.pos.copy())
            forces.append(force)
            contacts.append({"geom": self.env_geom_names[env], "point": vec3(c.pos), "normal": vec3(normal), "force": vec3(force)})
        writer.write("/contacts", t, {"timestamp": ts, "contacts": contacts, "total_force": vec3(total)})
        writer.write("/tf", t, {"transforms": self.transforms(data, ts)})
        self.samples += 1
        if (self.samples - 1) % SCENE_EVERY:
            return  # the 3D scene at a fifth of the log rate: the geometry follows /tf in between
        support = [a for a in (force_arrow(p, f, SUPPORT_COLOUR) for p, f in zip(points, forces)) if a is not None]
        hand = force_arrow(data.site_xpos[self.tcp], sample.hand_force, HAND_COLOUR)
        arrows = writer.dumps("/scene", [
            entity(ts, "world", "support_forces", False, {"scale": f"{FORCE_SCALE} m/N"}, arrows=support),
            entity(ts, "world", "hand_force", False, {"scale": f"{FORCE_SCALE} m/N"}, arrows=[hand] if hand else [])])
        head = '{"timestamp":' + json.dumps(ts, separators=(",", ":")) + ","
        entities = [head + geometry for geometry in self.geometry] + [arrows[1:-1]]
        writer.write_json("/scene", t, '{"deletions":[],"entities":[' + ",".join(entities) + "]}")

    def transforms(self, data, ts: dict) -> list:
        """``foxglove.FrameTransform`` dicts: every body in its parent's frame, then the TCP in its body's."""
        parent_rot = data.xmat[self.parents].reshape(-1, 3, 3)
        translation = np.einsum("nji,nj->ni", parent_rot, data.xpos[self.bodies] - data.xpos[self.parents]).tolist()
        relative = np.einsum("nji,njk->nik", parent_rot, data.xmat[self.bodies].reshape(-1, 3, 3)).reshape(-1, 9)
        for quat, matrix in zip(self._quats, relative):
            mujoco.mju_mat2Quat(quat, matrix)
        frames = [{"timestamp": ts, "parent_frame_id": parent, "child_frame_id": child,
                   "translation": {"x": p[0], "y": p[1], "z": p[2]}, "rotation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]}}
                  for (parent, child), p, q in zip(self.frame_pairs, translation, self._quats.tolist())]
        parent, child, translation, rotation = self.tcp_frame
        frames.append({"timestamp": ts, "parent_frame_id": parent, "child_frame_id": child, "translation": translation,
                       "rotation": rotation})
        return frames
