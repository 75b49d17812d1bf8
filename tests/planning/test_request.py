"""What plan() is asked, checked once: the request's checks, the thickness modes, its seed, and the sampler
registry."""

import dataclasses

import numpy as np
import pytest

import mjcplan
from mjcplan.errors import ParameterError
from mjcplan.planning import samplers
from mjcplan.planning.request import PlanningRequest, check_thickness_mode
from mjcplan.planning.rrt import RRTLimits, RRTSettings


def test_the_defaults_are_the_papers_limits_and_our_planner():
    request = PlanningRequest()
    assert (request.thickness, request.sampler, request.friction, request.seed) == ("dynamic", "project", "kinetic", 0)
    assert request.limits == RRTLimits(10000, 350, 100.0) and request.settings is None
    assert request.grip_margin == 1.0  # no margin unless asked: the paper's problem
    assert PlanningRequest(thickness=np.float32(0.015)).thickness_mode == "0.015"
    with pytest.raises(dataclasses.FrozenInstanceError):
        request.seed = 3


@pytest.mark.parametrize("changes, words", [
    ({"thickness": "thick"}, "thickness must be 'dynamic' or a number of metres"),
    ({"thickness": -0.01}, "must be > 0 m"),
    ({"thickness": 1.5}, "is it in cm"),
    ({"sampler": "gaussian"}, "unknown sampler 'gaussian': use one of project, uniform"),
    ({"friction": "viscous"}, "unknown friction model 'viscous'"),
    ({"seed": -1}, "seed"),
    ({"seed": 1.5}, "seed"),
    ({"limits": (100, 10, 5.0)}, "limits must be an RRTLimits"),
    ({"settings": {"goal_bias": 0.2}}, "settings must be an RRTSettings"),
    ({"max_grasps": 0}, "max_grasps"),
    ({"grip_margin": 0}, "grip_margin must be a share of the grip force in (0, 1]"),
    ({"grip_margin": 1.5}, "grip_margin is a share of the grip force"),
    ({"margin_time": -1.0}, "margin_time"),
])
def test_a_bad_choice_is_one_line_naming_it(changes, words):
    with pytest.raises(ParameterError, match=words.replace("(", r"\(")) as err:
        PlanningRequest(**changes)
    assert "\n" not in str(err.value)


def test_a_generator_seed_draws_one_integer_reproducibly():
    first = PlanningRequest(seed=np.random.default_rng(7)).seed
    assert isinstance(first, int) and first == PlanningRequest(seed=np.random.default_rng(7)).seed
    assert first != PlanningRequest(seed=np.random.default_rng(8)).seed


def test_plan_checks_its_request_before_any_work(scenes):
    with pytest.raises(ParameterError, match="unknown sampler"):
        mjcplan.plan(scenes["cabinet_upright"], sampler="nope", max_grasps=1)
    with pytest.raises(ParameterError, match="takes a Scene"):
        mjcplan.plan("cabinet_upright")


def test_a_registered_sampler_is_planned_with_by_name(scenes):
    """A new sampler is one registered factory: plan(sampler=NAME) builds it for every grasp it tries."""
    made = []

    @samplers.register_sampler("counting")
    def counting(scene, thickness, grasp_pose):
        made.append(thickness)
        return samplers.projection_sampler(scene, thickness, grasp_pose)

    try:
        scene = scenes["cabinet_upright"]
        ours = mjcplan.plan(scene, sampler="counting", seed=0, optimise_motion=False, max_grasps=1)
        reference = mjcplan.plan(scene, sampler="project", seed=0, optimise_motion=False, max_grasps=1)
    finally:
        del samplers.SAMPLERS["counting"]
    assert made == ["dynamic"] and ours.sampler == "counting"
    assert ours.success and np.array_equal(ours.object_path, reference.object_path)
    with pytest.raises(ParameterError, match="unknown sampler 'counting'"):
        PlanningRequest(sampler="counting")


def test_explicit_settings_replace_the_samplers_own(scenes):
    scene = scenes["cabinet_upright"]
    fine = RRTSettings(rotation_weight=0.3, steer="screw", max_translation_step=0.01, max_rotation_step=np.radians(2.0))
    plan = mjcplan.plan(scene, seed=0, settings=fine, optimise_motion=False, max_grasps=1)
    default = mjcplan.plan(scene, seed=0, optimise_motion=False, max_grasps=1)
    assert plan.success and default.success
    assert plan.attempts[-1].nodes > 2 * default.attempts[-1].nodes  # steps a third as long: more nodes


def test_thickness_modes():
    assert check_thickness_mode("dynamic") == "dynamic"
    assert check_thickness_mode(0.015) == 0.015 and check_thickness_mode(np.float32(0.005)) == pytest.approx(0.005)
    for bad, words in ((0, "> 0 m"), (-0.01, "> 0 m"), (float("nan"), "> 0 m"), (1.5, "is it in cm"),
                       ("thick", "'dynamic' or a number"), ("0.005", "'dynamic' or a number"), (None, "'dynamic' or a number")):
        with pytest.raises(ParameterError, match=words):
            check_thickness_mode(bad)
