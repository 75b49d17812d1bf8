"""The grasp's wrench limit (two pads, a friction pyramid per corner) through the force QP, against closed
forms: force, torsion and tilt capacities, the pads clipped to the material, the grip limit named apart
from the payload, the model built from the scene, and random cases whose corner forces are physical."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

import mjcplan
from conftest import assert_balanced as _assert_balanced, plank_pivot as _plank_pivot
from mjcplan.contact.contacts import ContactSet
from mjcplan.scene import GRAVITY
from mjcplan.contact.statics import GRASP_LIMIT, OVER_PAYLOAD, solve_hand_force
from mjcplan.contact.grasp_wrench import GraspWrenchModel

PAYLOAD_FORCE = 3.5 * GRAVITY

# Explicit numbers, not the MJCF's, so the closed forms stay fixed: the xArm gripper's 30 N per finger, pads
# of 30 x 19 mm (half-sizes a along the TCP's x, b along z) with menagerie's pad friction 0.6, on a 30 mm plate.
GRIP, MU_PAD, A_HALF, B_HALF, WIDTH = 30.0, 0.6, 0.015, 0.0095, 0.03


UNLIMITED = 1e6  # N: payload out of the way, so only the grip limits


def _grasp(facets=8, **kwargs):
    return GraspWrenchModel(GRIP, MU_PAD, (A_HALF, B_HALF), WIDTH, facets=facets, **kwargs)


def _edge_angles(facets):
    return 2 * np.pi * np.arange(facets) / facets


def _torsion_capacity(facets):
    """2 μ F r cos δ: each corner's shear pushes along its swirl direction (z_c, −x_c)/r at lever r, as far
    as the k-gon reaches that way (its support function, cos of the angle δ to the nearest edge); the four
    corners of a pad are symmetric, so δ is the same for all, and the normals (2F in all) do not twist."""
    r = np.hypot(A_HALF, B_HALF)
    swirl = np.arctan2(-A_HALF, B_HALF)
    delta = np.min(np.abs((swirl - _edge_angles(facets) + np.pi) % (2 * np.pi) - np.pi))
    return 2 * MU_PAD * GRIP * r * np.cos(delta)


def _tilt_capacity(about, facets, margin=0.0):
    """Tilt about the TCP's x (or z): F (2b + μ w h). Each corner adds N_c (±z_c + μ h w/2): the normals
    move to opposite edges (left pad at z = +b, right at −b, a couple 2F·b) and each pad shears by μ h N
    the opposite way, w apart (the couple μ h F w); h = max_j sin φ_j (cos φ_j about z), the k-gon's
    reach along z (x). With a uniform split of each pad's N between its two corners on that edge, the force
    and the other two moments cancel, so the bound is reached. A centre-of-pressure margin β along x keeps
    each pad's centre within (1 − β) a: about z the normals' couple is 2F·a(1 − β); about x it is unchanged."""
    half, h = (B_HALF, np.max(np.sin(_edge_angles(facets)))) if about == "x" else (A_HALF, np.max(np.cos(_edge_angles(facets))))
    share = 1.0 if about == "x" else 1.0 - margin
    return GRIP * (2 * half * share + MU_PAD * WIDTH * h)


def _hang(mass, up_in_tcp, grasp):
    """No support: the hand holds ``mass`` with its CoM at the TCP, so it must apply exactly m g upwards and
    no moment. ``up_in_tcp`` is the world's up in the TCP frame."""
    rotation = Rotation.align_vectors([[0.0, 0.0, 1.0]], [up_in_tcp])[0].as_matrix()  # world <- TCP
    com = np.array([0.2, 0.1, 0.9])
    return solve_hand_force(mass, com, ContactSet.empty(), com, UNLIMITED, grasp=grasp, tcp_rotation=rotation)


SHEAR_AT_MID_FACET = np.array([np.cos(np.pi / 8), 0.0, np.sin(np.pi / 8)])


