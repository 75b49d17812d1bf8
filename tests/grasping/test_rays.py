"""The annotation's ray queries against trimesh's: the short queries within a reach and the two-pass query,
and the query against all faces without the r-tree (ties between faces included)."""

import numpy as np
import pytest
import trimesh

from mjcplan.grasping import rays as ray_queries


@pytest.mark.parametrize("name", ["tatami_flip", "cabinet_upright"])
def test_rays_within_a_reach_find_the_full_querys_first_hits(scenes, name):
    """The annotation's short ray queries: every first hit within ``reach`` is the full query's (location
    and face normal, bit for bit), and the two-pass query is the full one for every ray."""
    from mjcplan.grasping import rays as grasps_module

    mesh = scenes[name].object.mesh
    rng = np.random.default_rng(5)
    points, faces = trimesh.sample.sample_surface(mesh, 2000, seed=5)
    inward = -mesh.face_normals[faces]
    directions = np.concatenate([inward, rng.normal(size=(2000, 3))])
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    origins = np.concatenate([points + 1e-6 * inward, points + 0.01 * inward])
    full = grasps_module.first_hits(mesh, origins, directions, None)
    by_ray = {int(r): (p, mesh.face_normals[f]) for p, r, f in zip(*full)}
    reach = 0.03
    short = grasps_module.first_hits(mesh, origins, directions, None, reach=reach)
    within = 0
    for p, r, f in zip(*short):
        if np.dot(p - origins[r], directions[r]) <= reach:
            within += 1
            assert np.array_equal(p, by_ray[int(r)][0]) and np.array_equal(mesh.face_normals[f], by_ray[int(r)][1])
    assert within > 500
    two_pass = grasps_module.first_hits_near_first(mesh, origins, directions, None, reach)
    assert sorted(two_pass[1].tolist()) == sorted(by_ray)
    for p, r, f in zip(*two_pass):
        assert np.array_equal(p, by_ray[int(r)][0]) and np.array_equal(mesh.face_normals[f], by_ray[int(r)][1])


@pytest.mark.parametrize("name", ["tatami_flip", "cabinet_upright", "cabinet_lower_table"])
def test_rays_against_all_faces_are_trimeshs_first_hits(scenes, name):
    """The annotation's ray query without the r-tree: the same hits and faces, also where faces tie (the
    cabinet's panels meet; there the pick follows trimesh's r-tree order without asking trimesh)."""
    mesh = scenes[name].object.mesh
    points, faces = trimesh.sample.sample_surface(mesh, 3000, seed=3)
    normals = mesh.face_normals[faces]
    origins = points - normals * 1e-6
    expected = mesh.ray.intersects_location(origins, -normals, multiple_hits=False)
    got = ray_queries.first_hits_all_faces(mesh, origins, -normals)
    a, b = np.argsort(expected[1]), np.argsort(got[1])
    np.testing.assert_array_equal(expected[1][a], got[1][b])
    np.testing.assert_array_equal(expected[0][a], got[0][b])
    np.testing.assert_array_equal(expected[2][a], got[2][b])
    if name.startswith("cabinet"):  # the tie-break is what this asks: the panels' rays tie
        from trimesh.ray.ray_triangle import ray_triangle_id

        _, rays, locations = ray_triangle_id(mesh.triangles, origins, -normals, tree=mesh.triangles_tree,
                                             triangles_normal=mesh.face_normals)
        first = {}
        for ray, distance in zip(rays, np.linalg.norm(locations - origins[rays], axis=1)):
            first.setdefault(ray, []).append(distance)
        assert sum(sorted(d)[:2].count(min(d)) == 2 for d in first.values()) > 50  # rays with two first hits
