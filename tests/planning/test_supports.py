"""Supports that carry the object touch it, at every crust thickness (docs/design.md §6, §7).

The validity check balances each crust pose where a stiff arm executes it, lowered onto its nearest
support (``CrustConstraint.settle``), on the supports that touch there. So a path planned in a thick crust
never leans on a support it hovers above, and a thicker crust only gives the planner more room.

- The ramp (tests/planning/data/ramp_push.xml): a box pushed up a 12° ramp onto a 4 cm platform. In the
  default (dynamic, about 1.5 cm) crust its path used to run up to 13 mm above the ramp, where nothing
  touched: at 2.5 kg the hand carried the whole box; at 4 kg, more than the grip holds alone, no grasp's
  settled path had a kinetic balance (16 grasps failed in 21 s).
- cabinet_lower_table in a fixed 3 cm crust with kinetic friction: it did not plan in 100 s (7 grasps, their
  paths 15 mm above the table, the middle of the crust); it planned on the first grasp in 5-6 s once the
  check settled each pose, but still took 1000-4000 iterations at 1-3 cm (1 of 3 seeds in 10 s), where 0.5 cm
  took tens: the projection left poses anywhere in the crust, which settled onto one corner, tilted. Projected
  within the supports' touching gap (``ProjectSampler.on_supports``), it plans in 7-33 iterations (seeds 0-2)
  at 0.5, 1.5 and 3 cm and dynamic alike.
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest

import mjcplan
from mjcplan.planning.constraints import SUPPORT_GAP, touching

RAMP = Path(__file__).parent / "data" / "ramp_push.xml"


def _on_supports(scene, plan, thickness: float) -> None:
    """The plan succeeded and its executed path touches a support at every pose, 1 cm steps at most."""
    assert plan.success, plan.reason
    assert plan.stats["executed_infeasible"] == 0
    gaps = [mjcplan.classify(scene, pose, thickness).contacts.distances.min() for pose in plan.object_path]
    assert max(gaps) <= SUPPORT_GAP
    steps = np.linalg.norm(np.diff(plan.object_path[:, :3], axis=0), axis=1)
    assert steps.max() <= 0.0105  # settling kept the spacing (1 cm), inserting poses where needed


def _leans_on_the_slope(scene, plan) -> int:
    """How many poses touch nothing but the ramp's slope."""
    slope = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_GEOM, "ramp_slope")
    return sum(set(touching(mjcplan.classify(scene, pose, 0.01).contacts).geoms.tolist()) == {slope}
               for pose in plan.object_path)


def test_the_ramp_plans_at_the_default_thickness_on_its_supports_and_replays():
    scene = mjcplan.load_scene(RAMP)
    plan = mjcplan.plan(scene, seed=0, limits=mjcplan.RRTLimits(max_time=60))
    _on_supports(scene, plan, 0.03)
    assert _leans_on_the_slope(scene, plan) >= 5
    report = mjcplan.replay(scene, plan)  # the friction grasp at 30 N
    assert report.ok, report.verdict


def test_the_ramp_with_a_box_heavier_than_the_grip_holds_plans(tmp_path):
    """At 4 kg (39 N: the grip's 36 N of shear cannot hold it alone) only a path on the ramp balances."""
    heavy = tmp_path / "ramp_push_4kg.xml"
    xml = RAMP.read_text().replace('mass="2.5"', 'mass="4"')
    xml = xml.replace('file="../../../mjcf/', f'file="{RAMP.parents[3]}/mjcf/')  # written elsewhere: absolute includes
    heavy.write_text(xml)
    scene = mjcplan.load_scene(heavy)
    assert scene.object.mass == 4.0
    plan = mjcplan.plan(scene, seed=0, optimise_motion=False, limits=mjcplan.RRTLimits(max_time=60))
    _on_supports(scene, plan, 0.03)
    assert plan.stats["grasps_tried"] <= 2 and _leans_on_the_slope(scene, plan) >= 5


@pytest.mark.parametrize("thickness", [0.005, 0.015, 0.03])
def test_cabinet_plans_as_fast_in_a_thick_crust_as_in_a_thin_one(scenes, thickness):
    """A thicker crust is not harder: the first grasp within 300 iterations at every fixed thickness (7 at
    seed 0 now; 1000-4000 at 1.5 and 3 cm when the projection aimed at the crust's middle)."""
    scene = scenes["cabinet_lower_table"]
    plan = mjcplan.plan(scene, thickness=thickness, seed=0, optimise_motion=False, max_grasps=1,
                        limits=mjcplan.RRTLimits(max_iterations=300, max_time=100))
    _on_supports(scene, plan, thickness)
    assert plan.stats["grasps_tried"] == 1


def test_the_projection_lands_on_the_supports_with_kinetic_friction(scenes):
    """``on_supports``: every projected pose within the touching gap of the environment, never deeper in a
    3 cm crust; the crust's own band (the paper's static check) lands in its middle."""
    from mjcplan.contact.crust import PENETRATION_TOLERANCE
    from mjcplan.planning.constraints import CrustConstraint
    from mjcplan.planning.samplers import ProjectSampler

    scene = scenes["cabinet_lower_table"]
    grasp = mjcplan.candidate_grasps(scene)[0].grasp.tcp_in_object
    crust = CrustConstraint(scene, 0.03)
    box = ProjectSampler(scene.start_pose[:3] - 0.1, scene.start_pose[:3] + 0.1, crust, grasp[:3])
    rng = np.random.default_rng(0)
    gaps = {}
    for name, sampler in (("crust", box), ("supports", box.on_supports())):
        found = []
        for _ in range(200):
            pose = scene.start_pose.copy()
            pose[:3] += rng.uniform(-0.02, 0.02, 3) + (0.0, 0.0, 0.02)
            refined = sampler.refine(pose, rng)
            if refined is not None:
                found.append(mjcplan.classify(scene, refined, 0.03).contacts.distances.min())
        gaps[name] = np.array(found)
    assert len(gaps["supports"]) >= 150 and len(gaps["crust"]) >= 150
    assert gaps["supports"].min() >= -PENETRATION_TOLERANCE and gaps["supports"].max() <= SUPPORT_GAP
    assert np.median(gaps["crust"]) > 5 * SUPPORT_GAP  # near the middle of the 3 cm crust, where it settles tilted
