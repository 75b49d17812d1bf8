"""Ray queries for grasp annotation: the first hit of every ray on the object mesh, answered as
trimesh's ``mesh.ray.intersects_location(..., multiple_hits=False)`` answers them (the same points and
faces; where two faces tie for a first hit, the one trimesh's r-tree lists first), without its per-ray
Python loop. Small meshes test every (ray, face) pair at once; large ones let trimesh's r-tree pick the
candidate faces. Work is chunked so the planner's deadline is checked between chunks."""

from __future__ import annotations

import numpy as np
import trimesh

from mjcplan.grasping.grasps import check_deadline

RAY_CHUNK = 4000  # rays per query: about 0.2 s each, so the deadline is checked that often
# Up to this many faces every (ray, face) pair is tested at once (numpy, 12-faced box: about 60x faster
# than trimesh's r-tree walk); above it, trimesh's r-tree picks the candidate faces.
BRUTE_FORCE_FACES = 512
BRUTE_FORCE_PAIRS = 200000  # (ray, face) pairs per chunk (two boolean (faces, rays) arrays of 200 kB); the deadline is checked between chunks


def _ray_bounds(origins: np.ndarray, directions: np.ndarray, bounds: np.ndarray, buffer: float = 1e-5) -> np.ndarray:
    """trimesh's ``ray_bounds``, the same arithmetic with its per-ray Python loop vectorised: each ray's
    bounding box (n, 6) while it crosses ``bounds`` (2, 3) along its dominant axis, from ``buffer`` along
    the ray on, padded by ``buffer``."""
    rows = np.arange(len(origins))
    axis = np.abs(directions).argmax(axis=1)
    axis_bound = bounds.T[axis]
    axis_origin = origins[rows, axis].reshape((-1, 1))
    axis_direction = directions[rows, axis].reshape((-1, 1))
    nonzero = (axis_direction != 0.0).reshape(-1)
    t = np.zeros_like(axis_bound)
    t[nonzero] = (axis_bound[nonzero] - axis_origin[nonzero]) / axis_direction[nonzero]
    t[t < buffer] = buffer
    on_a = directions * t[:, :1] + origins
    on_b = directions * t[:, 1:2] + origins
    on_plane = np.stack([on_a, on_b], axis=1)
    return np.hstack((on_plane.min(axis=1), on_plane.max(axis=1))) + np.array([-1, -1, -1, 1, 1, 1]) * buffer


