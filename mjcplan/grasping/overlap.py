"""Does the open gripper cut the object? A vectorised separating-axis test of box pairs (every
annotated grasp's gripper boxes against the object's box geoms at once), and FCL for any other geom type."""

from __future__ import annotations

import fcl
import mujoco
import numpy as np

from mjcplan.contact.crust import FclCrustModel
from mjcplan.poses import rotation
from mjcplan.scene import Scene


def boxes_overlap(ca, RA, a, cb, RB, b, parallel_slack: float = 1e-6) -> np.ndarray:
    """Whether boxes A and B overlap, for whole arrays of pairs at once: centres (..., 3), axes as the
    columns of (..., 3, 3), half sizes (..., 3). The separating-axis test of Gottschalk, Lin and Manocha
    ("OBBTree", SIGGRAPH 1996): the 3 + 3 face normals and the 9 edge cross products. For the edge axes
    |R| gets ``parallel_slack``, as ODE's and FCL's box-box tests do, so that nearly parallel edges
    (a cross product of rounding noise) never claim a separation. Checked against FCL's box-box collide
    on 100,000 random pairs near contact and on every annotated grasp of the nine scenes: the same
    answer for every pair but those touching to within rounding (1e-12 m)."""
    shape = np.broadcast_shapes(ca.shape[:-1], RA.shape[:-2], a.shape[:-1], cb.shape[:-1], RB.shape[:-2], b.shape[:-1])

    def flat(x, tail):  # components first, the pairs along the last axis: every row below is contiguous
        x = np.broadcast_to(x, shape + tail).reshape((-1,) + tail)
        return np.ascontiguousarray(np.moveaxis(x, 0, -1))

    RA, RB, a, b, d = flat(RA, (3, 3)), flat(RB, (3, 3)), flat(a, (3,)), flat(b, (3,)), flat(cb - ca, (3,))
    R = np.einsum("kin,kjn->ijn", RA, RB)  # B's axes in A's frame
    T = np.einsum("kin,kn->in", RA, d)  # B's centre in A's frame
    Q = np.abs(R)
    apart = np.any(np.abs(T) > a + np.einsum("ijn,jn->in", Q, b), axis=0)
    apart |= np.any(np.abs(np.einsum("in,ijn->jn", T, R)) > np.einsum("in,ijn->jn", a, Q) + b, axis=0)
    Q += parallel_slack
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            apart |= np.abs(T[i2] * R[i1, j] - T[i1] * R[i2, j]) > (a[i1] * Q[i2, j] + a[i2] * Q[i1, j]
                                                                    + b[j1] * Q[i, j2] + b[j2] * Q[i, j1])
    return ~apart.reshape(shape)


class GripperObjectTest:
    """Whether the open gripper at TCP poses (object frame) cuts the object: its boxes against the object's
    box geoms by :func:`boxes_overlap`, all poses at once; against any other geom by FCL, one at a time."""

    def __init__(self, scene: Scene, boxes: list):
        model = scene.model
        self.half = np.array([size for size, _ in boxes]).reshape(-1, 3)
        self.local_rot = np.array([rotation(pose).as_matrix() for _, pose in boxes]).reshape(-1, 3, 3)
        self.local_pos = np.array([np.asarray(pose[:3], dtype=float) for _, pose in boxes]).reshape(-1, 3)
        ids = [int(g) for g in scene.object.geom_ids]
        box = [g for g in ids if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX]
        self.part_half = model.geom_size[box].copy()
        self.part_pos = model.geom_pos[box].copy()
        self.part_rot = np.zeros((len(box), 9))
        for row, g in zip(self.part_rot, box):
            mujoco.mju_quat2Mat(row, model.geom_quat[g])
        self.part_rot = self.part_rot.reshape(-1, 3, 3)
        # The other geoms as FclCrustModel builds them (not its environment's), placed in the object frame.
        self.request = fcl.CollisionRequest()  # read only by collide: one for every call
        self.gripper = [fcl.CollisionObject(fcl.Box(*(2 * size)), fcl.Transform()) for size, _ in boxes]
        self.parts = [fcl.CollisionObject(geometry, local) for geometry, local in
                      (FclCrustModel._fcl_geometry(model, g, world=False) for g in ids if g not in box)]

    def cuts(self, tcps: np.ndarray, rots: np.ndarray) -> np.ndarray:
        """(n,) whether the gripper at each TCP pose (n, 7) with rotation matrices (n, 3, 3) cuts the object."""
        centres = np.einsum("nij,bj->nbi", rots, self.local_pos) + tcps[:, None, :3]  # (n, boxes, 3)
        axes = rots[:, None] @ self.local_rot[None]  # (n, boxes, 3, 3)
        hit = np.zeros(len(tcps), dtype=bool)
        if len(self.part_half):
            hit = np.any(boxes_overlap(centres[:, :, None], axes[:, :, None], self.half[None, :, None],
                                        self.part_pos[None, None], self.part_rot[None, None], self.part_half[None, None]),
                         axis=(1, 2))
        if self.parts:  # the object's other geoms, for the poses the boxes left uncut
            for k in np.flatnonzero(~hit):
                hit[k] = any(self._fcl_cuts(obj, axes[k, b], centres[k, b]) for b, obj in enumerate(self.gripper))
        return hit

    def _fcl_cuts(self, obj, rot: np.ndarray, centre: np.ndarray) -> bool:
        obj.setTransform(fcl.Transform(rot, centre))
        return any(fcl.collide(obj, part, self.request, fcl.CollisionResult()) for part in self.parts)

