"""The force QP against closed forms, and a property test across backends."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import mjcplan
from mjcplan.contacts import ContactSet
from mjcplan.crust import classify
from mjcplan.scene import GRAVITY
from mjcplan.statics import NO_EQUILIBRIUM, OVER_PAYLOAD, min_hand_force, solve_hand_force

PAYLOAD_FORCE = 3.5 * GRAVITY


def _assert_balanced(result, tol=1e-6):
    assert result.feasible, result.reason
    assert result.force_residual < tol and result.moment_residual < tol


def test_tatami_flat_on_table_needs_no_hand_force(scenes):
    scene = scenes["tatami_flip"]
    state = classify(scene, scene.start_pose, 0.01)
    result = min_hand_force(scene, scene.start_pose, state.contacts, hand_point=[-0.4, 0.45, 0.77])
    _assert_balanced(result)
    assert result.hand_force_norm < 1e-6
    # The table carries the whole weight.
    assert result.support_forces[:, 2].sum() == pytest.approx(scene.object.weight, rel=1e-9)


def test_no_contacts_hand_carries_the_weight():
    mass = 2.5
    com = np.array([0.1, 0.2, 0.8])
    result = solve_hand_force(mass, com, ContactSet.empty(), com, PAYLOAD_FORCE)
    _assert_balanced(result)
    np.testing.assert_allclose(result.hand_force, [0, 0, mass * GRAVITY], atol=1e-9)


def test_no_contacts_cabinet_exceeds_payload(scenes):
    from mjcplan.poses import transform_points

    scene = scenes["cabinet_upright"]
    com = transform_points(scene.start_pose, scene.object.com[None, :])[0]  # the open box's CoM is off-centre
    result = min_hand_force(scene, scene.start_pose, ContactSet.empty(), com)
    assert not result.feasible
    assert OVER_PAYLOAD in result.reason
    assert result.hand_force_norm == pytest.approx(5.5 * GRAVITY, rel=1e-6)


def test_no_contacts_off_centre_point_force_has_no_equilibrium():
    com = np.zeros(3)
    result = solve_hand_force(1.0, com, ContactSet.empty(), np.array([0.3, 0, 0]), PAYLOAD_FORCE)
    assert not result.feasible and result.reason == NO_EQUILIBRIUM
    # With a bounded hand torque the same grasp holds it: τ = r × F = 0.3 m * m g.
    held = solve_hand_force(1.0, com, ContactSet.empty(), np.array([0.3, 0, 0]), PAYLOAD_FORCE, hand_torque_limit=5.0)
    _assert_balanced(held)
    assert abs(held.hand_torque[1]) == pytest.approx(0.3 * GRAVITY, rel=1e-6)
    weak = solve_hand_force(1.0, com, ContactSet.empty(), np.array([0.3, 0, 0]), PAYLOAD_FORCE, hand_torque_limit=1.0)
    assert not weak.feasible


def _plank_pivot(theta, length=1.0):
    """A zero-thickness plank of ``length`` pivoting on its edge x = 0 (two contacts y = ±0.2), raised by theta."""
    direction = np.array([np.cos(theta), 0.0, np.sin(theta)])
    contacts = ContactSet.from_points([[0, -0.2, 0], [0, 0.2, 0]], [[0, 0, 1], [0, 0, 1]])
    return contacts, 0.5 * length * direction, length * direction


@pytest.mark.parametrize("solver", ["daqp", "proxqp", "osqp", "clarabel"])
def test_plank_held_horizontally_at_far_edge_needs_half_weight(solver):
    mass = 2.0
    contacts, com, hand = _plank_pivot(0.0)
    result = solve_hand_force(mass, com, contacts, hand, PAYLOAD_FORCE, solver=solver)
    _assert_balanced(result)
    np.testing.assert_allclose(result.hand_force, [0, 0, mass * GRAVITY / 2], atol=1e-6)


@pytest.mark.parametrize("degrees", [15, 30, 45])
def test_plank_held_at_angle_matches_moment_balance(degrees):
    theta = np.radians(degrees)
    mass = 2.0
    contacts, com, hand = _plank_pivot(theta)
    result = solve_hand_force(mass, com, contacts, hand, PAYLOAD_FORCE)
    _assert_balanced(result)
    # Least force: perpendicular to the plank, |F| = m g cos(theta) / 2.
    assert result.hand_force_norm == pytest.approx(mass * GRAVITY * np.cos(theta) / 2, rel=1e-6)
    np.testing.assert_allclose(result.hand_force / result.hand_force_norm, [-np.sin(theta), 0, np.cos(theta)], atol=1e-6)


def _leaning_plank(alpha, edge_at, length=1.0):
    """Foot on the floor at the origin, leaning at alpha on an edge ``edge_at`` along it (normal ⟂ plank)."""
    u = np.array([np.cos(alpha), 0.0, np.sin(alpha)])
    n_edge = np.array([-np.sin(alpha), 0.0, np.cos(alpha)])
    points = [[0, -0.2, 0], [0, 0.2, 0], edge_at * u + [0, -0.2, 0], edge_at * u + [0, 0.2, 0]]
    normals = [[0, 0, 1], [0, 0, 1], n_edge, n_edge]
    return ContactSet.from_points(points, normals), 0.5 * length * u


def test_leaning_plank_friction_threshold():
    """Unassisted (hand force ~0): stands iff mu/(1+mu^2) >= k, k = (c/d) sin(a) cos(a)."""
    alpha, edge_at = np.radians(30), 0.8
    contacts, com = _leaning_plank(alpha, edge_at)
    k = (0.5 / edge_at) * np.sin(alpha) * np.cos(alpha)
    mu_star = (1 - np.sqrt(1 - 4 * k * k)) / (2 * k)
    assert 0.2 < mu_star < 0.4
    no_hand = 1e-6  # N: the hand may not help
    above = solve_hand_force(3.0, com, contacts, com, no_hand, mu=mu_star * 1.02)
    _assert_balanced(above)
    below = solve_hand_force(3.0, com, contacts, com, no_hand, mu=mu_star * 0.98)
    assert not below.feasible and OVER_PAYLOAD in below.reason


def test_unknown_solver_and_bad_mu():
    with pytest.raises(mjcplan.ParameterError, match="not installed"):
        solve_hand_force(1.0, np.zeros(3), ContactSet.empty(), np.zeros(3), 10.0, solver="nope")
    with pytest.raises(mjcplan.ParameterError, match="friction"):
        solve_hand_force(1.0, np.zeros(3), ContactSet.empty(), np.zeros(3), 10.0, mu=-1)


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


def test_sliding_contacts_take_kinetic_friction():
    """A box pushed along the floor at its CoM. Kinetic friction is mu N, and the least push also lifts a
    little to lower N: F = m g (mu, 0, mu^2) / (1 + mu^2), |F| = mu m g / sqrt(1 + mu^2)."""
    mass, mu = 4.0, 0.5
    points = [[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]]
    contacts = ContactSet.from_points(points, [[0, 0, 1]] * 4)
    com = np.array([0.0, 0.0, 0.1])
    static = solve_hand_force(mass, com, contacts, com, PAYLOAD_FORCE, mu=mu)
    assert static.hand_force_norm < 1e-6  # the paper's static QP: resting, no push needed
    slip = np.tile([1.0, 0.0, 0.0], (4, 1))
    sliding = solve_hand_force(mass, com, contacts, com, PAYLOAD_FORCE, mu=mu, sliding_directions=slip)
    _assert_balanced(sliding)
    weight = mass * GRAVITY
    np.testing.assert_allclose(sliding.hand_force, [mu * weight / (1 + mu**2), 0, mu**2 * weight / (1 + mu**2)], atol=1e-6)
    # Every sliding contact's force lies on the kinetic edge: tangential = mu * normal, against the slip.
    for force in sliding.support_forces:
        assert force[0] == pytest.approx(-mu * force[2], abs=1e-6)
