"""Arriving at the goal: the hold's integral action along the path's last direction (docs/design.md §9).

A position-servoed hand that pushes an object along a support stops where the servo's push (its tracking
error times its stiffness, plus the planned feed-forward) no longer overcomes the support's static friction.
Where the plan's balance underestimates that friction (it splits the weight between hand and support as the
least hand force would, and a stiff hand does not lift as it assumed), the object stops short of the goal:
the lying pipe 12 mm, crate_push 14 mm. A robot's servo closes such an error with integral action. Through
hold, the TCP's error e (planned minus measured position) is integrated along d, the direction the TCP
moved over the path's last ``LAST_STEPS`` steps, and only forward (e · d > 0):

    Δx = (dt / τ) (e · d) d,   Δq_ref = Jᵀ (J Jᵀ + λ I)⁻¹ Δx,   τ = hold / ``TIME_CONSTANTS``,

so the hand finishes the motion it was making and never squeezes across it (into the support: integrating
every direction of the joints' error pushed the flip's tatami into the table, the hand's force 14.8 -> 28.3 N).
Two bounds: the extra servo torque (a vector's norm) within ``PUSH_LIMIT`` times the push hold started with
(with the joints' friction), and no growth while the hand's measured force is at ``FORCE_SHARE`` of the
payload. The relax that follows (:meth:`mjcplan.envs.policy.PlanPolicy._relax`) lets go of what is left.
"""

from __future__ import annotations

import mujoco
import numpy as np

TIME_CONSTANTS = 5.0  # over hold: e^-5 of the error left where nothing resists
PUSH_LIMIT = 2.0  # the extra push at most this times the push hold started with
FORCE_SHARE = 0.8  # no more push while the hand's force is at this share of the payload
LAST_STEPS = 5  # the path's last steps whose TCP motion is the direction of arrival
MIN_TRAVEL = 2e-3  # m: a shorter last motion has no direction (a pure turn at the TCP): no arrival
DAMPING = 1e-4  # m², λ of the least-squares step


def arrival_direction(model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray, site: int) -> tuple:
    """(planned TCP position at the goal, unit direction of its last motion or None) from the path's scene
    configurations ``qpos`` (its rows), by forward kinematics in the scratch ``data``."""
    points = []
    for q in (qpos[max(0, len(qpos) - 1 - LAST_STEPS)], qpos[-1]):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        points.append(data.site_xpos[site].copy())
    travel = points[1] - points[0]
    length = float(np.linalg.norm(travel))
    return points[1], (travel / length if length > MIN_TRAVEL else None)


class Arrival:
    """The integral's state over one episode: ``offset`` (rad, per arm joint) added to the arm's reference."""

    def __init__(self, target: np.ndarray, direction, kp: np.ndarray, friction: np.ndarray, payload_force: float,
                 timestep: float, hold: float):
        self.target, self.direction = target, direction
        self.kp, self.friction, self.payload_force = kp, friction, payload_force
        self.rate = min(1.0, timestep * TIME_CONSTANTS / max(hold, 1e-9))
        self.reset()

    def reset(self) -> None:
        self.offset = np.zeros(len(self.kp))
        self.bound = None  # N m: set at hold's first step

    def step(self, tcp: np.ndarray, jac_p: np.ndarray, joint_error: np.ndarray, hand_force: float) -> np.ndarray:
        """One physics step of hold: ``tcp`` the measured TCP position, ``jac_p`` (3, 7) its position Jacobian
        over the arm joints, ``joint_error`` planned minus measured arm joints (for the bound), ``hand_force``
        the F/T sensor's force on the object (N); returns the offset."""
        if self.direction is None:
            return self.offset
        if self.bound is None:
            self.bound = PUSH_LIMIT * float(np.linalg.norm(np.abs(self.kp * joint_error) + self.friction))
        along = float((self.target - tcp) @ self.direction)
        if along <= 0.0 or hand_force >= FORCE_SHARE * self.payload_force:
            return self.offset
        dx = self.rate * along * self.direction
        self.offset += jac_p.T @ np.linalg.solve(jac_p @ jac_p.T + DAMPING * np.eye(3), dx)
        torque = float(np.linalg.norm(self.kp * self.offset))
        if torque > self.bound:
            self.offset *= self.bound / torque
        return self.offset
