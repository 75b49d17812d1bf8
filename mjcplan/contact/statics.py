"""The force QP: the least hand force that holds the object with the environment's support (paper eq. 2),
with the hand's wrench limited to what the parallel grip can transmit by friction.

Variables: the hand force F_h (3), one support force f_i (3) per contact and, with a grasp model, the
forces of the gripper's pads. With G = m g the object's weight applied at its centre of mass c, and
moments taken about c::

    minimise    ‖F_h‖² + ε (Σ‖f_i‖² + ‖pad forces‖²)
    subject to  F_h + Σ f_i + G = 0                               (force balance; the paper omits F_h, it belongs)
                (r_h − c) × F_h + τ_h + Σ (r_i − c) × f_i = 0     (moment balance about c: G has no moment)
                f_i in the friction pyramid of contact i          (k facets, inscribed in the cone of μ)
                (F_h, τ_h) what two pads squeezed at the grip force transmit   (the grasp model, below)

Without a grasp model the hand is the paper's point force at the TCP r_h: τ_h = 0.

**Support pyramids.** Each is written by its k edges, ``e_j = n + μ (cos φ_j t1 + sin φ_j t2)`` for
φ_j = 2πj/k, which lie on the cone, so the pyramid is inscribed (every pyramid force is a cone force); a
support force is ``f_i = Σ_j λ_ij e_j`` with λ ≥ 0. The payload bound ‖F_h‖ ≤ payload·g of the paper is
checked on the optimum: the objective *is* ‖F_h‖², so if the least hand force exceeds the payload no
admissible one exists. ε = 1e-9 makes the Hessian positive definite for solvers that need it; it changes
the optimal hand force by far less than the 1e-6 N residual we accept.

**The grasp** (:class:`~mjcplan.contact.grasp_wrench.GraspWrenchModel`, docs/design.md §6): the pads'
corner forces, in the TCP frame, limited by the grip force and the pads' friction; see that module.

**Infeasibility.** With a point force, an infeasible QP is ``NO_EQUILIBRIUM``. A free hand wrench always
balances (the hand alone can carry the weight), so with a grasp model an infeasible QP always means the
grip is the limit: ``GRASP_LIMIT``. A least hand force above the payload is ``OVER_PAYLOAD``.

**Speed.** The pads are written by their facets, not by edges as the supports are. daqp is a dual
active-set method: it starts from the equality-constrained optimum and adds one violated constraint per
iteration. In edge form nearly every pad λ ends at zero (a vertex of the grasp polytope); in facet form
the uniform squeeze with no shear is interior and only the facets that bind enter (the component
benchmark's 2-contact problems: 43 iterations instead of 75). Measured with ``python -m
benchmarks.components --only qp`` (2 shared cores): 125-230 µs median for 2-16 contacts, against 70-95 µs
for the point force; on the RRT's own checks (mostly 1-2 contacts, 80 % of them beyond the grip on the
flip) about 170 µs. An infeasible check costs about twice a feasible one: the proximal retry below.

**Sliding contacts.** The paper's QP is static: every support force may lie anywhere in its cone. A contact
that slides (the tatami pushed along the table) has kinetic friction instead, ``f = λ (n − μ ŝ)`` with
ŝ the slip direction of the object's material point: ``sliding_directions`` (one row per contact, zeros
for contacts that stick) replaces those contacts' pyramids by that single edge. The pipeline uses it for
the hand force along the final path, which the motion stage's torque limit and the replay's
feed-forward then see.

The QP is solved by daqp, called directly, or by any backend :mod:`qpsolvers` has, by name. With a nearly
singular Hessian daqp can call a feasible problem infeasible; it is then asked again in its proximal-point
mode, and if that cycles instead of deciding, proxqp decides. A solution is accepted only if the
balance residuals, bounds and facets hold to ``RESIDUAL_TOLERANCE``: some backends fill ``x`` with
garbage on infeasible problems.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import qpsolvers

from mjcplan.contact.contacts import ContactSet, check_contacts
from mjcplan.contact.grasp_wrench import DEFAULT_FACETS, PAD_VARIABLES, GraspWrenchModel, grasp_rows
from mjcplan.contact.qp import qp_hessian, qp_linear_and_bounds, solve_qp
from mjcplan.errors import ParameterError, check_array, check_int, check_number, check_vector
from mjcplan.poses import as_pose, compose, rotation, transform_points
from mjcplan.scene import GRAVITY, Scene, require_scene

RESIDUAL_TOLERANCE = 1e-6
DEFAULT_FRICTION = 0.5  # the lab's value in a related heavy-plate paper (docs/design.md §5)
NO_EQUILIBRIUM = "no equilibrium: the contacts and a point force at the hand cannot balance the weight"
GRASP_LIMIT = "the grasp cannot transmit the wrench the balance needs"
# HandForceResult.limit: the kind of an infeasible result, for callers to decide on (never on the text).
LIMIT_PAYLOAD, LIMIT_GRASP, LIMIT_EQUILIBRIUM = "payload", "grasp", "equilibrium"
OVER_PAYLOAD = "needs more than the payload"


@dataclass(frozen=True, eq=False)
class HandForceResult:
    """Outcome of the force QP. ``hand_force`` is the force the hand applies to the object (N), at the
    TCP; ``hand_torque`` its moment about the TCP (N m), both in the world frame; ``grasp_wrench`` the
    same (force, torque) in the TCP frame (for a point force without ``tcp_rotation``, the world frame).
    ``pad_normal_forces`` are the left and right pad's normal forces (N), ``corner_forces`` the pads' 8
    corner forces (TCP frame, left pad first; see :attr:`GraspWrenchModel.corners`); NaN for a point force."""

    feasible: bool
    hand_force: np.ndarray  # (3,)
    support_forces: np.ndarray  # (n, 3), environment on object
    hand_torque: np.ndarray  # (3,), zero for a point force
    force_residual: float  # N
    moment_residual: float  # N m
    reason: str  # "" when feasible
    solver: str
    grasp_wrench: np.ndarray  # (6,)
    pad_normal_forces: np.ndarray  # (2,)
    corner_forces: np.ndarray  # (8, 3), NaN for a point force
    limit: str = ""  # what made it infeasible: LIMIT_PAYLOAD, LIMIT_GRASP or LIMIT_EQUILIBRIUM; "" when feasible

    @property
    def hand_force_norm(self) -> float:
        return float(np.linalg.norm(self.hand_force))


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


def _support_columns(contacts: ContactSet, com: np.ndarray, mu: float, facets: int, sliding_directions):
    """The supports' edges (n, k, 3) and their force and moment-about-c columns (3, nk) each."""
    n = len(contacts)
    template = _edge_template(mu, facets)
    arms = contacts.points - com
    frames, frame_moments = _contact_frames(contacts.normals, arms)
    edges = np.matmul(template, frames)  # (n, k, 3)
    if sliding_directions is not None:
        slipping = np.linalg.norm(sliding_directions, axis=1) > 0
        if np.any(slipping):
            kinetic = contacts.normals[slipping] - mu * sliding_directions[slipping]
            edges[slipping] = kinetic[:, None, :]  # every generator of a sliding contact is the same edge
        moments = np.cross(np.broadcast_to(arms[:, None, :], edges.shape), edges)
    else:
        moments = np.matmul(template, frame_moments)
    return edges, edges.reshape(n * facets, 3).T, moments.reshape(n * facets, 3).T


