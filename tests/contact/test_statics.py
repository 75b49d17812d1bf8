"""The force QP against closed forms: the paper's point force (no grasp model), kinetic friction, the
point-force mode under a TCP rotation, min_hand_force on a real scene (the grasp's wrench limit is
tests/contact/test_grasp_wrench.py's, the backends' cross-checks tests/contact/test_qp.py's)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mjcplan
from mjcplan.contact import grasp_wrench
from conftest import assert_balanced as _assert_balanced, plank_pivot as _plank_pivot
from mjcplan.contact.contacts import ContactSet
from mjcplan.contact.crust import classify
from mjcplan.grasping.probes import least_hand_force, probe_motions
from mjcplan.grasping.ranking import LazyCandidates
from mjcplan.scene import GRAVITY
from mjcplan.contact.statics import NO_EQUILIBRIUM, OVER_PAYLOAD, min_hand_force, solve_hand_force

PAYLOAD_FORCE = 3.5 * GRAVITY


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
    assert OVER_PAYLOAD in result.reason and result.limit == "payload"  # the kind callers decide on
    assert result.hand_force_norm == pytest.approx(5.5 * GRAVITY, rel=1e-6)


def test_no_contacts_off_centre_point_force_has_no_equilibrium():
    com = np.zeros(3)
    result = solve_hand_force(1.0, com, ContactSet.empty(), np.array([0.3, 0, 0]), PAYLOAD_FORCE)
    assert not result.feasible and result.reason == NO_EQUILIBRIUM
    np.testing.assert_array_equal(result.hand_torque, np.full(3, np.nan))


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


def test_point_force_mode_is_unchanged_by_a_rotation():
    """grasp=None is the paper's point force: a TCP rotation only re-expresses the wrench."""
    contacts, com, hand = _plank_pivot(np.radians(30))
    rotation = Rotation.from_rotvec([0.3, -0.2, 1.0]).as_matrix()
    plain = solve_hand_force(2.0, com, contacts, hand, PAYLOAD_FORCE)
    turned = solve_hand_force(2.0, com, contacts, hand, PAYLOAD_FORCE, tcp_rotation=rotation)
    np.testing.assert_array_equal(plain.hand_force, turned.hand_force)
    np.testing.assert_allclose(turned.grasp_wrench[:3], rotation.T @ plain.hand_force, atol=1e-12)
    np.testing.assert_array_equal(turned.hand_torque, np.zeros(3))
    assert np.isnan(turned.pad_normal_forces).all()


def test_min_hand_force_with_a_grasp(scenes):
    """The tatami flat on the table, gripped at its near short edge: nothing to hold, zero force; a grasp
    needs its width; hand point and grasp are exclusive."""
    scene = scenes["tatami_flip"]
    state = classify(scene, scene.start_pose, 0.01)
    grasp = mjcplan.candidate_grasps(scene)[0].grasp
    result = min_hand_force(scene, scene.start_pose, state.contacts, grasp_in_object=grasp.tcp_in_object,
                            grasp_width=grasp.width, grasp_depth=grasp.depth)
    _assert_balanced(result)
    assert result.hand_force_norm < 1e-6
    assert result.pad_normal_forces.sum() == pytest.approx(2 * scene.robot.gripper_grip_force, abs=1e-6)
    with pytest.raises(mjcplan.ParameterError, match="grasp_width"):
        min_hand_force(scene, scene.start_pose, state.contacts, grasp_in_object=grasp.tcp_in_object)
    with pytest.raises(mjcplan.ParameterError, match="not both"):
        min_hand_force(scene, scene.start_pose, state.contacts, [0, 0, 1], grasp_in_object=grasp.tcp_in_object,
                       grasp_width=0.03)


def test_a_grip_margin_limits_the_pads_as_a_weaker_grip(scenes):
    """grip_margin m is the grip at m times its force: the pads' normal forces sum to 2 m F."""
    scene = scenes["tatami_flip"]
    state = classify(scene, scene.start_pose, 0.01)
    grasp = mjcplan.candidate_grasps(scene)[0].grasp
    args = dict(grasp_in_object=grasp.tcp_in_object, grasp_width=grasp.width, grasp_depth=grasp.depth)
    half = min_hand_force(scene, scene.start_pose, state.contacts, grip_margin=0.5, **args)
    _assert_balanced(half)
    assert half.pad_normal_forces.sum() == pytest.approx(scene.robot.gripper_grip_force, abs=1e-6)
    for bad in (0.0, 1.2, float("nan")):
        with pytest.raises(mjcplan.ParameterError, match="grip_margin"):
            min_hand_force(scene, scene.start_pose, state.contacts, grip_margin=bad, **args)


def test_the_cop_margin_refuses_a_grasp_that_rides_the_pads_edge(monkeypatch):
    """crate_push's rim grasp (81) pushes the crate with its pads' normal couple about the approach axis near
    the rectangle's bound, where the replay's soft pads turn on their edges (3-5 deg in the hand under a
    weaker grip). With the planner's centre-of-pressure margin its first probe has no balance; with the exact
    rectangle (margin 0) it has, and at a 0.6 grip margin it has none either."""
    pushed = mjcplan.load_scene("crate_push")
    rim = next(g for g in LazyCandidates(pushed).grasps if g.index == 81)
    probe, ahead = probe_motions(pushed)[0]
    assert grasp_wrench.COP_MARGIN == pytest.approx(0.4)
    assert least_hand_force(pushed, rim, probe, ahead) == np.inf
    monkeypatch.setattr(grasp_wrench, "COP_MARGIN", 0.0)
    assert np.isfinite(least_hand_force(pushed, rim, probe, ahead))
    assert least_hand_force(pushed, rim, probe, ahead, grip_margin=0.6) == np.inf
