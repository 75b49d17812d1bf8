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
                (without a grasp model the hand is the paper's point force at the TCP r_h: τ_h = 0)

**Support pyramids.** Each is written by its k edges, ``e_j = n + μ (cos φ_j t1 + sin φ_j t2)`` for
φ_j = 2πj/k, which lie on the cone, so the pyramid is inscribed (every pyramid force is a cone force); a
support force is ``f_i = Σ_j λ_ij e_j`` with λ ≥ 0. The payload bound ‖F_h‖ ≤ payload·g of the paper is
checked on the optimum: the objective *is* ‖F_h‖², so if the least hand force exceeds the payload no
admissible one exists. ε = 1e-9 makes the Hessian positive definite for solvers that need it; it changes
the optimal hand force by far less than the 1e-6 N residual we accept.

**The grasp** (:class:`~mjcplan.contact.grasp_wrench.GraspWrenchModel`, docs/design.md §6): the pads'
corner forces, in the TCP frame, limited by the grip force and the pads' friction; see that module.

**Infeasibility.** With a point force, an infeasible QP is ``NO_EQUILIBRIUM``; with a grasp model (a free
hand wrench always balances) the grip is the limit, ``GRASP_LIMIT``; above the payload ``OVER_PAYLOAD``.

**Speed.** The pads are written by their facets, not by edges as the supports are. daqp is a dual
active-set method: it starts from the equality-constrained optimum and adds one violated constraint per
iteration. In edge form nearly every pad λ ends at zero (a vertex of the grasp polytope); in facet form
the uniform squeeze with no shear is interior and only the facets that bind enter (the component
benchmark's 2-contact problems: 43 iterations instead of 75). An infeasible check costs about twice a
feasible one: the proximal retry below. Around daqp, which is most of a check, the Python is a few
whole-array steps: the grasp QP's constraint matrix is filled in place (one per thread and grasp), its
bounds are cached per right-hand side, a contact set's frames and friction edges are kept by its
normals (which repeat from check to check), a few contacts' moments are computed in floats, and the
support, pad and corner forces only when read. Each step computes the same IEEE operations in the same
order as the plain formulas, so every result is bit for bit what they give. Per task, over one plan's
checks, against the time inside daqp: ``python -m benchmarks.components --only node``.

**Sliding contacts.** The paper's QP is static: every support force may lie anywhere in its cone. A contact
that slides (the tatami pushed along the table) has kinetic friction instead, ``f = λ (n − μ ŝ)`` with
ŝ the slip direction of the object's material point: ``sliding_directions`` (one row per contact, zeros
for contacts that stick) replaces those contacts' pyramids by that single edge; where a face turns on its
support, its load splits as an elastic support shares it (:mod:`mjcplan.contact.pressure`). The pipeline
uses it for the hand force along the final path, which the motion stage and the replay then see.

The QP is solved by daqp, called directly, or by any backend :mod:`qpsolvers` has, by name. With a nearly
singular Hessian daqp can call a feasible problem infeasible; it is then asked again in its proximal-point
mode, and if that cycles instead of deciding, proxqp decides. A solution is accepted only if the
balance residuals, bounds and facets hold to ``RESIDUAL_TOLERANCE``: some backends fill ``x`` with
garbage on infeasible problems.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import qpsolvers

from mjcplan.contact.contacts import ContactSet, check_contacts
from mjcplan.contact.grasp_wrench import DEFAULT_FACETS, PAD_VARIABLES, GraspWrenchModel
from mjcplan.contact.pressure import with_pressure_rows
from mjcplan.contact.qp import grasp_buffer, grasp_rhs, qp_hessian, qp_linear_and_bounds, solve_qp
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
    ``support_forces`` (n, 3) are the environment's forces on the object; ``pad_normal_forces`` the left
    and right pad's normal forces (N), ``corner_forces`` the pads' 8 corner forces (TCP frame, left pad
    first; see :attr:`GraspWrenchModel.corners`); NaN for a point force. These three are computed from
    the QP's solution when first read: the planner, which checks thousands of poses, reads none of them."""

    feasible: bool
    hand_force: np.ndarray  # (3,)
    hand_torque: np.ndarray  # (3,), zero for a point force
    force_residual: float  # N
    moment_residual: float  # N m
    reason: str  # "" when feasible
    solver: str
    grasp_wrench: np.ndarray  # (6,)
    limit: str = ""  # what made it infeasible: LIMIT_PAYLOAD, LIMIT_GRASP or LIMIT_EQUILIBRIUM; "" when feasible
    # What the three lazy fields are computed from: (n,) when the QP found nothing, else (n, x, edges, grasp).
    solution: tuple = field(default=(0,), repr=False)

    @property
    def hand_force_norm(self) -> float:
        return float(np.linalg.norm(self.hand_force))

    @functools.cached_property
    def support_forces(self) -> np.ndarray:
        """(n, 3), environment on object."""
        if len(self.solution) == 1:
            return np.full((self.solution[0], 3), np.nan)
        n, x, edges, _ = self.solution
        if not n:
            return np.zeros((0, 3))
        facets = edges.shape[1]
        lam = np.clip(x[3 : 3 + n * facets], 0.0, None).reshape(n, facets)
        return np.matmul(lam[:, None, :], edges)[:, 0, :]

    @functools.cached_property
    def pad_normal_forces(self) -> np.ndarray:
        """(2,) N, left pad then right."""
        pad = self._pad()
        if pad is None:
            return np.full(2, np.nan)
        normal = pad[::PAD_VARIABLES]
        return np.array([normal[:4].sum(), normal[4:].sum()])

    @functools.cached_property
    def corner_forces(self) -> np.ndarray:
        """(8, 3), TCP frame."""
        pad = self._pad()
        return np.full((8, 3), np.nan) if pad is None else self.solution[3].corner_forces(pad)

    def _pad(self):
        if len(self.solution) == 1 or self.solution[3] is None:
            return None
        n, x, edges, _ = self.solution
        return x[3 + n * (0 if edges is None else edges.shape[1]) :]


@functools.lru_cache(maxsize=64)
def _edge_template(mu: float, facets: int) -> np.ndarray:
    """(k, 3) pyramid edges in a contact frame whose third axis is the normal."""
    phi = 2.0 * np.pi * np.arange(facets) / facets
    return np.column_stack([mu * np.cos(phi), mu * np.sin(phi), np.ones(facets)])


# Up to this many contacts the frames (and moments) are computed in plain floats, beyond it with whole-array
# numpy: the same IEEE operations in the same order either way (bit-identical), numpy's ~1-2 µs a call
# against Python's ~1-3 µs a contact.
SCALAR_FRAMES, SCALAR_MOMENTS = 12, 6
# A contact set's frames and friction edges depend on its normals alone, which repeat from check to check
# (a box on the floor: the same (0, 0, 1) at every pose): they are kept, by the normals' bytes.
MAX_FRAMES = 1024
_FRAMES: dict = {}


def _frames_and_edges(normals: np.ndarray, template: np.ndarray, mu: float, facets: int):
    """(frames (n, 3, 3), the same as one flat list of floats, the pyramid edges (n, k, 3)), shared and
    read-only. A frame's rows are (t1, t2, n); the tangents use the branch-free basis of Duff et al.,
    "Building an Orthonormal Basis, Revisited" (JCGT 2017)."""
    key = (normals.tobytes(), mu, facets)
    kept = _FRAMES.get(key)
    if kept is None:
        frames = _frames_scalar(normals.tolist()) if len(normals) <= SCALAR_FRAMES else _frames_numpy(normals)
        edges = np.matmul(template, frames)  # (n, k, 3)
        frames.flags.writeable = edges.flags.writeable = False
        if len(_FRAMES) >= MAX_FRAMES:
            _FRAMES.clear()
        kept = _FRAMES[key] = (frames, frames.ravel().tolist(), edges)
    return kept


def _frames_numpy(normals: np.ndarray) -> np.ndarray:
    """The frames on whole columns at once (as few numpy calls as the expressions allow)."""
    x, y, z = normals.T
    sign = (z >= 0.0) * 2.0 - 1.0  # 1 or -1, exactly
    a = -1.0 / (sign + z)
    b = x * y * a
    rows = [1.0 + sign * x * x * a, sign * b, -sign * x, b, sign + y * y * a, -y, x, y, z]
    return np.array(rows).T.reshape(len(normals), 3, 3)


def _frames_scalar(normals: list) -> np.ndarray:
    """The frames of a few contacts, in Python floats (the same expressions, term by term)."""
    frames = []
    for x, y, z in normals:
        sign = 1.0 if z >= 0.0 else -1.0
        a = -1.0 / (sign + z)
        b = x * y * a
        frames += (1.0 + sign * x * x * a, sign * b, -sign * x, b, sign + y * y * a, -y, x, y, z)
    return np.array(frames).reshape(len(normals), 3, 3)


def _moments_scalar(frames: list, arms: list) -> np.ndarray:
    """``arm × row`` for every frame row (n, 3, 3), in Python floats: ``_cross`` term by term."""
    moments = []
    for i, (rx, ry, rz) in enumerate(arms):
        ax, ay, az, bx, by, bz, cx, cy, cz = frames[9 * i : 9 * i + 9]
        moments += (ry * az - rz * ay, rz * ax - rx * az, rx * ay - ry * ax, ry * bz - rz * by, rz * bx - rx * bz,
                    rx * by - ry * bx, ry * cz - rz * cy, rz * cx - rx * cz, rx * cy - ry * cx)
    return np.array(moments).reshape(len(arms), 3, 3)


_ROLL1, _ROLL2 = np.array([1, 2, 0]), np.array([2, 0, 1])  # a × b = a[1,2,0] b[2,0,1] − a[2,0,1] b[1,2,0]


def _support_columns(contacts: ContactSet, com: np.ndarray, mu: float, facets: int, sliding_directions):
    """The supports' edges (n, k, 3) and their force and moment-about-c columns (3, nk) each."""
    n = len(contacts)
    template = _edge_template(mu, facets)
    arms = contacts.points - com
    frames, frame_values, edges = _frames_and_edges(contacts.normals, template, mu, facets)
    if sliding_directions is not None:
        slipping = np.add.reduce(sliding_directions * sliding_directions, axis=1) > 0  # norm > 0, as norm computes it
        kinetic = contacts.normals - mu * sliding_directions  # used where slipping
        edges = np.where(slipping[:, None, None], kinetic[:, None, :], edges)  # a sliding contact: one edge, k times
        moments = _cross(arms[:, None, :], edges)
    else:
        arm_moments = (_moments_scalar(frame_values, arms.tolist()) if n <= SCALAR_MOMENTS
                       else _cross(arms[:, None, :], frames))
        moments = np.matmul(template, arm_moments)
    return edges, edges.reshape(n * facets, 3).T, moments.reshape(n * facets, 3).T


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` for 3-vectors broadcast against each other, term by term as numpy computes it
    (a1 b2 − a2 b1, ...) in seven whole-array steps instead of its general machinery (about 15 µs)."""
    return a.take(_ROLL1, axis=-1) * b.take(_ROLL2, axis=-1) - a.take(_ROLL2, axis=-1) * b.take(_ROLL1, axis=-1)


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
    rows, b = with_pressure_rows(rows, b, contacts, sliding_directions, facets)  # a turning face's load split
    nvar = rows.shape[1]
    A, G = rows[: len(b)], rows[len(b) :]  # equalities; the pads' facet inequalities G x ≤ 0
    P = qp_hessian(nvar)
    q, lb, ub = qp_linear_and_bounds(nvar, nlam)
    x = solve_qp(P, q, rows, A, b, G, lb, ub, nvar, nlam, solver)
    infeasible = NO_EQUILIBRIUM if grasp is None else GRASP_LIMIT
    if x is None:
        return _infeasible(n, infeasible, solver)
    values = x.tolist()
    if not math.isfinite(sum(values)) and not np.isfinite(x).all():  # a finite sum: every value finite
        return _infeasible(n, infeasible, solver)
    force_res, moment_res = _residuals(A @ x - b)
    # daqp meets bounds and inequalities to its primal tolerance (1e-6): a pad's N_c of −3e-9 N was seen.
    bounded = values[3 : 3 + nlam] + values[3 + nlam :: PAD_VARIABLES]  # λ ≥ 0, the pads' N_c ≥ 0
    bounds_ok = ((not bounded or min(bounded) >= -RESIDUAL_TOLERANCE)
                 and (not len(G) or _largest(G @ x) <= RESIDUAL_TOLERANCE))
    if force_res > RESIDUAL_TOLERANCE or moment_res > RESIDUAL_TOLERANCE or not bounds_ok:
        return _infeasible(n, infeasible, solver)
    hand = x[0:3].copy()
    if grasp is None:
        wrench = np.concatenate([hand if tcp_rotation is None else np.asarray(tcp_rotation).T @ hand, np.zeros(3)])
        torque = np.zeros(3)
    else:
        wrench = grasp.wrench_map @ x[3 + nlam :]
        torque = np.asarray(tcp_rotation, dtype=float) @ wrench[3:]
    norm = math.sqrt(float(hand @ hand))
    reason = f"{OVER_PAYLOAD}: {norm:.1f} N > {max_hand_force:.1f} N" if norm > max_hand_force else ""
    return HandForceResult(not reason, hand, torque, force_res, moment_res, reason, solver, wrench,
                           LIMIT_PAYLOAD if reason else "", (n, x, edges, grasp))


def _largest(values: np.ndarray) -> float:
    """``float(values.max())`` in floats (NaN where numpy's max gives it)."""
    values = values.tolist()
    return math.nan if math.isnan(sum(values)) else max(values)


def _residuals(residual: np.ndarray) -> tuple[float, float]:
    """The largest |force| (rows 0-2 and, with a grasp, 6-) and |moment| (rows 3-5) balance residuals, in
    floats (numpy's abs and max on slices cost about 1 µs a call each); NaN where numpy's max would give it."""
    values = residual.tolist()
    force, moment = values[0:3] + values[6:], values[3:6]
    return (math.nan if math.isnan(sum(force)) else max(map(abs, force)),
            math.nan if math.isnan(sum(moment)) else max(map(abs, moment)))


def _check_parameters(mu, facets, solver, grasp, tcp_rotation) -> None:
    if mu < 0 or not math.isfinite(mu):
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
    rx, ry, rz = (hand_point - com).tolist()
    if grasp is None:
        rows = np.zeros((6, nvar))
        rows[0, 0] = rows[1, 1] = rows[2, 2] = 1.0
        b = np.array([0.0, 0.0, weight, 0.0, 0.0, 0.0])
    else:
        rows, b = grasp_buffer(grasp, nlam), grasp_rhs(weight, grasp.grip_force)
        rotated = np.asarray(tcp_rotation, dtype=float) @ grasp.torque_force_map
        npad = 8 * PAD_VARIABLES
        rows[3:6, 3 + nlam :] = rotated[:, :npad]
        np.negative(rotated[:, npad:], out=rows[6:9, 3 + nlam :])
    # The lever (r_h − c)× in rows 3-5, columns 0-2 (its diagonal stays 0), one number at a time: a nested
    # tuple assigned as a block costs 3 µs.
    rows[3, 1], rows[3, 2], rows[4, 0], rows[4, 2], rows[5, 0], rows[5, 1] = -rz, ry, rz, -rx, -ry, rx
    edges = None
    if n:
        edges, force_columns, moment_columns = _support_columns(contacts, com, mu, facets, sliding_directions)
        rows[0:3, 3 : 3 + nlam] = force_columns
        rows[3:6, 3 : 3 + nlam] = moment_columns
    return rows, b, edges


def _infeasible(n: int, reason: str, solver: str) -> HandForceResult:
    nan3 = np.full(3, np.nan)
    return HandForceResult(False, nan3, nan3, np.inf, np.inf, reason, solver, np.full(6, np.nan),
                           LIMIT_GRASP if reason == GRASP_LIMIT else LIMIT_EQUILIBRIUM, (n,))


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
    grip_margin: float = 1.0,
) -> HandForceResult:
    """The force QP for the scene's object at ``pose`` with ``contacts``; ``sliding_directions`` (n, 3)
    gives contacts that slide kinetic friction (see :func:`solve_hand_force`), ``grip_margin`` the grip's share (§12).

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
        grasp = GraspWrenchModel.from_scene(scene, grasp_width, grasp_depth, facets, grasp_in_object).at_margin(grip_margin)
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
