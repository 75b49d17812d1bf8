"""mink limits for the robot-motion stage (paper eq. 3), in mink's style: one concept per class, the
math in the docstring, ``compute_qp_inequalities`` returns ``G Δq ≤ h``.
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np
from mink.limits.limit import Constraint


class JointTorqueLimit(mink.Limit):
    r"""Static joint torques within their limits for a given hand wrench.

    The arm holds the object's reaction: with F_h and τ_h the force and torque the hand applies to the
    object (what the force QP returns),

    .. math::

        \tau(q) = g(q) + J_p(q)^T F_h + J_r(q)^T \tau_h, \qquad -\tau_{max} \le \tau(q + \Delta q) \le \tau_{max}

    linearised as :math:`\tau(q) + T \Delta q` with :math:`T` from forward finite differences along each
    tangent direction (``mj_integratePos``). Where :math:`\tau(q)` already violates a bound, the bound's
    right-hand side is clamped at 0: the step may not make it worse. ``safety`` shrinks the limits (0.95
    leaves 5 % for the replay's dynamics). Set the wrench per path step with :meth:`set_wrench`.
    """

    def __init__(self, model: mujoco.MjModel, site: str, arm_dofs, torque_limits, safety: float = 0.95, epsilon: float = 1e-6):
        self.model = model
        self.site = model.site(site).id
        self.arm_dofs = np.asarray(arm_dofs)
        self.torque_max = safety * np.asarray(torque_limits, dtype=float)
        self.epsilon = epsilon
        self.force = np.zeros(3)
        self.torque = np.zeros(3)
        # The limit's own MjData: its velocities stay at MjData's zeros (nothing else writes them), so mj_rne
        # without mj_comVel gives the gravity torque alone.
        self.data = mujoco.MjData(model)
        # Gravity torque and site Jacobians of q (row 0) and of q moved along each DOF (row k + 1).
        self._bias = np.zeros((model.nv + 1, model.nv))
        self._jacp = np.zeros((model.nv + 1, 3, model.nv))
        self._jacr = np.zeros((model.nv + 1, 3, model.nv))
        self._steps = np.eye(model.nv) * epsilon  # row k moves DOF k by epsilon

    def set_wrench(self, force, torque=None) -> None:
        self.force = np.asarray(force, dtype=float)
        self.torque = np.zeros(3) if torque is None else np.asarray(torque, dtype=float)

    def _kinematics(self, row: int) -> None:
        """Gravity torque and site Jacobians at ``self.data.qpos``, into row ``row``."""
        model, data = self.model, self.data
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_rne(model, data, 0, self._bias[row])
        mujoco.mj_jacSite(model, data, self._jacp[row], self._jacr[row], self.site)

    def _torques(self, rows: slice) -> np.ndarray:
        """τ of the class docstring (arm joints) for the configurations in ``rows``, one per row."""
        bias, jacp, jacr = self._bias[rows], self._jacp[rows], self._jacr[rows]
        return (bias + jacp.transpose(0, 2, 1) @ self.force + jacr.transpose(0, 2, 1) @ self.torque)[:, self.arm_dofs]

    def torques(self, q: np.ndarray) -> np.ndarray:
        """τ(q) of the class docstring (arm joints)."""
        self.data.qpos[:] = q
        self._kinematics(0)
        return self._torques(slice(0, 1))[0]

    def jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """τ(q) and T = ∂τ/∂Δq (7 × nv) by forward differences on the tangent space. The kinematics of
        the nv + 1 configurations come first and their torques in one product: it runs once per IK
        iteration of the motion stage, and the products one by one were half of its time."""
        qpos = self.data.qpos
        for k in range(self.model.nv + 1):
            qpos[:] = q
            if k:
                mujoco.mj_integratePos(self.model, qpos, self._steps[k - 1], 1.0)
            self._kinematics(k)
        tau = self._torques(slice(None))
        return tau[0], np.ascontiguousarray(((tau[1:] - tau[0]) / self.epsilon).T)

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> Constraint:
        del dt
        tau, T = self.jacobian(configuration.q)
        upper = np.maximum(self.torque_max - tau, 0.0)
        lower = np.maximum(self.torque_max + tau, 0.0)
        return Constraint(G=np.vstack([T, -T]), h=np.concatenate([upper, lower]))


class BaseStepLimit(mink.Limit):
    r"""The base slides at most ``d_x`` per path step and moves along its x only (paper eq. 3).

    .. math:: |x + \Delta x - x_{prev}| \le d_x

    where :math:`x_{prev}` is the base position at the previous path step (:meth:`set_reference`). The
    other base freedoms do not exist in the planning model: the compliance hinges are removed there.
    """

    def __init__(self, model: mujoco.MjModel, joint: str, step: float):
        self.model = model
        self.qpos = int(model.joint(joint).qposadr[0])
        self.dof = int(model.joint(joint).dofadr[0])
        self.step = float(step)
        self.reference = 0.0

    def set_reference(self, x: float) -> None:
        self.reference = float(x)

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> Constraint:
        del dt
        x = configuration.q[self.qpos]
        G = np.zeros((2, self.model.nv))
        G[0, self.dof] = 1.0
        G[1, self.dof] = -1.0
        h = np.array([self.reference + self.step - x, x - (self.reference - self.step)])
        return Constraint(G=G, h=np.maximum(h, 0.0))


# The paper's Sec. VI: "The payload of the xArm7 manipulator is 3.5 kg without any end-effector and 1.87 kg
# after mounting the hand": its hand, force sensor and mounting weigh 3.5 - 1.87 = 1.63 kg at the flange.
PAPER_PAYLOAD_WITH_HAND = 1.87  # kg


def hand_mounted_torque_limits(scene, payload_with_hand: float = PAPER_PAYLOAD_WITH_HAND) -> np.ndarray:
    r"""Joint torque limits (7,) of the arm rated ``scene.robot.payload`` without an end effector and
    ``payload_with_hand`` with the paper's hand mounted (the variant ``payload_1.87kg`` of the replay table).

    The paper's hand and mounting weigh :math:`m_h = m_{rated} - m_{with\,hand}` (1.63 kg); the model's
    gripper (the subtree of the TCP site's body) weighs :math:`m_g` (0.80 kg) and is simulated. What the
    model lacks, :math:`\Delta m = m_h - m_g`, is taken from each joint's limit at that joint's longest
    lever: the chain length from the joint to the flange plus the gripper's CoM distance from the flange,

    .. math:: \tau'_j = \tau_j - \Delta m \, g \, L_j

    (the rating's worst case, the arm stretched horizontally). The defaults of the robot model are not
    changed: this returns new limits, applied with :func:`with_torque_limits`."""
    model, robot = scene.model, scene.robot
    hand_body = int(model.site_bodyid[robot.tcp_site])
    flange_body = int(model.body_parentid[hand_body])
    hand_mass = float(model.body_subtreemass[hand_body])
    missing = max(0.0, (robot.payload - payload_with_hand) - hand_mass)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    hand_com = float(np.linalg.norm(data.subtree_com[hand_body] - data.xpos[flange_body]))
    levers = np.zeros(7)
    for k, adr in enumerate(robot.arm_dof_adr):
        body = int(model.dof_bodyid[adr])  # the joint's child link; the chain runs down to the flange body
        length, current = 0.0, flange_body
        while current != body:
            length += float(np.linalg.norm(model.body_pos[current]))
            current = int(model.body_parentid[current])
        levers[k] = length + hand_com
    return np.asarray(robot.torque_limits, dtype=float) - missing * 9.80665 * levers


def with_torque_limits(scene, torque_limits):
    """A copy of ``scene`` whose robot has ``torque_limits`` (the motion stage's limit and the replay's
    ratios use them); the model and every other number are the scene's."""
    import dataclasses

    limits = np.asarray(torque_limits, dtype=float)
    return dataclasses.replace(scene, robot=dataclasses.replace(scene.robot, torque_limits=limits))