@pytest.mark.parametrize(
    "up_in_tcp, capacity",
    [
        ([1.0, 0.0, 0.0], 2 * MU_PAD * GRIP),  # shear along x, a pyramid edge: 36 N
        ([0.0, 0.0, -1.0], 2 * MU_PAD * GRIP),  # shear along −z, also an edge (4 divides k)
        (SHEAR_AT_MID_FACET, 2 * MU_PAD * GRIP * np.cos(np.pi / 8)),  # between two edges: the k-gon's inradius, 33.26 N
        ([0.0, 1.0, 0.0], 2 * GRIP),  # along the closing axis: the right pad takes all 60 N of squeeze
        ([0.0, -1.0, 0.0], 2 * GRIP),
    ],
    ids=["shear-x", "shear-z", "shear-mid-facet", "closing+y", "closing-y"],
)
def test_grasp_force_capacity(up_in_tcp, capacity):
    """Pure force: 2μF cos(π/k)/cos(ψ − ψ_facet) in the pads' plane (every corner's shear at the k-gon's
    edge, 2F of normal in all), 2F along the closing axis (the coupled fingers put it all on one pad)."""
    grasp = _grasp()
    held = _hang(0.99 * capacity / GRAVITY, up_in_tcp, grasp)
    _assert_balanced(held)
    np.testing.assert_allclose(held.grasp_wrench, np.r_[0.99 * capacity * np.asarray(up_in_tcp), 0, 0, 0], atol=1e-6)
    assert held.pad_normal_forces.sum() == pytest.approx(2 * GRIP, abs=1e-6)
    dropped = _hang(1.01 * capacity / GRAVITY, up_in_tcp, grasp)
    assert not dropped.feasible and dropped.reason == GRASP_LIMIT


def _centres_of_pressure(result):
    """Each pad's centre of pressure along the TCP's x (m), from the corner forces of a solution."""
    corners = result.corner_forces
    normals = np.r_[-corners[:4, 1], corners[4:, 1]]
    x = result.solution[3].corners[:, 0]
    return [float(normals[p] @ x[p] / normals[p].sum()) for p in (slice(0, 4), slice(4, 8))]


@pytest.mark.parametrize("up_in_tcp", [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]], ids=["closing+y", "shear-x"])
def test_the_cop_margin_leaves_force_capacity_alone(up_in_tcp):
    """The margin bounds where each pad presses, not how hard: 2F along the closing axis (one pad may
    unload), 2μF of shear, as without it."""
    grasp = _grasp(cop_margin=0.4)
    capacity = 2 * GRIP if up_in_tcp[1] else 2 * MU_PAD * GRIP
    _assert_balanced(_hang(0.99 * capacity / GRAVITY, up_in_tcp, grasp))
    dropped = _hang(1.01 * capacity / GRAVITY, up_in_tcp, grasp)
    assert not dropped.feasible and dropped.reason == GRASP_LIMIT


def test_a_cop_margin_outside_its_range_is_one_line():
    for bad in (-0.1, 1.0, float("nan"), "0.4"):
        with pytest.raises(mjcplan.ParameterError, match="cop_margin"):
            _grasp(cop_margin=bad)


def test_grasp_closing_force_loads_one_pad():
    held = _hang(50.0 / GRAVITY, [0.0, 1.0, 0.0], _grasp())
    _assert_balanced(held)
    # N_right − N_left = 50 N and N_right + N_left = 60 N.
    np.testing.assert_allclose(held.pad_normal_forces, [5.0, 55.0], atol=1e-6)


def _pivot(torque, rotation, grasp, length=1.0):
    """A plank hinged along the world's y axis on two frictionless supports at (0, ±0.2, 0), its CoM at
    x = L/2, the hand at the hinge. Its weight has the moment m g L/2 about +y there, which neither the
    supports (on the axis) nor any hand force (applied on it) can balance: the hand must twist by
    ``torque`` about −y. The mass is chosen for that torque."""
    mass = 2 * torque / (GRAVITY * length)
    contacts = ContactSet.from_points([[0, -0.2, 0], [0, 0.2, 0]], [[0, 0, 1], [0, 0, 1]])
    return solve_hand_force(mass, np.array([length / 2, 0, 0]), contacts, np.zeros(3), UNLIMITED, mu=0.0,
                            grasp=grasp, tcp_rotation=rotation)


