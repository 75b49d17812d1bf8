"""Supports that carry the object touch it, at every crust thickness (docs/design.md §6, §7).

The validity check balances each crust pose where a stiff arm executes it, lowered onto its nearest
support (``CrustConstraint.settle``), on the supports that touch there. So a path planned in a thick crust
never leans on a table it hovers above, and a thicker crust only gives the planner more room.

- The ramp (tests/planning/data/ramp_push.xml): a 4 kg box, heavier than the grip can hold alone, pushed up
  a 12° ramp onto a 4 cm platform. The path planned in the default (dynamic, about 1.5 cm) crust used to
  run up to 13 mm above the ramp, where nothing touched: no grasp's settled path had a kinetic balance.
- cabinet_lower_table in a fixed 3 cm crust with kinetic friction: it did not plan in 100 s (its paths
  hovered 15 mm above the table, the middle of the crust); it plans on the first grasp.
"""

from pathlib import Path

import numpy as np
import pytest

import mjcplan
from mjcplan.planning.constraints import SUPPORT_GAP, touching

RAMP = Path(__file__).parent / "data" / "ramp_push.xml"




@pytest.fixture(scope="module")
def ramp():
    return mjcplan.load_scene(RAMP)


def _check_on_supports(scene, plan, thickness):
    assert plan.success, plan.reason
    assert plan.stats["executed_infeasible"] == 0
    gaps = [mjcplan.classify(scene, pose, thickness).contacts.distances.min() for pose in plan.object_path]
    assert max(gaps) <= SUPPORT_GAP  # the whole executed path touches a support
    steps = np.linalg.norm(np.diff(plan.object_path[:, :3], axis=0), axis=1)
    assert steps.max() <= 0.0105  # settling kept the path's spacing (1 cm), inserting poses where needed


def test_the_ramp_plans_at_the_default_thickness_on_touching_supports(ramp):
    plan = mjcplan.plan(ramp, seed=0, optimise_motion=False, limits=mjcplan.RRTLimits(max_time=60))
    _check_on_supports(ramp, plan, 0.03)
    assert plan.stats["grasps_tried"] <= 2
    # Up the slope the box leans on the ramp: some poses touch nothing but ramp_slope.
    slope = mujoco_geom(ramp, "ramp_slope")
    on_slope = [set(touching(mjcplan.classify(ramp, p, 0.01).contacts).geoms.tolist()) == {slope} for p in plan.object_path]
    assert sum(on_slope) >= 5


def test_cabinet_plans_in_a_fixed_3_cm_crust_with_kinetic_friction(scenes):
    """Table I's limits (100 s); measured 4.6 s on the first grasp, where before no grasp planned."""
    scene = scenes["cabinet_lower_table"]
    plan = mjcplan.plan(scene, thickness=0.03, seed=0, optimise_motion=False, limits=mjcplan.RRTLimits(max_time=100))
    _check_on_supports(scene, plan, 0.03)
    assert plan.stats["grasps_tried"] == 1


def mujoco_geom(scene, name):
    import mujoco

    return mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_GEOM, name)
