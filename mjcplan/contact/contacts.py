"""The contact set: plain arrays shared by the crust model (which finds contacts) and the force QP
(which puts support forces on them). Kept apart so neither depends on the other."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
