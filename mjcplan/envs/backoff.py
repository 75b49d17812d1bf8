"""The back-off after release: the hand's straight retreat from the object it let go of (docs/design.md §9).

The TCP moves along a straight line at the orientation it has at the goal, the base held where it is where
the arm can do it alone (damped least squares on its 7 joints, waypoints every ``WAYPOINT_SPACING``), else with
the base's column weighted in (``BASE_SHARES``). The line's direction is the first of the candidates along which
the gripper, its fingers open, never cuts the object at its planned goal pose and ends ``CLEARANCE`` off it, the
moving robot kept ``ENVIRONMENT_CLEARANCE`` off the environment: out along the approach axis (the TCP's −z),
then tilted 27° and 45° towards the TCP's ±x (across the pads' faces); where none passes, the best of them.
A joint-space smoothstep to one IK solution of the end pose (the earlier back-off, and the fallback where the
arm can follow no line) is no line: on a leaning panel the base slid 12 mm, link 6 met the table, and a pad was
pushed back onto the panel's face and pressed on it with 11 N through the rest."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mjcplan.bodies import PAD_GEOMS
from mjcplan.envs.schedule import (
    BASE_SPEED,
    back_off_configuration,
    back_off_duration,
    hermite,
    knot_velocities,
    open_hand_arm,
)
from mjcplan.scene import Scene

WAYPOINT_SPACING = 0.0025  # m of the TCP's line between IK waypoints
LINE_TOLERANCE = 5e-4  # m (and about 0.03 deg) each waypoint's TCP may end off the line
CLEARANCE = 0.005  # m the gripper must end from the object: it has let go
ENVIRONMENT_CLEARANCE = 0.01  # m the robot must stay off the environment (or no nearer than at the goal)
DISTANCE_MAX = 0.05  # m, the farthest gripper-object distance measured
BASE_SHARES = (0.0, 0.3)  # the base held first; else it moves too (its column weighted by this in the IK)
TILTS = (0.0, 0.5, -0.5, 1.0, -1.0)  # the TCP's −z plus this times its x: the candidate lines, in order


@dataclass(frozen=True)
class BackOffPath:
    """Scene qposes ``q`` (M+1, nq) at equal fractions of the back-off, from the goal's configuration, and the
    cubic Hermite through them: :meth:`at` gives the configuration and its rate in the fraction ``s``.
    ``direction`` is the TCP's unit direction in the world (None: the joint-space fallback) and ``clearance``
    the gripper's smallest distance to the object along it (m, at most ``DISTANCE_MAX``)."""

    q: np.ndarray
    direction: np.ndarray | None = None
    clearance: float = 0.0

    @property
    def end(self) -> np.ndarray:
        return self.q[-1]

    @property
    def slopes(self) -> np.ndarray:
        """dq/ds at the waypoints (M+1, nq)."""
        segments = len(self.q) - 1
        return knot_velocities(np.diff(self.q, axis=0) * segments) if segments else np.zeros_like(self.q)

    def peak_change(self, columns) -> np.ndarray:
        """The largest |dq/ds| of each of ``columns``: what a linear move of that size would need."""
        return np.max(np.abs(self.slopes[:, columns]), axis=0)

    def duration(self, scene: Scene, minimum: float) -> float:
        """s for the back-off's smoothstep: ``minimum``, or longer so that no arm joint passes ``JOINT_SPEED``
        and the base not ``BASE_SPEED`` (the smoothstep's peak speed is 1.5x its mean)."""
        base = 1.5 * float(self.peak_change([scene.robot.base_qpos_adr])[0]) / BASE_SPEED
        return max(back_off_duration(self.peak_change(scene.robot.arm_qpos_adr), minimum), base)

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q (N, nq), dq/ds (N, nq)) at the fractions ``s`` (N,) in [0, 1]."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
        segments = len(self.q) - 1
        if segments == 0:
            return np.repeat(self.q, len(s), axis=0), np.zeros((len(s), self.q.shape[1]))
        k = np.minimum((s * segments).astype(int), segments - 1)
        alpha = s * segments - k
        slopes = self.slopes / segments
        points = np.stack([self.q[:-1], slopes[:-1], self.q[1:], slopes[1:]], axis=1)[k]  # (N, 4, nq)
        value, slope = hermite(alpha)
        q = np.einsum("jn,njq->nq", value, points)
        return q, np.einsum("jn,njq->nq", slope, points) * segments


def plan_back_off(scene: Scene, q_final: np.ndarray, grasp, distance: float, object_pose: np.ndarray) -> BackOffPath:
    """The back-off of ``distance`` m from the scene qpos ``q_final`` (the module docstring), the object at
    ``object_pose`` and the fingers open to the release's width."""
    if distance <= 0:
        return BackOffPath(q_final[None].copy())
    arm, q = open_hand_arm(scene, q_final, grasp)
    arm.set_object(object_pose)
    mujoco.mj_kinematics(arm.model, arm.data)
    frame = arm.data.site_xmat[arm.tcp_site].reshape(3, 3).copy()
    best = None
    for base, tilt in ((base, tilt) for base in BASE_SHARES for tilt in TILTS):
        direction = -frame[:, 2] + tilt * frame[:, 0]
        direction /= np.linalg.norm(direction)
        line = straight_line(arm, q, direction, distance, base)
        if line is None:
            continue
        clearance, end, cuts = _clearances(arm, line, object_pose)
        candidate = (clearance, end, cuts, direction, line)
        if end >= CLEARANCE and not cuts and clearance >= -1e-4:
            best = candidate
            break
        if best is None or (not cuts, min(end, CLEARANCE), clearance) > (not best[2], min(best[1], CLEARANCE), best[0]):
            best = candidate
    if best is None:  # no line the arm can follow, base held or not: the joint-space move to the end pose
        return BackOffPath(np.stack([q_final, back_off_configuration(scene, q_final, grasp, distance)]))
    out = np.repeat(q_final[None], len(best[4]), axis=0)
    out[:, scene.robot.base_qpos_adr] = best[4][:, arm.base_qpos]
    out[:, scene.robot.arm_qpos_adr] = best[4][:, arm.arm_qpos]
    return BackOffPath(out, best[3], float(best[0]))