# world <- TCP with the hinge (world y) along the TCP's y (torsion), x or z (tilts).
HINGE_ALONG = {
    "torsion": np.eye(3),
    "tilt-x": np.column_stack([[0, 1, 0], [0, 0, 1], [1, 0, 0]]).astype(float),
    "tilt-z": np.column_stack([[0, 0, 1], [1, 0, 0], [0, 1, 0]]).astype(float),
}


@pytest.mark.parametrize("margin", [0.0, 0.4])
@pytest.mark.parametrize("mode", HINGE_ALONG)
@pytest.mark.parametrize("facets", [8, 6])
def test_grasp_torque_capacity(mode, facets, margin):
    """Pure torsion and tilt at the pyramids' exact capacities (see _torsion_capacity, _tilt_capacity).

    The pivot leaves the hand's force and the moment about the supports' line free, but the grasp is
    symmetric under the half-turn about the hinge axis, which keeps that torque and flips those freedoms:
    the best of them is the pure torque, so the threshold is the pure capacity. k = 8: torsion 0.6237 N m
    (2μFr = 0.6392 N m for the cone), tilt about x 1.11 N m, about z 1.44 N m; k = 6: 0.6387, 1.0377, 1.44.
    With the centre-of-pressure margin 0.4 the tilt about z loses 40 % of the normals' couple (1.08 N m), at
    the margin's edge: both pads' centres at 0.6 a; torsion and the tilt about x keep their bounds."""
    capacity = _torsion_capacity(facets) if mode == "torsion" else _tilt_capacity(mode[-1], facets, margin)
    grasp, rotation = _grasp(facets, cop_margin=margin), HINGE_ALONG[mode]
    held = _pivot(0.99 * capacity, rotation, grasp)
    _assert_balanced(held)
    assert held.hand_force_norm < 1e-6  # the pads twist, the hand pushes nothing
    assert held.hand_torque[1] == pytest.approx(-0.99 * capacity, rel=1e-6)
    axis = {"torsion": 1, "tilt-x": 3, "tilt-z": 5}[mode]
    assert abs(held.grasp_wrench[axis] if axis > 2 else held.grasp_wrench[3 + axis]) == pytest.approx(0.99 * capacity, rel=1e-6)
    dropped = _pivot(1.01 * capacity, rotation, grasp)
    assert not dropped.feasible and dropped.reason == GRASP_LIMIT
    if margin and mode == "tilt-z":
        np.testing.assert_allclose(np.abs(_centres_of_pressure(held)), (1 - margin) * A_HALF, rtol=0.03)


def test_grasp_torsion_approaches_the_elliptic_cone():
    """With many facets the pyramid tends to the cone: 2 μ F sqrt(a² + b²), what MuJoCo's elliptic cones hold."""
    elliptic = 2 * MU_PAD * GRIP * np.hypot(A_HALF, B_HALF)
    grasp = _grasp(facets=128)  # cos(π/128) = 0.9997
    _assert_balanced(_pivot(0.999 * elliptic, np.eye(3), grasp))
    assert not _pivot(1.001 * elliptic, np.eye(3), grasp).feasible


