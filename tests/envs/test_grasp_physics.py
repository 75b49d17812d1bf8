"""The friction grasp in physics (mjcplan.replay, grasp="friction"): a 1 kg bar lifted off a pedestal and
held in the air by the two pads alone, at the gripper's 30 N.

The plan is built by hand (a straight 3 cm lift, the IK of the motion stage), not by the planner: a lift
off every support is exactly what the planner refuses, and these tests are about the grasp."""

import numpy as np
import pytest

import mjcplan
from conftest import ROOT
from mjcplan.grasping.grasps import Grasp, GraspCandidate
from mjcplan.grasping.feasibility import check_grasp
from mjcplan.robot.motion import optimise_robot_motion
from mjcplan.planning.plan import ManipulationPlan
from mjcplan.envs.schedule import ReplayTiming
from mjcplan.envs.replaying import replay
from mjcplan.scene import GRAVITY

BAR = ROOT / "tests" / "scenes" / "held_bar.xml"
# TCP approach straight down (TCP z = -world z), closing along world y: 180 deg about y.
DOWN = np.array([0.0, 0.0, 1.0, 0.0])


def bar_scene(tmp_path, mass=1.0):
    if mass == 1.0:
        return mjcplan.load_scene(BAR)
    xml = BAR.read_text().replace('mass="1"', f'mass="{mass}"').replace('file="../../mjcf/', f'file="{ROOT}/mjcf/')
    path = tmp_path / f"held_bar_{mass:g}kg.xml"
    path.write_text(xml)
    return mjcplan.load_scene(path)


def lift_plan(scene, grasp_x=0.0, lift=0.03, steps=16, torque_limit=True):
    """Grasp the bar from above ``grasp_x`` from its centre and lift it ``lift`` straight up."""
    grasp = Grasp(np.concatenate([[grasp_x, 0.0, 0.0], DOWN]), width=0.03, depth=0.015, index=-1)
    start = scene.start_pose
    check = check_grasp(scene, grasp, start)
    assert check.status == "feasible", check.detail
    candidate = GraspCandidate(grasp, check, check, 0.0, 0.0, 0.0)
    path = np.array([start + np.array([0, 0, lift * i / (steps - 1), 0, 0, 0, 0]) for i in range(steps)])
    forces = np.zeros((steps, 3))
    forces[1:, 2] = scene.object.mass * GRAVITY  # off the pedestal, the hand carries the bar
    trajectory = optimise_robot_motion(scene, candidate, path, forces, torque_limit=torque_limit)
    assert trajectory.success, trajectory.reason
    return ManipulationPlan(True, "", scene.name, "0.01", "project", 0, grasp=grasp, object_path=path,
                            hand_forces=forces, hand_torques=np.zeros((steps, 3)), robot_trajectory=trajectory)


@pytest.fixture(scope="module")
def bar():
    return mjcplan.load_scene(BAR)


def test_held_bar_does_not_creep(bar):
    """5 s in the air at 30 N: the bar moves < 0.5 mm / 0.3 deg in the hand (noslip holds a static grasp)."""
    plan = lift_plan(bar)
    report = replay(bar, plan, grasp="friction", timing=ReplayTiming(hold=5.0), torque_limits="enforced")
    assert report.grasp_model == "friction" and report.grip_force == pytest.approx(30.0)
    assert report.hold_drift < 5e-4, report.hold_drift
    assert report.hold_drift_rotation < np.radians(0.3)
    # Against the planned grasp the TCP is 2-3 mm off: the base leans under the arm's weight before the
    # fingers close (the planner's hinges are at 0); within the verdict's 5 mm.
    assert report.in_hand_slip < 0.005, report.verdict
    # The measured hand force is the bar's weight, to 20 % (the peak is at the start of the lift).
    assert report.peak_hand_force == pytest.approx(bar.object.mass * GRAVITY, rel=0.2)


def test_torsion_beyond_the_grip_turns_the_bar_in_the_hand(bar):
    """Held 15 cm off its centre, the bar's weight asks 1.47 N m about the closing axis; two 30 x 19 mm pads
    at 30 N and mu 0.6 hold at most 2 mu F sqrt(a^2 + b^2) = 0.64 N m: the bar turns and the verdict says so."""
    plan = lift_plan(bar, grasp_x=0.15)
    report = replay(bar, plan, grasp="friction", torque_limits="enforced")
    assert report.in_hand_rotation > np.radians(5.0)  # it turns until its centre lands on the pedestal (~10 deg)
    assert "slip" in report.failures
    assert report.verdict.startswith("FAIL") and "in-hand slip" in report.verdict and "over 5 mm / 3 deg" in report.verdict


def test_the_weld_idealisation_holds_it_anyway(bar):
    plan = lift_plan(bar, grasp_x=0.15)
    report = replay(bar, plan, grasp="weld", torque_limits="enforced")
    assert report.grasp_model == "weld"
    assert report.in_hand_rotation < np.radians(1.0)
    assert report.peak_grasp_wrench[4] == pytest.approx(bar.object.mass * GRAVITY * 0.15, rel=0.15)  # torque about the closing axis


def test_a_goal_in_the_air_fails_after_release(bar):
    """The lifted pose is no rest pose: let go, the bar drops back on the pedestal, 3 cm below the goal."""
    report = replay(bar, lift_plan(bar), grasp="friction", torque_limits="enforced")
    assert "hold" not in report.failures
    assert "rest" in report.failures
    assert "NOT at the goal after release" in report.verdict
    assert report.release_distance >= 0.04  # the hand backed off along its approach


def test_hand_force_over_the_payload_fails(tmp_path):
    heavy = bar_scene(tmp_path, mass=4.0)  # 39 N > 1.05 x 34.3 N
    report = replay(heavy, lift_plan(heavy, torque_limit=False), grasp="weld", torque_limits="reported")
    assert "payload" in report.failures
    assert "over the payload" in report.verdict


def test_bad_grasp_arguments(bar):
    plan = lift_plan(bar, steps=4)
    with pytest.raises(mjcplan.ParameterError, match="grasp must be one of"):
        replay(bar, plan, grasp="glue")
    with pytest.raises(mjcplan.ParameterError, match="grip_force"):
        replay(bar, plan, grip_force=-1)
    with pytest.raises(mjcplan.ParameterError, match="ReplayTiming.hold"):
        ReplayTiming(hold=float("nan"))


def test_after_release_the_object_must_stand_by_itself():
    """The case of tests/scenes/case_no_wall.xml cannot stand at its goal (its centre of mass is past its
    edge) and its grasp holds the lid 58 mm in from its edge. The hand backs off until its pads clear the
    material, and the case falls: the rest clause fails. Without a back-off the pad keeps pressing on the
    lid and the case stays: that is not letting go, and fails too (it once read "at the goal")."""
    scene = mjcplan.load_scene(ROOT / "tests" / "scenes" / "case_no_wall.xml")
    plan = mjcplan.plan(scene, thickness="dynamic", seed=0)
    assert plan.success, plan.reason
    backed_off = replay(scene, plan)
    assert backed_off.failures == ("rest",) and backed_off.rest_position_error > 0.1, backed_off.verdict
    assert backed_off.hand_force_after_release <= 0.5
    stayed = replay(scene, plan, timing=ReplayTiming(back_off=0.0))
    assert stayed.failures == ("rest",) and stayed.rest_position_error < 0.02, stayed.verdict
    assert stayed.hand_force_after_release > 2.0 and "NOT let go" in stayed.verdict
