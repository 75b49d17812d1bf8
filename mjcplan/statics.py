"""The force QP: the least hand force that holds the object with the environment's support (paper eq. 2).

Variables: the hand force F_h (3), one support force f_i (3) per contact, and optionally a hand torque
τ_h (3). With G = m g the object's weight applied at its centre of mass c, and moments taken about c::

    minimise    ‖F_h‖² + ε Σ‖f_i‖² (+ ‖τ_h‖² / ℓ²)
    subject to  F_h + Σ f_i + G = 0                          (force balance; the paper omits F_h, it belongs)
                (r_h − c) × F_h + Σ (r_i − c) × f_i (+ τ_h) = 0   (moment balance about c: G has no moment)
                f_i in the friction pyramid of contact i          (k facets, inscribed in the cone of μ)
                |τ_h,j| ≤ τ_max                                   (only with the hand-torque option)

Each pyramid is written by its k edges, ``e_j = n + μ (cos φ_j t1 + sin φ_j t2)`` for φ_j = 2πj/k, which
lie on the cone, so the pyramid is inscribed (every pyramid force is a cone force); a support force is
``f_i = Σ_j λ_ij e_j`` with λ ≥ 0. The QP then has only bounds and six equalities (about 30 µs with daqp). The payload bound ‖F_h‖ ≤
payload·g of the paper is checked on the optimum: the objective *is* ‖F_h‖², so if the least hand force
exceeds the payload no admissible one exists. ε = 1e-9 makes the Hessian positive definite for solvers
that need it; it changes the optimal hand force by far less than the 1e-6 N residual we accept.

**Hand torque.** The paper models the hand as a point force. With a point force, no reachable grasp can
flip the 1.64 m tatami lying across the 74 cm table: the hand holds one end, the supports lie on the
pivot edge's 74 cm, and the roll moment about the tatami's long axis has nothing to balance it (measured:
0 of 109 start/goal-feasible grasps balance a 10 % probe of the flip). A real gripper clamping a plate
also resists torque, so planning lets the hand apply ``|τ_h,j| ≤ PLANNING_HAND_TORQUE`` (5 N m), priced at
ℓ = 0.1 m (1 N m costs as much as 10 N) so it is used only where a point force cannot do. 5 N m is a
choice: a quarter of the wrist joints' 20 N m, about what lifting a flip's first degrees at the tatami's
corner needs (2 N m left the first 9° of the flip infeasible); the replay's weld grasp transmits it and
the motion stage's torque limit counts it (τ = g + J_pᵀ F_h + J_rᵀ τ_h). Whether the real gripper's
pads (30 N clamp) would hold that much without slipping is not modelled.

**Sliding contacts.** The paper's QP is static: every support force may lie anywhere in its cone. A contact
that slides (the tatami pushed along the table) has kinetic friction instead, ``f = λ (n − μ ŝ)`` with
ŝ the slip direction of the object's material point: ``sliding_directions`` (one row per contact, zeros
for contacts that stick) replaces those contacts' pyramids by that single edge. The pipeline uses it for
the hand force along the final path, which the motion stage's torque limit and the replay's
feed-forward then see.

The QP is solved through :mod:`qpsolvers` (default ``daqp``; any installed backend by name). A solution is
accepted only if the solver reports ``found`` *and* the balance residuals are below ``RESIDUAL_TOLERANCE``:
some backends fill ``x`` with garbage on infeasible problems.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import qpsolvers
import scipy.sparse

from .contacts import ContactSet
from .errors import ParameterError
from .poses import as_pose, transform_points
from .scene import GRAVITY, Scene

REGULARISER = 1e-9
RESIDUAL_TOLERANCE = 1e-6
DEFAULT_FRICTION = 0.5  # the lab's value in a related heavy-plate paper (GUIDE §3)
DEFAULT_FACETS = 8
PLANNING_HAND_TORQUE = 5.0  # N m, see "Hand torque" above
TORQUE_LEVER = 0.1  # m: the price of hand torque against hand force
# Backends that want sparse matrices, and tolerances tight enough for the 1e-6 N residual we check.
# With a nearly singular Hessian (ε = 1e-9) plain daqp can report a feasible problem as infeasible (seen
# on a plank held at 30°). Then we ask again in daqp's proximal-point mode, which is robust but stops at
# about 1e-5 N, so it is only the fallback.
RETRY_OPTIONS = {"daqp": {"eps_prox": 1e-6}}
SPARSE_SOLVERS = {"osqp", "clarabel", "scs", "highs", "piqp", "qpalm"}
SOLVER_OPTIONS = {
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0},
    "osqp": {"eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True, "max_iter": 100000},
    "clarabel": {"tol_feas": 1e-10, "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10},
}
NO_EQUILIBRIUM = "no equilibrium: the contacts and a point force at the hand cannot balance the weight"
OVER_PAYLOAD = "needs more than the payload"


@dataclass(frozen=True, eq=False)
class HandForceResult:
    """Outcome of the force QP. ``hand_force`` is the force the hand applies to the object (N)."""

    feasible: bool
    hand_force: np.ndarray  # (3,)
    support_forces: np.ndarray  # (n, 3), environment on object
    hand_torque: np.ndarray  # (3,), zero unless the hand-torque option is on
    force_residual: float  # N
    moment_residual: float  # N m
    reason: str  # "" when feasible
    solver: str

    @property
    def hand_force_norm(self) -> float:
        return float(np.linalg.norm(self.hand_force))


@functools.lru_cache(maxsize=256)
def _hessian(nvar: int, nlam: int, use_torque: bool) -> np.ndarray:
    """diag(1, 1, 1, ε ... ε[, 1/ℓ², 1/ℓ², 1/ℓ²]): the objective's Hessian, the same for every call of a
    size. Shared between calls, so never modified (daqp needs a writable buffer, so it is not frozen)."""
    diagonal = np.full(nvar, REGULARISER)
    diagonal[0:3] = 1.0
    if use_torque:
        diagonal[3 + nlam :] = 1.0 / TORQUE_LEVER**2
    return np.diag(diagonal)


@functools.lru_cache(maxsize=256)
def _linear_and_bounds(nvar: int, nlam: int, hand_torque_limit: float | None):
    """q = 0 and the bounds: λ ≥ 0, |τ_h| ≤ limit, F_h free. Shared between calls, never modified."""
    lb = np.full(nvar, -np.inf)
    ub = np.full(nvar, np.inf)
    lb[3 : 3 + nlam] = 0.0
    if hand_torque_limit is not None:
        lb[3 + nlam :] = -hand_torque_limit
        ub[3 + nlam :] = hand_torque_limit
    return np.zeros(nvar), lb, ub


@functools.lru_cache(maxsize=64)
def _edge_template(mu: float, facets: int) -> np.ndarray:
    """(k, 3) pyramid edges in a contact frame whose third axis is the normal."""
    phi = 2.0 * np.pi * np.arange(facets) / facets
    return np.column_stack([mu * np.cos(phi), mu * np.sin(phi), np.ones(facets)])


def _contact_frames(normals: np.ndarray, arms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per contact, the rows (t1, t2, n) of an orthonormal frame (n, 3, 3), and the same rows crossed by
    the lever arm: ``arm × row``. The tangents use the branch-free basis of Duff et al., "Building an
    Orthonormal Basis, Revisited" (JCGT 2017), on whole columns at once."""
    x, y, z = normals[:, 0], normals[:, 1], normals[:, 2]
    sign = np.where(z >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + z)
    b = x * y * a
    frames = np.empty((len(normals), 3, 3))
    frames[:, 0, 0], frames[:, 0, 1], frames[:, 0, 2] = 1.0 + sign * x * x * a, sign * b, -sign * x
    frames[:, 1, 0], frames[:, 1, 1], frames[:, 1, 2] = b, sign + y * y * a, -y
    frames[:, 2] = normals
    rx, ry, rz = arms[:, 0, None], arms[:, 1, None], arms[:, 2, None]
    moments = np.empty_like(frames)
    moments[:, :, 0] = ry * frames[:, :, 2] - rz * frames[:, :, 1]
    moments[:, :, 1] = rz * frames[:, :, 0] - rx * frames[:, :, 2]
    moments[:, :, 2] = rx * frames[:, :, 1] - ry * frames[:, :, 0]
    return frames, moments