def test_grasp_off_centre_object_is_the_grip_limit_not_equilibrium():
    """1 kg hanging 0.3 m from the TCP: 2.94 N m, beyond any of the grip's torques (at most 1.44 N m)."""
    com = np.zeros(3)
    result = solve_hand_force(1.0, com, ContactSet.empty(), np.array([0.3, 0, 0]), PAYLOAD_FORCE,
                              grasp=_grasp(), tcp_rotation=np.eye(3))
    assert not result.feasible and result.reason == GRASP_LIMIT and result.limit == "grasp"
    near = solve_hand_force(1.0, com, ContactSet.empty(), np.array([0.01, 0, 0]), PAYLOAD_FORCE,
                            grasp=_grasp(), tcp_rotation=np.eye(3))
    _assert_balanced(near)  # 9.8 N of shear along the TCP's z and 0.098 N m of torsion, (c − r_h) × m g
    np.testing.assert_allclose(near.hand_torque, [0, 0.01 * GRAVITY, 0], atol=1e-6)


def test_grasp_over_payload_says_payload():
    """A 10 kg plank held at its far end: about m g / 2 = 49 N, less the little the grip's tilt can help
    (≤ 1.44 N m over 1 m), is beyond the 34.3 N payload although the pads could push 60 N."""
    contacts, com, hand = _plank_pivot(0.0)
    rotation = np.column_stack([[1, 0, 0], [0, 0, 1], [0, -1, 0]]).astype(float)  # closing axis vertical
    result = solve_hand_force(10.0, com, contacts, hand, PAYLOAD_FORCE, grasp=_grasp(), tcp_rotation=rotation)
    assert not result.feasible and OVER_PAYLOAD in result.reason
    assert 10.0 * GRAVITY / 2 - 1.44 - 1e-6 <= result.hand_force_norm <= 10.0 * GRAVITY / 2 + 1e-6


def test_grasp_needs_a_tcp_rotation():
    with pytest.raises(mjcplan.ParameterError, match="tcp_rotation"):
        solve_hand_force(1.0, np.zeros(3), ContactSet.empty(), np.zeros(3), 10.0, grasp=_grasp())
    with pytest.raises(mjcplan.ParameterError, match="pad friction"):
        GraspWrenchModel(GRIP, 0.0, (A_HALF, B_HALF), WIDTH)


def test_grasp_pads_clip_to_the_material():
    """Holding 4 mm of material in from its edge (edge at z = −4 mm), the pads touch on z in [−4, 9.5] mm:
    the tilt about x is F (h + μ w) with h = 13.5 mm the touching height (was 2b = 19 mm)."""
    grasp = _grasp(depth=0.004)
    np.testing.assert_allclose(np.unique(grasp.corners[:, 2]), [-0.004, B_HALF])
    np.testing.assert_allclose(np.unique(grasp.corners[:, 1]), [-WIDTH / 2, WIDTH / 2])
    assert _grasp(depth=0.05).corners[:, 2].min() == pytest.approx(-B_HALF)
    with pytest.raises(mjcplan.ParameterError, match="do not reach"):
        _grasp(depth=-0.01)


def test_grasp_sliding_box_keeps_the_kinetic_closed_form():
    """The box of test_sliding_contacts_take_kinetic_friction, pushed through a grasp closing along the push
    (TCP y = world x, approach down): 17.5 N closing and 7.8 N shear, well within the grip, so the least
    force is the point force's, F = m g (μ, 0, μ²) / (1 + μ²). (Its torque is not unique: the four
    supports take any small moment by shifting their normals.)"""
    mass, mu = 4.0, 0.5
    points = [[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]]
    contacts = ContactSet.from_points(points, [[0, 0, 1]] * 4)
    com = np.array([0.0, 0.0, 0.1])
    rotation = np.column_stack([[0, 1, 0], [1, 0, 0], [0, 0, -1]]).astype(float)
    slip = np.tile([1.0, 0.0, 0.0], (4, 1))
    sliding = solve_hand_force(mass, com, contacts, com, PAYLOAD_FORCE, mu=mu, sliding_directions=slip,
                               grasp=_grasp(), tcp_rotation=rotation)
    _assert_balanced(sliding)
    weight = mass * GRAVITY
    np.testing.assert_allclose(sliding.hand_force, [mu * weight / (1 + mu**2), 0, mu**2 * weight / (1 + mu**2)], atol=1e-6)
    assert sliding.pad_normal_forces.sum() == pytest.approx(2 * GRIP, abs=1e-6)
    for force in sliding.support_forces:
        assert force[0] == pytest.approx(-mu * force[2], abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(0, 5), mass=st.floats(0.2, 6.0), seed=st.integers(0, 2**31 - 1), margin=st.sampled_from([0.0, 0.4]))
