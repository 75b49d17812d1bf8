"""Where a scene puts its object's frame changes nothing in planning (docs/design.md §7): the same object,
in the same world places, with its frame moved along its long axis, plans with the same success, length
and step spacing: its steps are spaced at its centre of mass, not its frame's origin."""

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest

import mjcplan
from mjcplan.planning.pipeline import scene_candidates
from mjcplan.planning.space import object_points
from mjcplan.poses import compose, inverse, largest_displacement, rotation

OFFSET = np.array([0.4, 0.0, 0.0])  # m, along the crate's 40 cm length: the new frame is 0.2 m past its end
SEEDS = (0, 1, 2)


def moved_frame_scene(scene, offset, folder) -> Path:
    """``scene`` with its object frame moved to the point ``offset`` (old object frame), written to
    ``folder``: the same geometry and world poses. The object's geoms and sites shift by ``-offset`` in the
    body frame (an explicit inertial too), the body's position by ``offset`` turned by its orientation, and
    every keyframe's free-joint position by ``offset`` turned by that keyframe's orientation."""
    offset = np.asarray(offset, dtype=float)
    spec = mujoco.MjSpec.from_file(str(scene.path))
    body = spec.body("object")
    for element in list(body.geoms) + list(body.sites):
        element.pos = np.asarray(element.pos) - offset
    if body.explicitinertial:
        body.ipos = np.asarray(body.ipos) - offset
    body.pos = np.asarray(body.pos) + rotation(np.r_[0, 0, 0, np.asarray(body.quat)]).apply(offset)
    adr = scene.object.qpos_adr
    for key in spec.keys:
        qpos = np.array(key.qpos)
        qpos[adr : adr + 3] += rotation(qpos[adr : adr + 7]).apply(offset)
        key.qpos = qpos
    path = Path(folder) / f"{scene.name}_frame_moved.xml"
    path.write_text(spec.to_xml())
    return path


def moved_candidates(candidates, offset) -> list:
    """The same grasps (same TCP in the world, same IK) expressed in the moved object frame."""
    shift = inverse(np.concatenate([offset, [1.0, 0.0, 0.0, 0.0]]))
    return [dataclasses.replace(c, grasp=dataclasses.replace(c.grasp, tcp_in_object=compose(shift, c.grasp.tcp_in_object)))
            for c in candidates]


@pytest.fixture(scope="module")
def crates(tmp_path_factory):
    """crate_turn as shipped (frame at the centre of its bottom) and with its frame moved by OFFSET, each
    with the same two best grasps."""
    scene = mjcplan.load_scene("crate_turn")
    moved = mjcplan.load_scene(moved_frame_scene(scene, OFFSET, tmp_path_factory.mktemp("frame")))
    candidates = list(scene_candidates(scene)[:2])
    return (scene, candidates), (moved, moved_candidates(candidates, OFFSET))


def test_the_moved_scene_is_the_same_object_in_the_same_places(crates):
    (scene, _), (moved, _) = crates
    shift = np.concatenate([OFFSET, [1.0, 0.0, 0.0, 0.0]])
    for name in ("start_pose", "goal_pose"):
        assert np.allclose(getattr(moved, name), compose(getattr(scene, name), shift), atol=1e-9)
    assert np.allclose(moved.object.com, scene.object.com - OFFSET, atol=1e-12)
    assert moved.object.mass == pytest.approx(scene.object.mass)
    assert np.allclose(np.sort(moved.object.mesh.vertices, axis=0), np.sort(scene.object.mesh.vertices - OFFSET, axis=0))
    assert np.allclose(object_points(moved), object_points(scene) - OFFSET)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_moved_object_frame_plans_the_same(crates, seed):
    """Same success, path length (the largest displacement of the hull's vertices, summed over the steps)
    within 2 %, step counts within 10 %, and no step moving the centre of mass more than 1 cm. Measured at
    the frame's origin, as before, the moved crate's path had 111 steps against 51 (seed 0)."""
    plans, lengths = [], []
    for scene, candidates in crates:
        plan = mjcplan.plan(scene, seed=seed, grasps=candidates, limits=mjcplan.RRTLimits(max_time=60))
        assert plan.success, plan.reason
        steps = list(zip(plan.object_path[:-1], plan.object_path[1:]))
        assert max(largest_displacement(scene.object.com[None], a, b) for a, b in steps) <= 0.01 + 1e-9
        plans.append(plan)
        lengths.append(sum(largest_displacement(object_points(scene), a, b) for a, b in steps))
    (plan, moved_plan), (length, moved_length) = plans, lengths
    assert moved_length == pytest.approx(length, rel=0.02)
    assert len(moved_plan.object_path) == pytest.approx(len(plan.object_path), rel=0.1)
