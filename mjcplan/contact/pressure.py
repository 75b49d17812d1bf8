"""How a face that turns on its support shares its load among the contacts (docs/design.md §6).

A rigid object resting on a flat support through more than three contacts is statically indeterminate:
the force balance fixes only the total normal force and its centre of pressure (three numbers), not how
the load splits among the contacts. Where a face only translates on the support that split does not
matter to the friction either: every contact's kinetic force is μ N_i along the same slip direction, so
the friction's force and moment depend only on Σ N_i and Σ N_i r_i, which the balance fixes anyway. Where
the face turns about the support's normal, it does: each contact's friction then acts at its own lever arm
about the turn, and a QP free to choose the split puts the load on the contacts nearest the axis of the
turn, which makes the friction moment as small as the geometry allows. Physics does not: MuJoCo's soft
contacts (and any elastic support) share the load of a rigid face in proportion to its (equal) indentation
there, which is an affine function of the position on the plane, N_i = α + β u_i + γ v_i.

Measured: ``l_turn`` (an L of two bars, 4.5 kg, turned 45° on the table while it slides) planned a torque
of 1.68 N m about the approach axis with 14 of the table's 18 N on the one corner 10.5 cm from the turn's
axis; the replay, whose table load split as MuJoCo's contacts share it, needed 2.0-4.7 N m along the turn
and the L turned 20° in the pads.

:func:`pressure_rows` gives, for each group of contacts on one plane (the same normal and plane to
``PLANE_TOLERANCE``, ``OFFSET_TOLERANCE``) that turns (its sliding contacts' directions not all
parallel, or some of its contacts sticking) and has at least four contacts, not on one line, at least one of
them sliding, the equality rows that make the group's normal forces affine in their position on the plane.
The sticking contacts of such a group are in it too (a pyramid's edges, like the kinetic edge, have normal
component 1). Nothing for translating faces, edges, points or static contacts: the QP of before.
"""

from __future__ import annotations

import numpy as np

PLANE_TOLERANCE = 1e-6  # normals this close are one plane's ...
OFFSET_TOLERANCE = 1e-4  # m: ... and points this close to it along the normal on it
TURN_TOLERANCE = 1e-6  # |ŝ_i × ŝ_j| above this: the slip directions are not parallel, the face turns
RANK_TOLERANCE = 1e-9


def pressure_rows(points: np.ndarray, normals: np.ndarray, sliding_directions: np.ndarray | None,
                  facets: int, nvar: int) -> np.ndarray:
    """(r, nvar) rows ``rows @ x = 0`` over the force QP's variables x = [F_h, λ (``facets`` per contact),
    ...]: each turning group's normal forces N_i = Σ_j λ_ij (every edge, n − μŝ or a pyramid's, has
    normal component 1) lie in the span of (1, u_i, v_i). Empty (0, nvar) where no group turns."""
    blocks = [np.zeros((0, nvar))]
    if sliding_directions is None:
        return blocks[0]
    for members in _turning_groups(points, normals, sliding_directions):
        basis = _plane_basis(normals[members[0]])
        local = (points[members] - points[members[0]]) @ basis.T
        affine = np.column_stack([np.ones(len(members)), local])
        if np.linalg.matrix_rank(affine, tol=RANK_TOLERANCE) < 3:
            continue  # on one line (an edge): the balance already fixes the split
        # The rows spanning the complement of the affine functions: N must be orthogonal to them.
        left, values, _ = np.linalg.svd(np.eye(len(members)) - affine @ np.linalg.pinv(affine))
        complement = left[:, values > RANK_TOLERANCE].T
        rows = np.zeros((len(complement), nvar))
        for column, contact in enumerate(members):
            rows[:, 3 + contact * facets : 3 + (contact + 1) * facets] = complement[:, column : column + 1]
        blocks.append(rows)
    return np.vstack(blocks)


def _turning_groups(points, normals, sliding_directions) -> list:
    """Index lists of the contacts on one plane, at least four with at least one sliding, whose material
    points do not all slide alike (the sliding ones' directions differ, or some stick: the face turns)."""
    if _all_translate(sliding_directions) or len(points) < 4:  # the kinetic check's common case, at once
        return []
    groups: list = []
    for i in range(len(points)):
        for group in groups:
            j = group[0]
            if (np.abs(normals[i] - normals[j]).max() <= PLANE_TOLERANCE
                    and abs(float(normals[j] @ (points[i] - points[j]))) <= OFFSET_TOLERANCE):
                group.append(i)
                break
        else:
            groups.append([i])
    out = []
    for group in groups:
        directions = sliding_directions[group]
        slides = np.einsum("ij,ij->i", directions, directions) > 0
        if len(group) < 4 or not slides.any():
            continue
        moving = directions[slides]
        turning = np.linalg.norm(np.cross(moving[:, None, :], moving[None, :, :]), axis=2).max() > TURN_TOLERANCE
        if turning or not slides.all():
            out.append(group)
    return out


def _all_translate(directions: np.ndarray) -> bool:
    """No group can turn: nothing slides, or everything slides along one line (every pair's |ŝ_i × ŝ_j| within
    ``TURN_TOLERANCE``, so every group's is): what the per-group test below would find, without grouping."""
    lengths = np.einsum("ij,ij->i", directions, directions)
    if not (lengths > 0).any():
        return True
    if not (lengths > 0).all():
        return False
    cross_squared = np.outer(lengths, lengths) - np.square(directions @ directions.T)  # |a × b|² = |a|²|b|² − (a·b)²
    return bool(cross_squared.max() <= TURN_TOLERANCE**2)


def _plane_basis(normal: np.ndarray) -> np.ndarray:
    """(2, 3) two unit vectors spanning the plane normal to ``normal``."""
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    first = np.cross(normal, helper)
    first /= np.linalg.norm(first)
    return np.array([first, np.cross(normal, first)])


def with_pressure_rows(rows: np.ndarray, b: np.ndarray, contacts, sliding_directions, facets: int):
    """The force QP's (rows, b) (equalities, then inequalities) with :func:`pressure_rows` put after the
    equalities; the very arrays given where there are none."""
    extra = pressure_rows(contacts.points, contacts.normals, sliding_directions, facets, rows.shape[1])
    if not len(extra):
        return rows, b
    return np.vstack([rows[: len(b)], extra, rows[len(b) :]]), np.concatenate([b, np.zeros(len(extra))])
