"""The contact set: plain arrays shared by the crust model (which finds contacts) and the force QP
(which puts support forces on them). Kept apart so neither depends on the other. Also which contacts slide
when the object moves (:func:`slip_directions`: the force QP gives those kinetic friction)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mjcplan.errors import ParameterError, check_array

SLIP_PER_STEP = 1e-3  # m: a contact point moving more than this along the surface in one step slides


@dataclass(frozen=True)
class Contact:
    """One contact between the object and the environment.

    ``point`` lies on the environment's surface, ``normal`` is a unit vector from the environment into
    the object, ``distance`` is the signed gap (negative = penetration), ``geom`` the environment geom id.
    """

    point: np.ndarray
    normal: np.ndarray
    distance: float
    geom: int


@dataclass(frozen=True, eq=False)
class ContactSet:
    """``n`` contacts as arrays: points (n, 3), normals (n, 3), distances (n,), geoms (n,)."""

    points: np.ndarray
    normals: np.ndarray
    distances: np.ndarray
    geoms: np.ndarray

    @staticmethod
    def empty() -> "ContactSet":
        return ContactSet(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=int))

    @staticmethod
    def from_points(points, normals, distances=None, geoms=None) -> "ContactSet":
        """From (n, 3) points and normals (a single point may be 3 numbers; normals are made unit), n
        distances (default 0) and environment geom ids (default -1); a one-line :class:`ParameterError`
        for shapes that disagree, NaN, complex numbers or a zero normal."""
        points = check_array(np.atleast_2d(points) if np.ndim(points) == 1 else points, "contact points", (None, 3))
        n = len(points)
        normals = check_array(np.atleast_2d(normals) if np.ndim(normals) == 1 else normals, "contact normals", (n, 3))
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        if np.any(length < 1e-12):
            raise ParameterError("a contact normal is zero: give each contact the unit normal from the environment into the object")
        distances = np.zeros(n) if distances is None else check_array(distances, "contact distances", (n,))
        geoms = -np.ones(n, dtype=int) if geoms is None else check_array(geoms, "contact geoms", (n,)).astype(int)
        return ContactSet(points, normals / length, distances, geoms)

    def __len__(self) -> int:
        return len(self.distances)

    def __getitem__(self, i: int) -> Contact:
        return Contact(self.points[i], self.normals[i], float(self.distances[i]), int(self.geoms[i]))

    def __iter__(self):
        return (self[i] for i in range(len(self)))


def check_contacts(contacts, name: str = "contacts") -> ContactSet:
    """``contacts`` if it is a whole :class:`ContactSet` (n points, normals, distances and geoms, finite),
    else a one-line :class:`ParameterError`."""
    if not isinstance(contacts, ContactSet):
        raise ParameterError(f"{name} must be a ContactSet (classify(scene, pose).contacts, or ContactSet.from_points), "
                             f"not {type(contacts).__name__} {str(contacts)[:40]}")
    n = len(contacts.distances) if np.ndim(contacts.distances) == 1 else -1
    check_array(contacts.points, f"{name}.points", (n, 3))
    check_array(contacts.normals, f"{name}.normals", (n, 3))
    if np.shape(contacts.geoms) != (n,):
        raise ParameterError(f"{name}.geoms must be {n} geom ids, got shape {np.shape(contacts.geoms)}")
    return contacts


def _rotation_matrix(quat: np.ndarray) -> np.ndarray:
    matrix = np.empty(9)
    mujoco.mju_quat2Mat(matrix, np.ascontiguousarray(quat, dtype=float))
    return matrix.reshape(3, 3)


def slip_directions(pose: np.ndarray, next_pose: np.ndarray, contacts: ContactSet,
                    threshold: float = SLIP_PER_STEP) -> np.ndarray | None:
    """(n, 3) unit slip directions of the contacts' material points when the object moves from ``pose``
    to ``next_pose`` (zero rows where a point moves at most ``threshold`` along the surface), or ``None``
    when no contact slides. The motion normal to the surface is removed first."""
    if len(contacts) == 0:
        return None
    relative = _rotation_matrix(next_pose[3:7]) @ _rotation_matrix(pose[3:7]).T
    moved = (contacts.points - pose[:3]) @ relative.T + next_pose[:3]
    slip = moved - contacts.points
    slip -= np.sum(slip * contacts.normals, axis=1, keepdims=True) * contacts.normals
    length = np.linalg.norm(slip, axis=1)
    sliding = length > threshold
    if not np.any(sliding):
        return None
    return np.where(sliding[:, None], slip / np.maximum(length, 1e-12)[:, None], 0.0)
