"""The force QP's backends: daqp (the default, called directly) against the others through qpsolvers, on a
closed form and on random contact sets."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from conftest import assert_balanced as _assert_balanced, plank_pivot as _plank_pivot
from mjcplan.contact.contacts import ContactSet
from mjcplan.scene import GRAVITY
from mjcplan.contact.statics import solve_hand_force

PAYLOAD_FORCE = 3.5 * GRAVITY

@pytest.mark.parametrize("solver", ["daqp", "proxqp", "osqp", "clarabel"])
def test_plank_held_horizontally_at_far_edge_needs_half_weight(solver):
    mass = 2.0
    contacts, com, hand = _plank_pivot(0.0)
    result = solve_hand_force(mass, com, contacts, hand, PAYLOAD_FORCE, solver=solver)
    _assert_balanced(result)
    np.testing.assert_allclose(result.hand_force, [0, 0, mass * GRAVITY / 2], atol=1e-6)


def _in_cone(force, normal, mu, tol):
    normal_part = force @ normal
    tangential = np.linalg.norm(force - normal_part * normal)
    return normal_part >= -tol and tangential <= mu * normal_part + tol


@settings(max_examples=150, deadline=None)
@given(
    n=st.integers(0, 6),
    mass=st.floats(0.2, 8.0),
    mu=st.floats(0.1, 1.0),
    seed=st.integers(0, 2**31 - 1),
)
def test_property_random_contact_sets(n, mass, mu, seed):
    rng = np.random.default_rng(seed)
    points = rng.uniform(-0.5, 0.5, size=(n, 3)) * [1, 1, 0.2]
    normals = rng.normal(size=(n, 3)) + [0, 0, 2.0]
    contacts = ContactSet.from_points(points, normals) if n else ContactSet.empty()
    com = rng.uniform(-0.3, 0.3, size=3)
    hand = rng.uniform(-0.8, 0.8, size=3)
    result = solve_hand_force(mass, com, contacts, hand, PAYLOAD_FORCE, mu=mu)
    if result.feasible:
        assert result.force_residual < 1e-6 and result.moment_residual < 1e-6
        assert result.hand_force_norm <= PAYLOAD_FORCE + 1e-9
        for force, normal in zip(result.support_forces, contacts.normals):
            assert _in_cone(force, normal, mu, tol=1e-6 * max(1.0, mass * GRAVITY))
        # A second backend finds the same least hand force.
        other = solve_hand_force(mass, com, contacts, hand, PAYLOAD_FORCE, mu=mu, solver="clarabel")
        assert other.feasible
        assert other.hand_force_norm == pytest.approx(result.hand_force_norm, abs=1e-5)
    else:
        other = solve_hand_force(mass, com, contacts, hand, PAYLOAD_FORCE, mu=mu, solver="clarabel")
        assert not other.feasible, f"daqp: {result.reason}; clarabel found {other.hand_force_norm} N"


def test_solve_qp_finds_the_least_hand_force_of_a_hand_made_problem_with_every_backend():
    """x = (F_h, λ1, λ2): F_h + λ1 e1 + λ2 e2 = (0, 0, w), λ ≥ 0, least |F_h|² (ε on λ). Two friction edges
    e = (±0.3, 0, 1) can carry any upward load alone (F_h = 0, λ = w/2 each); a downward load they cannot pull,
    so the hand takes all of it. The Hessian is the same cached diag(1, 1, 1, ε, ε) for every call of a size."""
    from mjcplan.contact.qp import REGULARISER, qp_hessian, qp_linear_and_bounds, solve_qp

    nvar, nlam = 5, 2
    P = qp_hessian(nvar)
    np.testing.assert_array_equal(np.diag(P), [1.0, 1.0, 1.0, REGULARISER, REGULARISER])
    assert qp_hessian(nvar) is P
    q, lb, ub = qp_linear_and_bounds(nvar, nlam)
    np.testing.assert_array_equal(lb, [-np.inf, -np.inf, -np.inf, 0.0, 0.0])
    A = np.array([[1.0, 0, 0, 0.3, -0.3], [0, 1.0, 0, 0, 0], [0, 0, 1.0, 1.0, 1.0]])
    G = np.zeros((0, nvar))
    for solver in ("daqp", "clarabel", "osqp"):
        up = solve_qp(P, q, A, A, np.array([0.0, 0.0, 10.0]), G, lb, ub, nvar, nlam, solver)
        np.testing.assert_allclose(up, [0, 0, 0, 5.0, 5.0], atol=1e-5, err_msg=solver)
        down = solve_qp(P, q, A, A, np.array([0.0, 0.0, -10.0]), G, lb, ub, nvar, nlam, solver)
        np.testing.assert_allclose(down, [0, 0, -10.0, 0, 0], atol=1e-5, err_msg=solver)