def solve_hand_force(
    mass: float,
    com: np.ndarray,
    contacts: ContactSet,
    hand_point: np.ndarray,
    max_hand_force: float,
    mu: float = DEFAULT_FRICTION,
    facets: int = DEFAULT_FACETS,
    solver: str = "daqp",
    hand_torque_limit: float | None = None,
    gravity: float = GRAVITY,
    sliding_directions: np.ndarray | None = None,
) -> HandForceResult:
    """The QP of the module docstring, for an object of ``mass`` with its CoM at ``com`` (world frame)."""
    if mu < 0 or not np.isfinite(mu):
        raise ParameterError(f"friction coefficient must be >= 0, got {mu}")
    if facets < 3:
        raise ParameterError(f"a friction pyramid needs at least 3 facets, got {facets}")
    if solver not in qpsolvers.available_solvers:
        raise ParameterError(f"QP solver '{solver}' is not installed; available: {', '.join(qpsolvers.available_solvers)}")
    n = len(contacts)
    use_torque = hand_torque_limit is not None
    nlam = n * facets
    nvar = 3 + nlam + (3 if use_torque else 0)
    A = np.zeros((6, nvar))
    A[0, 0] = A[1, 1] = A[2, 2] = 1.0
    rx, ry, rz = hand_point - com
    A[3:6, 0:3] = ((0.0, -rz, ry), (rz, 0.0, -rx), (-ry, rx, 0.0))
    edges = None
    if n:
        template = _edge_template(mu, facets)
        arms = contacts.points - com
        frames, frame_moments = _contact_frames(contacts.normals, arms)
        edges = np.matmul(template, frames)  # (n, k, 3)
        if sliding_directions is not None:
            slipping = np.linalg.norm(sliding_directions, axis=1) > 0
            if np.any(slipping):
                kinetic = contacts.normals[slipping] - mu * sliding_directions[slipping]
                edges[slipping] = kinetic[:, None, :]  # every generator of a sliding contact is the same edge
        moments = np.cross(np.broadcast_to(arms[:, None, :], edges.shape), edges) if sliding_directions is not None else np.matmul(template, frame_moments)
        A[0:3, 3 : 3 + nlam] = edges.reshape(nlam, 3).T
        A[3:6, 3 : 3 + nlam] = moments.reshape(nlam, 3).T
    if use_torque:
        A[3:6, 3 + nlam :] = np.eye(3)
    b = np.array([0.0, 0.0, mass * gravity, 0.0, 0.0, 0.0])  # minus the weight, no moment about the CoM

    P = _hessian(nvar, nlam, use_torque)
    q, lb, ub = _linear_and_bounds(nvar, nlam, hand_torque_limit)
    if solver != "daqp":  # daqp copies what it needs; the others get private arrays
        P, q, lb, ub = P.copy(), q.copy(), lb.copy(), ub.copy()

    if solver in SPARSE_SOLVERS:
        P, A = scipy.sparse.csc_matrix(P), scipy.sparse.csc_matrix(A)
    problem = qpsolvers.Problem(P, q, None, None, A, b, lb, ub)
    solution = qpsolvers.solve_problem(problem, solver=solver, **SOLVER_OPTIONS.get(solver, {}))
    if not solution.found and solver in RETRY_OPTIONS:
        solution = qpsolvers.solve_problem(problem, solver=solver, **RETRY_OPTIONS[solver])
    x = solution.x
    if not solution.found or x is None or not np.isfinite(x).all():
        return _infeasible(n, NO_EQUILIBRIUM, solver)
    residual = (A @ x - b).tolist()
    force_res = max(abs(v) for v in residual[:3])
    moment_res = max(abs(v) for v in residual[3:])
    bounds_ok = nlam == 0 or float(x[3 : 3 + nlam].min()) >= -1e-9
    if use_torque:
        bounds_ok = bounds_ok and float(np.abs(x[3 + nlam :]).max()) <= hand_torque_limit + 1e-9
    if force_res > RESIDUAL_TOLERANCE or moment_res > RESIDUAL_TOLERANCE or not bounds_ok:
        return _infeasible(n, NO_EQUILIBRIUM, solver)
    hand = x[0:3].copy()
    lam = np.clip(x[3 : 3 + nlam], 0.0, None).reshape(n, facets)
    supports = np.matmul(lam[:, None, :], edges)[:, 0, :] if n else np.zeros((0, 3))
    torque = x[3 + nlam :].copy() if use_torque else np.zeros(3)
    norm = math.sqrt(float(hand @ hand))
    if norm > max_hand_force:
        reason = f"{OVER_PAYLOAD}: {norm:.1f} N > {max_hand_force:.1f} N"
        return HandForceResult(False, hand, supports, torque, force_res, moment_res, reason, solver)
    return HandForceResult(True, hand, supports, torque, force_res, moment_res, "", solver)


def _infeasible(n: int, reason: str, solver: str) -> HandForceResult:
    nan3 = np.full(3, np.nan)
    return HandForceResult(False, nan3, np.full((n, 3), np.nan), nan3, np.inf, np.inf, reason, solver)


def min_hand_force(
    scene: Scene,
    pose,
    contacts: ContactSet,
    hand_point,
    mu: float = DEFAULT_FRICTION,
    facets: int = DEFAULT_FACETS,
    solver: str = "daqp",
    hand_torque_limit: float | None = None,
) -> HandForceResult:
    """The force QP for the scene's object at ``pose`` with ``contacts``, the hand at ``hand_point`` (world)."""
    pose = as_pose(pose)
    com = transform_points(pose, scene.object.com[None, :])[0]
    return solve_hand_force(
        scene.object.mass,
        com,
        contacts,
        np.asarray(hand_point, dtype=float),
        scene.robot.max_hand_force,
        mu=mu,
        facets=facets,
        solver=solver,
        hand_torque_limit=hand_torque_limit,
    )