def test_property_grasp_forces_are_physical(n, mass, seed, margin):
    """Random supports and grasp orientations: daqp and clarabel agree, and a solution is made of corner
    forces in their cones (μ_pad), pressing 2F together, whose sum and moment are the hand's wrench; with the
    centre-of-pressure margin, each pressing pad's centre within it (the same rows for every backend)."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(-0.5, 0.5, size=(n, 3)) * [1, 1, 0.2]
    normals = rng.normal(size=(n, 3)) + [0, 0, 2.0]
    contacts = ContactSet.from_points(points, normals) if n else ContactSet.empty()
    com = rng.uniform(-0.3, 0.3, size=3)
    hand = com + rng.uniform(-0.4, 0.4, size=3)
    rotation = Rotation.random(random_state=seed).as_matrix()
    grasp = _grasp(cop_margin=margin)
    result = solve_hand_force(mass, com, contacts, hand, PAYLOAD_FORCE, grasp=grasp, tcp_rotation=rotation)
    # Backends' tolerances split borderline cases (clarabel once called a 1e-7 N optimum infeasible that
    # daqp, osqp and proxqp solved): daqp must agree with clarabel or, where they differ, with osqp.
    other = solve_hand_force(mass, com, contacts, hand, PAYLOAD_FORCE, grasp=grasp, tcp_rotation=rotation, solver="clarabel")
    if other.feasible != result.feasible:
        other = solve_hand_force(mass, com, contacts, hand, PAYLOAD_FORCE, grasp=grasp, tcp_rotation=rotation, solver="osqp")
    assert other.feasible == result.feasible, f"daqp: {result.reason}; clarabel and osqp: {other.reason}"
    if not result.feasible:
        assert result.reason == GRASP_LIMIT or OVER_PAYLOAD in result.reason
        return
    assert other.hand_force_norm == pytest.approx(result.hand_force_norm, abs=1e-5)
    corners = result.corner_forces
    normal = -corners[:4, 1], corners[4:, 1]
    np.testing.assert_allclose([normal[0].sum(), normal[1].sum()], result.pad_normal_forces, atol=1e-9)
    assert result.pad_normal_forces.sum() == pytest.approx(2 * GRIP, abs=1e-6)
    for n_c, force in zip(np.concatenate(normal), corners):
        assert n_c >= -1e-6 and np.hypot(force[0], force[2]) <= MU_PAD * n_c + 1e-6
    for pressed, centre in zip(result.pad_normal_forces, _centres_of_pressure(result)):
        assert pressed < 1e-3 or abs(centre) <= (1 - margin) * A_HALF + 1e-6 / pressed
    np.testing.assert_allclose(rotation @ corners.sum(axis=0), result.hand_force, atol=1e-6)
    np.testing.assert_allclose(rotation @ np.cross(grasp.corners, corners).sum(axis=0), result.hand_torque, atol=1e-6)


def test_grasp_model_from_the_scene(scenes):
    scene = scenes["tatami_flip"]
    robot = scene.robot
    grasp = GraspWrenchModel.from_scene(scene, 0.03, depth=0.02)
    assert grasp.grip_force == robot.gripper_grip_force == 30.0
    assert grasp.pad_friction == robot.pad_friction
    assert grasp.pad_half_size == tuple(robot.pad_half_size) and grasp.width == 0.03 and grasp.depth == 0.02
    assert GraspWrenchModel.from_scene(scene, 0.03, depth=0.02) is grasp  # one model, its matrices built once
