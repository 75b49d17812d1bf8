"""The force QP's solver plumbing: the matrices in the layout daqp takes (the grasp QP's constraint matrix
one per thread and grasp, filled in place; the bounds one per right-hand side), the direct daqp call, its
proximal-point retry, the proxqp fallback, and any other backend through qpsolvers. The problem itself
is stated in :mod:`mjcplan.contact.statics`."""

from __future__ import annotations

import functools
import threading

import daqp
import numpy as np
import qpsolvers
import scipy.sparse

from mjcplan.contact.grasp_wrench import PAD_VARIABLES, GraspWrenchModel, grasp_rows

REGULARISER = 1e-9
# Backends that want sparse matrices, and tolerances tight enough for the 1e-6 N residual we check.
# With a nearly singular Hessian (ε = 1e-9) plain daqp can report a feasible problem as infeasible (seen
# on a plank held at 30°). Then we ask again in daqp's proximal-point mode, which is robust but stops at
# about 1e-5 N, so it is only the fallback. daqp is called directly (_solve_daqp), the others through qpsolvers.
RETRY_OPTIONS = {"daqp": {"eps_prox": 1e-6}}
# When the retry cycles too (about 1 call in 1000 where the first try said infeasible, on the RRT's force
# checks with the grasp limit), proxqp (already a dependency) decides; its answer is held
# to the same residual checks.
DAQP_INFEASIBLE = -1
FALLBACK_SOLVER = "proxqp"
SPARSE_SOLVERS = {"osqp", "clarabel", "scs", "highs", "piqp", "qpalm"}
SOLVER_OPTIONS = {
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0},
    "osqp": {"eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True, "max_iter": 100000},
    "clarabel": {"tol_feas": 1e-10, "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10},
}


@functools.lru_cache(maxsize=256)
def qp_hessian(nvar: int) -> np.ndarray:
    """diag(1, 1, 1, ε ... ε): the objective's Hessian, the same for every call of a size. Shared between
    calls, so never modified (daqp needs a writable buffer, so it is not frozen)."""
    diagonal = np.full(nvar, REGULARISER)
    diagonal[0:3] = 1.0
    return np.diag(diagonal)


@functools.lru_cache(maxsize=256)
def qp_linear_and_bounds(nvar: int, nlam: int):
    """q = 0 and the bounds: λ ≥ 0, pad normals N_c ≥ 0, F_h and shears free. Shared, never modified."""
    lb = np.full(nvar, -np.inf)
    ub = np.full(nvar, np.inf)
    lb[3 : 3 + nlam] = 0.0
    lb[3 + nlam :: PAD_VARIABLES] = 0.0  # empty without pads
    return np.zeros(nvar), lb, ub


_BUFFERS = threading.local()
MAX_BUFFERS = 64  # per thread


def grasp_buffer(grasp: GraspWrenchModel, nlam: int) -> np.ndarray:
    """This thread's constraint matrix for the grasp and ``nlam`` support edges, its constant parts from
    :func:`grasp_rows`: every check overwrites all of the rest (forces, moments, the rotated pad map), so
    it is filled in place instead of copying 25 kB a call. One per thread: daqp releases the GIL."""
    cache = getattr(_BUFFERS, "rows", None)
    if cache is None:
        cache = _BUFFERS.rows = {}
    rows = cache.get((grasp, nlam))
    if rows is None:
        if len(cache) >= MAX_BUFFERS:
            cache.clear()
        rows = cache[grasp, nlam] = grasp_rows(grasp, nlam)[0].copy()
    return rows


@functools.lru_cache(maxsize=256)
def grasp_rhs(weight: float, grip_force: float) -> np.ndarray:
    """The grasp QP's equality right-hand side: the weight (row 2) and the grip 2F (row 9). Shared, never
    modified."""
    b = np.zeros(10)
    b[2], b[9] = weight, 2.0 * grip_force
    return b


@functools.lru_cache(maxsize=256)
def _daqp_bounds(nvar: int, nlam: int, neq: int, nineq: int):
    """daqp's ``bupper``/``blower``/``sense`` for the layout: the variable bounds, then the equality rows
    (their values filled per call), then the inequalities ``≤ 0``. Shared, never modified."""
    _, lb, ub = qp_linear_and_bounds(nvar, nlam)
    upper = np.concatenate([np.minimum(ub, 1e30), np.zeros(neq + nineq)])
    lower = np.concatenate([np.maximum(lb, -1e30), np.zeros(neq), np.full(nineq, -1e30)])
    sense = np.zeros(len(upper), dtype=np.intc)
    sense[nvar : nvar + neq] = 5  # equality
    return upper, lower, sense


@functools.lru_cache(maxsize=256)
def _daqp_limits(nvar: int, nlam: int, nineq: int, b: bytes):
    """:func:`_daqp_bounds` with the equality rows' values ``b`` (float64 bytes) filled in: the right-hand
    side is the object's weight and the grip, the same for every check of a plan. Shared, never modified
    (daqp does not write to its inputs)."""
    values = np.frombuffer(b)
    upper, lower, sense = _daqp_bounds(nvar, nlam, len(values), nineq)
    upper, lower = upper.copy(), lower.copy()
    upper[nvar : nvar + len(values)] = values
    lower[nvar : nvar + len(values)] = values
    return upper, lower, sense


def _solve_daqp(P, q, rows, b, nvar, nlam, **settings):
    """daqp called directly (qpsolvers' wrapper rebuilds these arrays on every call: about 30 µs).
    Returns the solution or None, and daqp's exit flag (1 optimal, −1 infeasible, −2 cycling, ...)."""
    upper, lower, sense = _daqp_limits(nvar, nlam, len(rows) - len(b), np.asarray(b, dtype=float).tobytes())
    x, _, exitflag, _ = daqp.solve(P, q, rows, upper, lower, sense, **settings)
    return (x if exitflag > 0 else None), exitflag


def solve_qp(P, q, rows, A, b, G, lb, ub, nvar, nlam, solver):
    """x, or None when infeasible or undecided."""
    if solver != "daqp":
        return _solve_qpsolvers(P, q, A, b, G, lb, ub, solver)
    x, _ = _solve_daqp(P, q, rows, b, nvar, nlam)
    if x is None:
        x, exitflag = _solve_daqp(P, q, rows, b, nvar, nlam, **RETRY_OPTIONS["daqp"])
        # Cycled or gave up: no verdict, ask another backend. proxsuite is a test extra, not a run-time
        # dependency: without it the undecided problem counts as infeasible (the conservative answer).
        if x is None and exitflag != DAQP_INFEASIBLE and FALLBACK_SOLVER in qpsolvers.available_solvers:
            x = _solve_qpsolvers(P, q, A, b, G, lb, ub, FALLBACK_SOLVER)
    return x


def _solve_qpsolvers(P, q, A, b, G, lb, ub, solver):
    """Any other backend, through qpsolvers, on private (and, where wanted, sparse) copies."""
    P, q, A, b, lb, ub = P.copy(), q.copy(), A.copy(), b.copy(), lb.copy(), ub.copy()
    G, h = (G.copy(), np.zeros(len(G))) if len(G) else (None, None)
    if solver in SPARSE_SOLVERS:
        P, A = scipy.sparse.csc_matrix(P), scipy.sparse.csc_matrix(A)
        G = None if G is None else scipy.sparse.csc_matrix(G)
    problem = qpsolvers.Problem(P, q, G, h, A, b, lb, ub)
    solution = qpsolvers.solve_problem(problem, solver=solver, **SOLVER_OPTIONS.get(solver, {}))
    return solution.x if solution.found else None