def straight_line(arm, q0: np.ndarray, direction: np.ndarray, distance: float, base: float = 0.0) -> np.ndarray | None:
    """Planning-model configurations (M+1, nq) with the TCP every ``WAYPOINT_SPACING`` along ``direction`` from
    where it is at ``q0``, its orientation kept, the fingers held and the base too unless ``base`` (its column's
    weight in the least squares) is positive; None where a waypoint ends farther than ``LINE_TOLERANCE`` off the
    line (a joint's range, the arm's reach)."""
    model, data = arm.model, arm.data
    data.qpos[:] = q0
    mujoco.mj_kinematics(model, data)
    start = data.site_xpos[arm.tcp_site].copy()
    target_frame = data.site_xmat[arm.tcp_site].reshape(3, 3).copy()
    low, high = arm.joint_range[1:, 0], arm.joint_range[1:, 1]
    limited = model.jnt_limited[[model.joint(f"joint{i}").id for i in range(1, 8)]].astype(bool)
    steps = max(1, int(np.ceil(distance / WAYPOINT_SPACING)))
    columns = np.r_[model.jnt_dofadr[model.joint("base_x").id], arm.arm_dof]
    weights = np.r_[base, np.ones(7)]  # the base's share of the motion (0: held)
    q, out = q0.copy(), [q0.copy()]
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for i in range(1, steps + 1):
        target = start + direction * (distance * i / steps)
        for _ in range(20):
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            error = np.r_[target - data.site_xpos[arm.tcp_site], _rotation_error(target_frame, data.site_xmat[arm.tcp_site])]
            if np.linalg.norm(error[:3]) < 0.1 * LINE_TOLERANCE and np.linalg.norm(error[3:]) < 1e-4:
                break
            mujoco.mj_jacSite(model, data, jp, jr, arm.tcp_site)
            jacobian = np.vstack([jp, jr])[:, columns] * weights
            step = weights * (jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 1e-6 * np.eye(6), error))
            q[arm.arm_qpos] += step[1:]
            q[arm.base_qpos] = np.clip(q[arm.base_qpos] + step[0], *arm.joint_range[0])
            q[arm.arm_qpos] = np.where(limited, np.clip(q[arm.arm_qpos], low, high), q[arm.arm_qpos])
        if np.linalg.norm(error[:3]) > LINE_TOLERANCE or np.linalg.norm(error[3:]) > 10 * LINE_TOLERANCE:
            return None
        out.append(q.copy())
    return np.array(out)


def _rotation_error(target: np.ndarray, current9: np.ndarray) -> np.ndarray:
    """The world-frame rotation vector from the frame ``current9`` (9,) to ``target`` (3, 3)."""
    quat, velocity = np.zeros(4), np.zeros(3)
    mujoco.mju_mat2Quat(quat, (target @ current9.reshape(3, 3).T).ravel())
    mujoco.mju_quat2Vel(velocity, quat, 1.0)
    return velocity


def _clearances(arm, line: np.ndarray, object_pose: np.ndarray) -> tuple[float, float, bool]:
    """(the gripper's smallest distance to the object along ``line`` (m), the same at its end, whether the
    robot comes nearer the environment than ``ENVIRONMENT_CLEARANCE``, or than it was at the goal where that
    is nearer), the object at ``object_pose``. The base's own geoms do not count: the base is held."""
    model, data = arm.model, arm.data
    pads = [model.geom(name).id for name in PAD_GEOMS]
    gripper = sorted(set(int(g) for g in arm.gripper_geoms) | set(pads))
    base = model.joint("base_x").bodyid[0]
    moving = [int(g) for g in arm.robot_geoms if model.geom_bodyid[g] != base]
    rbound = np.where(model.geom_rbound > 0, model.geom_rbound, np.inf)
    fromto = np.zeros(6)
    arm.set_object(object_pose)
    to_object, to_environment = [], []
    for q in line:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        to_object.append(min(mujoco.mj_geomDistance(model, data, g, int(o), DISTANCE_MAX, fromto)
                             for g in gripper for o in arm.object_geoms))
        gaps = (np.linalg.norm(data.geom_xpos[moving][:, None] - data.geom_xpos[arm.environment_geoms][None], axis=2)
                - rbound[moving][:, None] - rbound[arm.environment_geoms][None])
        near = [mujoco.mj_geomDistance(model, data, moving[i], int(arm.environment_geoms[j]), DISTANCE_MAX, fromto)
                for i, j in zip(*np.nonzero(gaps < ENVIRONMENT_CLEARANCE))]
        to_environment.append(min(near, default=DISTANCE_MAX))
    cuts = min(to_environment) < min(to_environment[0], ENVIRONMENT_CLEARANCE) - 1e-4
    return float(min(to_object)), float(to_object[-1]), bool(cuts)
