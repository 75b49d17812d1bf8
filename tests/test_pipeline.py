"""plan()'s arguments and small pieces, without planning (plans themselves are tests/test_planning.py's):
thickness modes, refused arguments before any work, the metric weight."""

import time

import numpy as np
import pytest

import mjcplan
from mjcplan.errors import ParameterError
from mjcplan.pipeline import check_thickness_mode, rotation_weight


@pytest.fixture(scope="module")
def scene():
    return mjcplan.load_scene("cabinet_upright")


def test_thickness_modes():
    assert check_thickness_mode("dynamic") == "dynamic"
    assert check_thickness_mode(0.015) == 0.015 and check_thickness_mode(np.float32(0.005)) == pytest.approx(0.005)
    for bad, words in ((0, "> 0 m"), (-0.01, "> 0 m"), (float("nan"), "> 0 m"), (1.5, "is it in cm"),
                       ("thick", "'dynamic' or a number"), ("0.005", "'dynamic' or a number"), (None, "'dynamic' or a number")):
        with pytest.raises(ParameterError, match=words):
            check_thickness_mode(bad)


@pytest.mark.parametrize("kwargs, words", [
    ({"sampler": "gaussian"}, "unknown sampler 'gaussian'"),
    ({"friction": "viscous"}, "unknown friction model 'viscous'"),
    ({"thickness": 3.0}, "is it in cm"),
])
def test_bad_arguments_are_refused_before_any_work(scene, kwargs, words):
    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match=words):
        mjcplan.plan(scene, **kwargs)
    assert time.perf_counter() - t0 < 0.5  # refused up front: no grasp filtering, no RRT


def test_no_candidate_grasp_is_a_failed_plan_with_its_reason(scene):
    result = mjcplan.plan(scene, grasps=[])
    assert not result.success and result.reason == "no grasp is reachable without collision at both start and goal"
    assert result.object_path.shape == (0, 7) and result.scene_name == "cabinet_upright"


def test_the_rotation_weight_is_half_the_objects_reach_from_its_centre_of_mass(scene):
    radius = np.linalg.norm(scene.object.mesh.vertices - scene.object.com, axis=1).max()
    assert rotation_weight(scene) == pytest.approx(radius / 2)
    assert 0.1 < rotation_weight(scene) < 1.0  # m per rad: of the cabinet's size
