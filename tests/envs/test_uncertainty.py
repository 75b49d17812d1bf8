"""The uncertainty set: ranges validated, one trial's draw the same every time, each factor changing the
replay model as documented."""

import math

import numpy as np
import pytest

from mjcplan.envs.model import build_physics_model
from mjcplan.envs.uncertainty import SCALE_FACTORS, Perturbation, Uncertainty, draw, perturbation_fields
from mjcplan.errors import ParameterError


def test_the_standard_set_is_the_documented_one():
    u = Uncertainty()
    assert u.pad_friction == u.support_friction == u.object_friction == (0.8, 1.2)
    assert u.mass == (0.9, 1.1) and u.grip_force == (0.8, 1.2) and u.base_stiffness == (0.8, 1.2)
    assert u.position == 0.01 and math.isclose(u.yaw, math.radians(2.0))
    assert u.perception_position == 0.002 and math.isclose(u.perception_yaw, math.radians(0.5))


@pytest.mark.parametrize("changes, match", [
    ({"mass": (1.2, 0.8)}, "low <= high"), ({"mass": (0.0, 1.0)}, "0 < low"), ({"mass": 1.1}, "pair"),
    ({"pad_friction": (np.nan, 1.0)}, "finite"), ({"position": -0.01}, ">= 0"), ({"yaw": "a"}, "half-width"),
    ({"yaw": 2.0}, "radians"), ({"position": 0.5}, "another task")])
def test_bad_ranges_are_one_line_errors(changes, match):
    with pytest.raises(ParameterError, match=match) as err:
        Uncertainty(**changes)
    assert "\n" not in str(err.value)


def test_a_trial_draws_the_same_world_every_time_and_within_its_ranges():
    u = Uncertainty()
    draws = [draw(u, 3, k) for k in range(200)]
    assert draw(u, 3, 17) == draws[17] and draw(u, 4, 17) != draws[17]
    for name in SCALE_FACTORS:
        values = np.array([getattr(p, name) for p in draws])
        low, high = getattr(u, name)
        assert values.min() >= low and values.max() <= high and values.max() - values.min() > 0.8 * (high - low)
    offsets = np.array([[p.dx, p.dy] for p in draws])
    assert np.abs(offsets).max() <= 0.01 and np.abs(offsets).max() > 0.009
    assert max(abs(p.dyaw) for p in draws) <= math.radians(2.0)
    assert all(p == Perturbation() for p in (draw(Uncertainty.nominal(), 0, k) for k in range(5)))
    with pytest.raises(ParameterError, match="seed"):
        draw(u, -1, 0)


def test_only_keeps_one_factor():
    u = Uncertainty().only("mass", 1.1)
    assert u.mass == (1.1, 1.1) and u.pad_friction == (1.0, 1.0) and u.position == 0.0
    assert Uncertainty().only("position", 0.01).position == 0.01
    with pytest.raises(ParameterError, match="unknown uncertainty factor"):
        Uncertainty().only("colour", 1.0)
    assert set(perturbation_fields()) >= {"dx", "dy", "dyaw", *SCALE_FACTORS}


def test_each_factor_changes_the_model_as_stated(scenes):
    scene = scenes["cabinet_upright"]
    nominal = build_physics_model(scene)
    p = Perturbation(pad_friction=1.2, support_friction=0.8, object_friction=1.1, mass=0.9, grip_force=0.5, base_stiffness=1.2)
    model = build_physics_model(scene, perturbation=p)
    pads = [model.geom(n).id for n in ("left_pad", "right_pad")]
    body = model.body("object").id
    objects = np.flatnonzero(model.geom_bodyid == body)
    table = model.geom("table_top").id if "table_top" in [model.geom(i).name for i in range(model.ngeom)] else None
    assert np.allclose(model.geom_friction[pads, 0], 1.2 * nominal.geom_friction[pads, 0])
    assert np.allclose(model.geom_friction[objects, 0], 1.1 * nominal.geom_friction[objects, 0])
    if table is not None:
        assert np.isclose(model.geom_friction[table, 0], 0.8 * nominal.geom_friction[table, 0])
    assert np.allclose(model.geom_friction[:, 1:], nominal.geom_friction[:, 1:])  # torsion and rolling as written
    assert np.isclose(model.body_mass[body], 0.9 * nominal.body_mass[body])
    assert np.allclose(model.body_inertia[body], 0.9 * nominal.body_inertia[body])
    grip = model.actuator("gripper").id
    assert np.allclose(model.actuator_forcerange[grip], 0.5 * nominal.actuator_forcerange[grip])
    for joint in ("compliance_x", "compliance_y"):
        j = model.joint(joint).id
        assert np.isclose(model.jnt_stiffness[j], 1.2 * nominal.jnt_stiffness[j])
    others = np.setdiff1d(np.arange(model.nbody), [body])
    assert np.array_equal(model.body_mass[others], nominal.body_mass[others])
