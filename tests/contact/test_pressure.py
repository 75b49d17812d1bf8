"""A face that turns on its support shares its load as an elastic support does (mjcplan.contact.pressure):
the force QP may not put the load on the contacts nearest the turn's axis."""

import numpy as np

from mjcplan.contact.contacts import ContactSet
from mjcplan.contact.pressure import pressure_rows
from mjcplan.contact.statics import NO_EQUILIBRIUM, solve_hand_force
from mjcplan.scene import GRAVITY

CORNERS = np.array([[0.2, 0.2, 0.0], [-0.2, 0.2, 0.0], [-0.2, -0.2, 0.0], [0.2, -0.2, 0.0]])


def _plate(with_centre: bool):
    points = np.vstack([CORNERS, [[0.0, 0.0, 0.0]]]) if with_centre else CORNERS
    return ContactSet.from_points(points, np.tile([0.0, 0.0, 1.0], (len(points), 1)))


def _turning(points):
    """Slip directions of a yaw about the origin (zero at the origin: it sticks)."""
    swirl = np.column_stack([-points[:, 1], points[:, 0], np.zeros(len(points))])
    length = np.linalg.norm(swirl, axis=1, keepdims=True)
    return np.where(length > 0, swirl / np.maximum(length, 1e-12), 0.0)


def test_a_plate_turned_about_its_centre_contact_cannot_rest_its_load_there():
    # Before: the QP put the whole weight on the sticking centre contact, no friction moment at all, and a
    # point force at the centre balanced the turn. An elastic table shares the load over all five.
    plate = _plate(True)
    com = np.array([0.0, 0.0, 0.05])
    result = solve_hand_force(10.0, com, plate, com + [0, 0, 0.1], 1e3, sliding_directions=_turning(plate.points))
    assert not result.feasible and result.reason == NO_EQUILIBRIUM


def test_the_turn_needs_the_friction_moment_of_the_shared_load():
    plate = _plate(True)
    com = np.array([0.0, 0.0, 0.05])
    rows = pressure_rows(plate.points, plate.normals, _turning(plate.points), 8, 3 + 5 * 8)
    assert rows.shape == (2, 43)  # five contacts, three affine functions
    normal = np.ones(5 * 8)  # an equal share everywhere is affine
    np.testing.assert_allclose(rows[:, 3:] @ normal, 0.0, atol=1e-12)
    centre_only = np.zeros(5 * 8)
    centre_only[4 * 8 :] = 1.0
    assert np.abs(rows[:, 3:] @ centre_only).max() > 0.1


def test_translating_faces_edges_and_static_contacts_have_no_rows():
    plate = _plate(False)
    along = np.tile([1.0, 0.0, 0.0], (4, 1))
    assert pressure_rows(plate.points, plate.normals, along, 8, 35).shape == (0, 35)
    assert pressure_rows(plate.points, plate.normals, None, 8, 35).shape == (0, 35)
    edge = np.array([[x, 0.0, 0.0] for x in (-0.3, -0.1, 0.1, 0.3)])
    assert pressure_rows(edge, plate.normals, _turning(edge + [0, 0.5, 0]), 8, 35).shape == (0, 35)


def test_a_translating_plate_plans_as_before():
    plate = _plate(False)
    com = np.array([0.05, 0.0, 0.05])
    along = np.tile([1.0, 0.0, 0.0], (4, 1))
    result = solve_hand_force(10.0, com, plate, com + [0, 0, 0.1], 1e3, sliding_directions=along)
    assert result.feasible
    # Kinetic friction 0.5 (W − F_z) against the least |F_h|: F_h = μ W / (1 + μ²) (1, 0, μ).
    np.testing.assert_allclose(result.hand_force, 0.5 * 10.0 * GRAVITY / 1.25 * np.array([1.0, 0.0, 0.5]), rtol=1e-6)
