"""Probe poses along the start-to-goal motion, lowered into the crust, and the least hand force a grasp needs
at a pose (the lever term of the grasp score): nothing resting on the table, μW/√(1+μ²) pushed along it,
nothing possible in the air."""

import numpy as np
import pytest

import mjcplan
from mjcplan.contact.crust import CONTACT, classify
from mjcplan.contact.statics import DEFAULT_FRICTION
from mjcplan.grasping.probes import PROBE_STEP, least_hand_force, probe_motions, probe_poses
from mjcplan.poses import rotation_angle, screw_interpolate

FRACTIONS = (0.1, 0.5, 0.9)


@pytest.mark.parametrize("name", ["cabinet_upright", "tatami_flip"])
def test_probes_are_the_screw_motion_lowered_into_the_crust(scenes, name):
    """At each fraction the probe is the screw motion's pose moved only vertically, and it lies in the crust
    (in contact, not in collision): the tatami's half-turn flip comes down 2.5 cm onto the table at its middle."""
    scene = scenes[name]
    for fraction, probe in zip(FRACTIONS, probe_poses(scene, FRACTIONS, thickness=0.01)):
        on_path = screw_interpolate(scene.start_pose, scene.goal_pose, fraction)
        np.testing.assert_array_equal(np.delete(probe, 2), np.delete(on_path, 2))
        assert abs(probe[2] - on_path[2]) < 0.5
        assert classify(scene, probe, 0.01).status == CONTACT
    middle = probe_poses(scene, (0.5,))[0]
    if name == "tatami_flip":
        assert middle[2] - screw_interpolate(scene.start_pose, scene.goal_pose, 0.5)[2] == pytest.approx(-0.025, abs=1e-3)


def test_each_probe_motion_goes_one_probe_step_along_the_turn(scenes):
    scene = scenes["cabinet_upright"]
    motions = probe_motions(scene, FRACTIONS)
    ahead = probe_poses(scene, tuple(f + PROBE_STEP for f in FRACTIONS))
    turn = rotation_angle(scene.start_pose, scene.goal_pose)
    assert turn == pytest.approx(np.pi / 2, abs=1e-6)  # the cabinet is stood up
    for (here, next_pose), expected in zip(motions, ahead):
        np.testing.assert_array_equal(next_pose, expected)
        assert rotation_angle(here, next_pose) == pytest.approx(PROBE_STEP * turn, rel=1e-9)


def test_least_hand_force_resting_pushed_and_in_the_air(scenes):
    scene = scenes["tatami_unload"]
    grasp = mjcplan.candidate_grasps(scene)[0].grasp
    start = scene.start_pose
    assert least_hand_force(scene, grasp, start) < 1e-6  # the table carries the tatami
    pushed = start.copy()
    pushed[0] += 0.005  # 5 mm along the table: its supports slide, with kinetic friction
    mu = DEFAULT_FRICTION
    expected = mu * scene.object.weight / np.sqrt(1 + mu**2)  # the least push also lifts a little
    assert least_hand_force(scene, grasp, start, pushed) == pytest.approx(expected, rel=1e-3)
    crept = start.copy()
    crept[0] += 0.0005  # below SLIP_PER_STEP: resting, not sliding
    assert least_hand_force(scene, grasp, start, crept) < 1e-6
    lifted = start.copy()
    lifted[2] += 0.2  # nothing under it: the edge grasp cannot carry it alone
    assert least_hand_force(scene, grasp, lifted) == np.inf
