"""The contact set shared by the crust and the force QP: construction, defaults, indexing; the slip
directions of its points between two poses."""

import dataclasses

import numpy as np
import pytest

from mjcplan.contact.contacts import SLIP_PER_STEP, Contact, ContactSet, slip_directions


def test_from_points_normalises_normals_and_fills_defaults():
    contacts = ContactSet.from_points([[0, 0, 0], [1, 0, 0]], [[0, 0, 2.0], [0, 3.0, 4.0]])
    np.testing.assert_allclose(contacts.normals, [[0, 0, 1], [0, 0.6, 0.8]])
    np.testing.assert_array_equal(contacts.distances, [0.0, 0.0])
    np.testing.assert_array_equal(contacts.geoms, [-1, -1])
    assert contacts.geoms.dtype.kind == "i"


def test_a_single_point_is_a_set_of_one():
    contacts = ContactSet.from_points([0.1, 0.2, 0.3], [0, 0, 1], distances=[-0.002], geoms=[7])
    assert len(contacts) == 1
    contact = contacts[0]
    assert isinstance(contact, Contact)
    np.testing.assert_array_equal(contact.point, [0.1, 0.2, 0.3])
    assert contact.distance == -0.002 and contact.geom == 7
    assert type(contact.distance) is float and type(contact.geom) is int


def test_iteration_indexing_and_empty():
    contacts = ContactSet.from_points(np.arange(9.0).reshape(3, 3), [[0, 0, 1]] * 3, distances=[0.0, 0.001, 0.002])
    assert [c.distance for c in contacts] == [0.0, 0.001, 0.002]
    assert len(ContactSet.empty()) == 0 and list(ContactSet.empty()) == []
    assert ContactSet.empty().points.shape == (0, 3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        contacts.points = np.zeros((0, 3))


def test_slip_directions_of_a_translation_and_of_a_point_that_does_not_move():
    pose = np.array([0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0])
    moved = pose.copy()
    moved[0] += 0.005
    moved[2] += 0.003  # the normal part of the motion is not slip
    contacts = ContactSet.from_points([[0.1, 0.2, 0.485], [-0.1, 0.2, 0.485]], [[0, 0, 1], [0, 0, 1]])
    np.testing.assert_allclose(slip_directions(pose, moved, contacts), [[1, 0, 0], [1, 0, 0]], atol=1e-12)
    small = pose.copy()
    small[0] += 0.5 * SLIP_PER_STEP
    assert slip_directions(pose, small, contacts) is None


def test_from_points_checks_shapes_and_normals_and_check_contacts_the_set():
    from mjcplan.contact.contacts import check_contacts
    from mjcplan.errors import ParameterError

    one = ContactSet.from_points([0, 0, 0], [0, 0, 2])  # a single point as 3 numbers; normals made unit
    assert one.points.shape == (1, 3) and one.normals.tolist() == [[0, 0, 1]] and check_contacts(one) is one
    for points, normals, message in (([[0, 0], [1, 1], [2, 2]], [[0, 0, 1]] * 3, "contact points"),
                                     ([[0, 0, 0]], [[0, 0, 1]] * 2, "contact normals"),
                                     ([[0, 0, 0]], [[0, 0, 0]], "normal is zero"),
                                     ([[0, np.nan, 0]], [[0, 0, 1]], "NaN")):
        with pytest.raises(ParameterError, match=message):
            ContactSet.from_points(points, normals)
    with pytest.raises(ParameterError, match="2 numbers|shape"):
        ContactSet.from_points([[0, 0, 0]], [[0, 0, 1]], distances=[0.0, 1.0])
    with pytest.raises(ParameterError, match="must be a ContactSet"):
        check_contacts([[0, 0, 0]])
    with pytest.raises(ParameterError, match="contacts.normals"):
        check_contacts(ContactSet(np.zeros((2, 3)), np.zeros((1, 3)), np.zeros(2), np.zeros(2, dtype=int)))