def _overlapping(boxes: np.ndarray, low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ray, face) index pairs whose boxes meet (``boxes`` (n, 6) against faces' ``low``/``high`` (f, 3)),
    by ray then face: six comparisons of (f, n) arrays, the pairs read face-major (a contiguous scan) and
    put in ray order by a stable sort (faces stay ascending within a ray)."""
    columns = np.ascontiguousarray(boxes.T)[:, None, :]  # (6, 1, n)
    high_t, low_t = np.ascontiguousarray(high.T)[:, :, None], np.ascontiguousarray(low.T)[:, :, None]  # (3, f, 1)
    meets = np.less_equal(columns[0], high_t[0])
    scratch = np.empty_like(meets)
    for k in range(1, 6):
        if k < 3:
            np.less_equal(columns[k], high_t[k], out=scratch)
        else:
            np.greater_equal(columns[k], low_t[k - 3], out=scratch)
        meets &= scratch
    face, ray = np.nonzero(meets)
    order = np.argsort(ray, kind="stable")
    return ray[order], face[order]


def _full_test(origins, directions, bounds, low, high, ray, face, distance, near: float = 1e-4) -> np.ndarray:
    """Whether each (ray, face) pair with a hit at ``distance`` passes the full query's box test (the
    ray's :func:`_ray_bounds` meets the face's box). A hit farther than ``near`` along the ray passes it:
    it lies on a face, so within the mesh's bounds, on the part of the ray the box spans (from 10 µm on),
    with the box's 10 µm padding to spare. So only the hits nearer than ``near`` are tested, with the boxes
    of their rays alone (each row of :func:`_ray_bounds` is its ray's)."""
    passes = np.ones(len(ray), dtype=bool)
    close = np.flatnonzero(distance < near)
    if len(close):
        rows, faces = ray[close], face[close]
        boxes = _ray_bounds(origins[rows], directions[rows], bounds)
        passes[close] = np.all((boxes[:, :3] <= high[faces]) & (boxes[:, 3:] >= low[faces]), axis=1)
    return passes


def _segment_bounds(origins: np.ndarray, directions: np.ndarray, reach: float, buffer: float = 1e-5) -> np.ndarray:
    """Each ray's bounding box (n, 6) from ``2 buffer`` behind its origin to ``reach + 2 buffer`` along it,
    padded by ``buffer``: it holds every point of the ray at a distance in (-1 µm, ``reach``] (where a hit
    counts) with ``buffer`` to spare, so a face with such a hit has a box that meets it."""
    start, end = origins - 2 * buffer * directions, origins + (reach + 2 * buffer) * directions
    return np.hstack((np.minimum(start, end) - buffer, np.maximum(start, end) + buffer))


def first_hits_all_faces(mesh: trimesh.Trimesh, origins: np.ndarray, directions: np.ndarray, need_faces: bool = True,
                          reach: float | None = None):
    """The first hit of every ray, as trimesh's ray query finds it, with its own steps: the candidate faces
    are those whose bounding box meets the ray's (``ray_bounds``, which starts 10 µm along the ray, so
    the face a ray leaves from is not one), then ``planes_lines``, the barycentric test within
    ``tol.zero`` and hits from 1 µm behind the origin on; only the candidate search (an r-tree walk,
    one Python call per ray) is replaced by one box-overlap test of every (ray, face) pair. Where two
    faces tie for a ray's first hit (panels that meet), trimesh's pick depends on its r-tree's order:
    that order is read once from the r-tree and the tie broken by it. With ``reach`` (m, unit directions), a ray whose first hit is
    farther than ``reach`` may come back with a later hit or none: only the pairs whose box meets the ray's
    first ``reach`` (:func:`_segment_bounds`) are tested, and of those the ones the full test keeps
    (:func:`_full_test`), so every hit within ``reach`` and its pick are the same as without it."""
    from trimesh.constants import tol
    from trimesh.intersections import planes_lines
    from trimesh.triangles import points_to_barycentric

    triangles, normals = mesh.triangles, mesh.face_normals
    bounds = np.stack([triangles.min(axis=(0, 1)), triangles.max(axis=(0, 1))])
    low, high = triangles.min(axis=1), triangles.max(axis=1)
    if reach is None:
        ray, face = _overlapping(_ray_bounds(origins, directions, bounds), low, high)
    else:
        ray, face = _overlapping(_segment_bounds(origins, directions, reach), low, high)
    location, valid = planes_lines(triangles[face, 0], normals[face], origins[ray], directions[ray])
    ray, face = ray[valid], face[valid]
    barycentric = points_to_barycentric(triangles[face], location)
    hit = np.all(barycentric > -tol.zero, axis=1) & np.all(barycentric < 1 + tol.zero, axis=1)
    ray, face, location = ray[hit], face[hit], location[hit]
    distance = np.einsum("ij,ij->i", location - origins[ray], directions[ray])
    forward = distance > -1e-6
    if reach is not None:
        forward &= _full_test(origins, directions, bounds, low, high, ray, face, distance)
    ray, face, location, distance = ray[forward], face[forward], location[forward], distance[forward]
    order = np.lexsort((distance, ray))
    _, first = np.unique(ray[order], return_index=True)
    pick = order[first]
    runner_up = np.minimum(first + 1, len(order) - 1)
    tied = (first + 1 < len(order)) & (ray[order[runner_up]] == ray[pick]) & (distance[order[runner_up]] == distance[pick])
    if not need_faces or not np.any(tied):
        return location[pick], ray[pick], face[pick]
    # Where faces tie, trimesh's pick: the least of its own distances (util.diagonal_dot), the first of
    # those in its r-tree's order. Any query of that r-tree lists its faces in the order the query of the
    # whole mesh does (a depth-first walk visits a subset of the same nodes in the same order).
    from trimesh.util import diagonal_dot

    tree = mesh.triangles_tree
    rank = np.empty(len(mesh.faces), dtype=int)
    rank[np.fromiter(tree.intersection(tree.bounds), dtype=int)] = np.arange(len(mesh.faces))
    asked = np.isin(ray, ray[pick][tied])
    r, f = ray[asked], face[asked]
    trimesh_distance = diagonal_dot(location[asked] - origins[r], directions[r])
    resolved = np.lexsort((rank[f], trimesh_distance, r))
    resolved = np.flatnonzero(asked)[resolved[np.unique(r[resolved], return_index=True)[1]]]
    pick = pick.copy()
    pick[tied] = resolved
    return location[pick], ray[pick], face[pick]


def first_hits(mesh: trimesh.Trimesh, origins: np.ndarray, directions: np.ndarray, deadline: float | None,
                need_faces: bool = True, reach: float | None = None):
    """trimesh's first hit of every ray (locations (k, 3), ray indices, faces), queried in chunks with the
    deadline checked between them (each ray's hit is independent of the others, so chunks change nothing).
    Without ``need_faces`` the face of a hit two faces tie for may be either (the location is the same).
    With ``reach`` (m) only hits within it are sure to be the first (:func:`first_hits_all_faces`); a ray
    whose first hit is farther may come back with a later hit or none."""
    points, rays, faces = [np.zeros((0, 3))], [np.zeros(0, dtype=int)], [np.zeros(0, dtype=int)]
    brute = len(mesh.faces) <= BRUTE_FORCE_FACES
    chunk = max(1, BRUTE_FORCE_PAIRS // len(mesh.faces)) if brute else RAY_CHUNK
    for start in range(0, len(origins), chunk):
        check_deadline(deadline, "annotation")
        if brute:
            hit, ray, face = first_hits_all_faces(mesh, origins[start : start + chunk], directions[start : start + chunk],
                                                   need_faces, reach)
        else:
            hit, ray, face = mesh.ray.intersects_location(origins[start : start + chunk],
                                                          directions[start : start + chunk], multiple_hits=False)
        points.append(np.reshape(hit, (-1, 3)))  # no hit at all comes back with shape (0,)
        rays.append(np.asarray(ray, dtype=int) + start)
        faces.append(np.asarray(face, dtype=int))
    return np.concatenate(points), np.concatenate(rays), np.concatenate(faces)


def first_hits_near_first(mesh: trimesh.Trimesh, origins: np.ndarray, directions: np.ndarray, deadline: float | None,
                           reach: float):
    """:func:`first_hits` (faces too) of every ray, found in two passes: all rays with only the faces
    within ``reach`` (m) of their origins, whose hits within ``reach`` are their first; then, in full, only
    the rays without such a hit. Most of an object's rays end within the gripper's reach (across a panel or
    a tatami), so the full query is asked for few. (Above :data:`BRUTE_FORCE_FACES` trimesh's r-tree
    answers every query in full: one pass.)"""
    if len(mesh.faces) > BRUTE_FORCE_FACES:
        return first_hits(mesh, origins, directions, deadline)
    points, rays, faces = first_hits(mesh, origins, directions, deadline, reach=reach)
    near = np.einsum("ij,ij->i", points - origins[rays], directions[rays]) <= reach  # the distance the query compares
    rest = np.setdiff1d(np.arange(len(origins)), rays[near])
    far_points, far_rays, far_faces = first_hits(mesh, origins[rest], directions[rest], deadline)
    return (np.concatenate([points[near], far_points]), np.concatenate([rays[near], rest[far_rays]]),
            np.concatenate([faces[near], far_faces]))

