"""Every planned path re-checked, pose by pose and step by step, through public functions only.

For each of the four tasks (seed 0, the default planner: dynamic thickness, kinetic friction) the object
path is walked again without the planner's own bookkeeping: each pose is classified in the crust
(:func:`mjcplan.classify` at the thickness the plan records), only the supports within
:data:`~mjcplan.planning.executed.SUPPORT_GAP` carry load, and each step ``path[i] -> path[i + 1]`` gets the force
QP (:func:`mjcplan.contact.statics.solve_hand_force` with the gripper's :class:`~mjcplan.contact.grasp_wrench.GraspWrenchModel`)
with kinetic friction where a contact's material point slides and ``μ − 0.1`` where one support carries
the object alone. A step passes when that QP balances the object within the payload and within what two
pads at the grip force transmit. The same check must reject a tampered path (a pose lifted 5 cm off its
support) and a tampered grip (the grip force halved on the cabinet, whose 54 N the payload cannot lift).
"""

import dataclasses

import numpy as np
import pytest

import mjcplan
from conftest import SCENE_NAMES
from mjcplan.planning.constraints import SINGLE_SUPPORT_MARGIN
from mjcplan.contact.contacts import slip_directions
from mjcplan.contact.crust import CONTACT, classify
from mjcplan.planning.executed import touching
from mjcplan.poses import rotation, transform_points
from mjcplan.contact.statics import DEFAULT_FRICTION, solve_hand_force
from mjcplan.contact.grasp_wrench import GraspWrenchModel

LIMITS = mjcplan.RRTLimits(max_time=60.0)


@pytest.fixture(scope="module")
def planned(scenes):
    return {name: mjcplan.plan(scenes[name], seed=0, limits=LIMITS, optimise_motion=False) for name in SCENE_NAMES}


def path_violations(scene, plan, path=None, grip_force=None):
    """(step index, what failed) for every pose and step of ``path`` (default: the plan's) that is out
    of contact, or whose force balance needs more than the payload or the grip (at ``grip_force``, by
    default the gripper's) gives. Also returns the hand forces found, one per pose."""
    path = plan.object_path if path is None else path
    grasp = plan.grasp
    model = GraspWrenchModel.from_scene(scene, grasp.width, grasp.depth)
    if grip_force is not None:
        model = dataclasses.replace(model, grip_force=grip_force)
    payload = scene.robot.max_hand_force
    violations, forces = [], np.full((len(path), 3), np.nan)
    for i, pose in enumerate(path):
        state = classify(scene, pose, float(plan.thicknesses[i]))
        if state.status != CONTACT:
            violations.append((i, f"not in contact: {state.status}"))
            continue
        contacts = touching(state.contacts)
        directions = slip_directions(pose, path[i + 1], contacts) if i + 1 < len(path) else None
        mu = DEFAULT_FRICTION - SINGLE_SUPPORT_MARGIN if len(contacts) == 1 and i + 1 < len(path) else DEFAULT_FRICTION
        tcp = grasp.tcp_pose(pose)
        com = transform_points(pose, scene.object.com[None, :])[0]
        result = solve_hand_force(scene.object.mass, com, contacts, tcp[:3], payload, mu=mu, grasp=model,
                                  tcp_rotation=rotation(tcp).as_matrix(), sliding_directions=directions)
        if not result.feasible:
            violations.append((i, f"force: {result.reason}"))
            continue
        forces[i] = result.hand_force
        if np.linalg.norm(result.hand_force) > payload + 1e-6:
            violations.append((i, f"hand force {np.linalg.norm(result.hand_force):.1f} N over the payload"))
    return violations, forces


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_every_pose_and_step_is_in_contact_within_the_grip_and_the_payload(scenes, planned, name):
    scene, plan = scenes[name], planned[name]
    assert plan.success, plan.reason
    assert plan.stats["executed_infeasible"] == 0  # no step kept the static force
    assert len(plan.thicknesses) == len(plan.object_path)
    violations, forces = path_violations(scene, plan)
    assert violations == []
    # The re-derived forces are the ones the plan hands to the motion stage and the replay.
    np.testing.assert_allclose(forces, plan.hand_forces, atol=1e-4)
    # The object is never lifted free: the supports carry what the hand does not (most of the cabinet's weight).
    weight = scene.object.mass * 9.81
    if weight > scene.robot.max_hand_force:
        assert np.linalg.norm(forces, axis=1).max() < weight


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_a_pose_lifted_off_its_support_is_rejected(scenes, planned, name):
    scene, plan = scenes[name], planned[name]
    assert plan.success, plan.reason
    path = plan.object_path.copy()
    middle = len(path) // 2
    path[middle, 2] += 0.05
    violations, _ = path_violations(scene, plan, path)
    assert (middle, "not in contact: free") in violations
    assert all(i in (middle - 1, middle) for i, _ in violations)  # its neighbour's step may now slide


# The lower cabinet's plan rests on both tables, so its grip may weaken further: measured at seed 0, its path
# holds at 0.3 of the grip force and breaks on 3 of 52 poses at 0.2 (the upright cabinet's on 13 of 51 at 0.5).
@pytest.mark.parametrize("name, share", [("cabinet_lower_table", 0.15), ("cabinet_upright", 0.5)])
def test_a_weaker_grip_cannot_move_the_cabinet(scenes, planned, name, share):
    scene, plan = scenes[name], planned[name]
    assert plan.success, plan.reason
    weaker = share * scene.robot.gripper_grip_force
    violations, _ = path_violations(scene, plan, grip_force=weaker)
    assert violations and all("grasp cannot transmit" in reason for _, reason in violations)