def solve_hand_force(
    mass: float,
    com: np.ndarray,
    contacts: ContactSet,
    hand_point: np.ndarray,
    max_hand_force: float,
    mu: float = DEFAULT_FRICTION,
    facets: int = DEFAULT_FACETS,
    solver: str = "daqp",
    gravity: float = GRAVITY,
    sliding_directions: np.ndarray | None = None,
    grasp: GraspWrenchModel | None = None,
    tcp_rotation: np.ndarray | None = None,
) -> HandForceResult:
    """The QP of the module docstring, for an object of ``mass`` with its CoM at ``com`` (world frame).

    ``hand_point`` is the TCP. With ``grasp`` the hand's wrench is limited to what the grip transmits;
    ``tcp_rotation`` (3, 3), world ← TCP, is then required. Without it the hand is a point force."""
    _check_parameters(mu, facets, solver, grasp, tcp_rotation)
    n = len(contacts)
    nlam = n * facets
    rows, b, edges = _equilibrium_rows(mass * gravity, com, contacts, hand_point, mu, facets, sliding_directions,
                                       grasp, tcp_rotation)
    nvar = rows.shape[1]
    A, G = rows[: len(b)], rows[len(b) :]  # equalities; the pads' facet inequalities G x ≤ 0
    P = qp_hessian(nvar)
    q, lb, ub = qp_linear_and_bounds(nvar, nlam)
    x = solve_qp(P, q, rows, A, b, G, lb, ub, nvar, nlam, solver)
    infeasible = NO_EQUILIBRIUM if grasp is None else GRASP_LIMIT
    if x is None or not np.isfinite(x).all():
        return _infeasible(n, infeasible, solver)
    residual = np.abs(A @ x - b)
    force_res = float(max(residual[0:3].max(), residual[6:].max(initial=0.0)))
    moment_res = float(residual[3:6].max())
    # daqp meets bounds and inequalities to its primal tolerance (1e-6): a pad's N_c of −3e-9 N was seen.
    bounds_ok = float((x - lb).min()) >= -RESIDUAL_TOLERANCE and (not len(G) or float((G @ x).max()) <= RESIDUAL_TOLERANCE)
    if force_res > RESIDUAL_TOLERANCE or moment_res > RESIDUAL_TOLERANCE or not bounds_ok:
        return _infeasible(n, infeasible, solver)
    hand = x[0:3].copy()
    lam = np.clip(x[3 : 3 + nlam], 0.0, None).reshape(n, facets)
    supports = np.matmul(lam[:, None, :], edges)[:, 0, :] if n else np.zeros((0, 3))
    if grasp is None:
        wrench = np.concatenate([hand if tcp_rotation is None else np.asarray(tcp_rotation).T @ hand, np.zeros(3)])
        torque, pads, corners = np.zeros(3), np.full(2, np.nan), np.full((8, 3), np.nan)
    else:
        pad = x[3 + nlam :]
        wrench = grasp.wrench_map @ pad
        torque = np.asarray(tcp_rotation, dtype=float) @ wrench[3:]
        normal = pad[::PAD_VARIABLES]
        pads = np.array([normal[:4].sum(), normal[4:].sum()])
        corners = grasp.corner_forces(pad)
    norm = math.sqrt(float(hand @ hand))
    reason = f"{OVER_PAYLOAD}: {norm:.1f} N > {max_hand_force:.1f} N" if norm > max_hand_force else ""
    return HandForceResult(not reason, hand, supports, torque, force_res, moment_res, reason, solver, wrench, pads, corners,
                           LIMIT_PAYLOAD if reason else "")


