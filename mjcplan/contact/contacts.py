"""The contact set: plain arrays shared by the crust model (which finds contacts) and the force QP
(which puts support forces on them). Kept apart so neither depends on the other. Also which contacts slide
when the object moves (:func:`slip_directions`: the force QP gives those kinetic friction)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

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
        points = np.atleast_2d(np.asarray(points, dtype=float)).reshape(-1, 3)
        normals = np.atleast_2d(np.asarray(normals, dtype=float)).reshape(-1, 3)
        normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
        n = len(points)
        distances = np.zeros(n) if distances is None else np.asarray(distances, dtype=float)
        geoms = -np.ones(n, dtype=int) if geoms is None else np.asarray(geoms, dtype=int)
        return ContactSet(points, normals, distances, geoms)

    def __len__(self) -> int:
        return len(self.distances)

    def __getitem__(self, i: int) -> Contact:
        return Contact(self.points[i], self.normals[i], float(self.distances[i]), int(self.geoms[i]))

    def __iter__(self):
        return (self[i] for i in range(len(self)))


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