def _check_parameters(mu, facets, solver, grasp, tcp_rotation) -> None:
    if mu < 0 or not np.isfinite(mu):
        raise ParameterError(f"friction coefficient must be >= 0, got {mu}")
    if facets < 3:
        raise ParameterError(f"a friction pyramid needs at least 3 facets, got {facets}")
    if solver not in qpsolvers.available_solvers:
        raise ParameterError(f"QP solver '{solver}' is not installed; available: {', '.join(qpsolvers.available_solvers)}")
    if grasp is not None and tcp_rotation is None:
        raise ParameterError("a grasp model needs tcp_rotation, the (3, 3) rotation world <- TCP")


def _equilibrium_rows(weight, com, contacts, hand_point, mu, facets, sliding_directions, grasp, tcp_rotation):
    """(rows, b, friction edges): the equalities (force, moment, with a grasp the pads' wrench) and after
    them the pads' facet inequalities, over x = [F_h, λ (facets per contact), pad variables]."""
    n = len(contacts)
    nlam = n * facets
    nvar = 3 + nlam + (0 if grasp is None else 8 * PAD_VARIABLES)
    rx, ry, rz = hand_point - com
    lever = ((0.0, -rz, ry), (rz, 0.0, -rx), (-ry, rx, 0.0))
    if grasp is None:
        rows = np.zeros((6, nvar))
        rows[0, 0] = rows[1, 1] = rows[2, 2] = 1.0
        b = np.array([0.0, 0.0, weight, 0.0, 0.0, 0.0])
    else:
        rows, b = grasp_rows(grasp, nlam)
        rows, b = rows.copy(), b.copy()
        b[2] = weight
        R = np.asarray(tcp_rotation, dtype=float)
        rows[3:6, 3 + nlam :] = R @ grasp.wrench_map[3:]
        rows[6:9, 3 + nlam :] = -(R @ grasp.wrench_map[:3])
    rows[3:6, 0:3] = lever
    edges = None
    if n:
        edges, force_columns, moment_columns = _support_columns(contacts, com, mu, facets, sliding_directions)
        rows[0:3, 3 : 3 + nlam] = force_columns
        rows[3:6, 3 : 3 + nlam] = moment_columns
    return rows, b, edges


def _infeasible(n: int, reason: str, solver: str) -> HandForceResult:
    nan3 = np.full(3, np.nan)
    return HandForceResult(False, nan3, np.full((n, 3), np.nan), nan3, np.inf, np.inf, reason, solver,
                           np.full(6, np.nan), np.full(2, np.nan), np.full((8, 3), np.nan),
                           LIMIT_GRASP if reason == GRASP_LIMIT else LIMIT_EQUILIBRIUM)


def min_hand_force(
    scene: Scene,
    pose,
    contacts: ContactSet,
    hand_point=None,
    mu: float = DEFAULT_FRICTION,
    facets: int = DEFAULT_FACETS,
    solver: str = "daqp",
    *,
    grasp_in_object=None,
    grasp_width: float | None = None,
    grasp_depth: float | None = None,
    sliding_directions: np.ndarray | None = None,
) -> HandForceResult:
    """The force QP for the scene's object at ``pose`` with ``contacts``; ``sliding_directions`` (n, 3)
    gives contacts that slide kinetic friction (see :func:`solve_hand_force`).

    Either ``hand_point`` (world): the paper's point force there; or ``grasp_in_object`` (7,), the TCP
    pose in the object frame, with ``grasp_width`` (and optionally ``grasp_depth``, see
    :class:`GraspWrenchModel`): the scene's gripper holding the object there."""
    require_scene(scene, "min_hand_force()")  # the public inputs checked, each a one-line ParameterError
    pose, contacts = as_pose(pose), check_contacts(contacts)
    hand_point = None if hand_point is None else check_vector(hand_point, "hand_point")
    mu, facets = check_number(mu, "mu", 0.0), check_int(facets, "facets", 3)
    if not isinstance(solver, str):
        raise ParameterError(f"solver must be the name of a QP solver (e.g. 'daqp'), got {type(solver).__name__}")
    if sliding_directions is not None:
        sliding_directions = check_array(sliding_directions, "sliding_directions", (len(contacts), 3))
    com = transform_points(pose, scene.object.com[None, :])[0]
    grasp = tcp_rotation = None
    if grasp_in_object is not None:
        if hand_point is not None:
            raise ParameterError("give either hand_point (a point force) or grasp_in_object (the grip), not both")
        if grasp_width is None:
            raise ParameterError("grasp_in_object needs grasp_width, the width of material between the pads (m)")
        tcp = compose(pose, as_pose(grasp_in_object, name="grasp_in_object"))
        hand_point, tcp_rotation = tcp[:3], rotation(tcp).as_matrix()
        grasp = GraspWrenchModel.from_scene(scene, grasp_width, grasp_depth, facets)
    elif hand_point is None:
        raise ParameterError("min_hand_force needs hand_point (world) or grasp_in_object with grasp_width")
    return solve_hand_force(
        scene.object.mass,
        com,
        contacts,
        np.asarray(hand_point, dtype=float),
        scene.robot.max_hand_force,
        mu=mu,
        facets=facets,
        solver=solver,
        grasp=grasp,
        tcp_rotation=tcp_rotation,
        sliding_directions=sliding_directions,
    )
