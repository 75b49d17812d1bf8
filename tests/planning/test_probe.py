"""The feasibility probe of `mjcplan check`: a built-in task passes its direct motion; a crate too heavy to
slide and a goal outside the planner's crust are refused, each for the reason the planner would give."""

import json

import mujoco
import numpy as np
import pytest

import mjcplan
from mjcplan.cli.parser import main
from mjcplan.contact.contacts import ContactSet
from mjcplan.contact.crust import classify
from mjcplan.contact.statics import DEFAULT_FRICTION
from mjcplan.outcomes import RejectionKind, RRTStatus
from mjcplan.planning.check import check_scene, format_check
from mjcplan.planning.probe import FAIL, FORCE_KINDS, OK, WARN, least_force_any_grip
from mjcplan.tasks import scene_path

SLIDE = 1.0 / np.sqrt(1.0 + DEFAULT_FRICTION**2) * DEFAULT_FRICTION  # least force per newton of weight to slide it


def crate_variant(tmp_path, name, mass=None, goal_dz=0.0):
    """crate_push written by MjSpec with the crate's mass and its goal's height changed."""
    spec = mujoco.MjSpec.from_file(str(scene_path("crate_push")))
    if mass is not None:
        model = spec.compile()
        scale = mass / model.body_mass[model.body("object").id]
        for geom in spec.body("object").geoms:
            geom.density = geom.density * scale
    key = spec.key("goal")
    qpos = np.array(key.qpos)
    qpos[-5] += goal_dz
    key.qpos = qpos
    path = tmp_path / f"{name}.xml"
    path.write_text(spec.to_xml())
    return mjcplan.load_scene(path)


@pytest.fixture(scope="module")
def crate():
    return mjcplan.load_scene("crate_push")


@pytest.fixture(scope="module")
def crate_check(crate):
    return check_scene(crate)


def test_the_crate_push_passes_its_direct_motion(crate_check, crate):
    """The direct motion is the planned one (a slide): the first candidate passes, the hand pulls at least
    the kinetic friction's least force and less than the payload, and the base travels with the crate."""
    scene = crate
    probe = crate_check.probe
    assert crate_check.verdict == OK and probe.verdict == OK and probe.ends_valid == probe.ends_checked > 0
    first = probe.grasps[0]
    assert first.passed and first.rank == 0 and len(probe.grasps) == 1  # one passing grasp decides
    assert SLIDE * scene.object.weight - 0.5 < first.peak_hand_force < scene.robot.max_hand_force
    travel = first.base_travel[1] - first.base_travel[0]
    assert travel == pytest.approx(0.4, abs=1e-6)  # the 40 cm slide, the TCP beside the arm all the way
    assert format_check(crate_check).splitlines()[-1].startswith(
        f"OK: the task can be attempted ({crate_check.feasible_both} grasps feasible at both ends); the direct motion "
        f"passes the probe with grasp #{first.grasp}")
    assert probe.time < 30.0


def test_least_force_any_grip_is_the_sliding_bound(crate):
    """At rest the table carries the crate (0 N); pushed along x the hand must at least overcome kinetic
    friction: μ W / sqrt(1 + μ²), pulling up at atan μ; without supports, the weight."""
    scene = crate
    contacts = classify(scene, scene.start_pose, 0.005).contacts
    assert least_force_any_grip(scene, scene.start_pose, contacts) == pytest.approx(0.0, abs=1e-6)
    ahead = scene.start_pose.copy()
    ahead[0] += 0.04
    assert least_force_any_grip(scene, scene.start_pose, contacts, ahead) == pytest.approx(SLIDE * scene.object.weight, rel=1e-4)
    lifted = least_force_any_grip(scene, scene.start_pose, ContactSet.empty())
    assert lifted == pytest.approx(scene.object.weight, rel=1e-9)


def test_a_crate_too_heavy_to_slide_warns_and_says_why(tmp_path, capsys):
    """10 kg: sliding it needs 43.9 N whatever the grip (payload 34.3 N). The ends hold (the table carries
    it), so the check does not fail (exit 0), but the direct motion fails for every probed grasp at its
    first step, and the finding says it is too heavy."""
    scene = crate_variant(tmp_path, "crate_10kg", mass=10.0)
    assert main(["check", str(scene.path), "--json", "-q"]) == 0
    check = json.loads(capsys.readouterr().out)
    probe = check["probe"]
    assert check["ok"] and check["verdict"] == WARN == probe["verdict"] and probe["ends_valid"] == probe["ends_checked"]
    assert len(probe["grasps"]) == 3 and not any(p["passed"] for p in probe["grasps"])
    for p in probe["grasps"]:
        assert p["kind"] in FORCE_KINDS and p["fraction"] == 0.0
        assert p["any_grip_force"] == pytest.approx(SLIDE * scene.object.weight, rel=1e-3)
        assert p["any_grip_force"] > scene.robot.max_hand_force
    assert "too heavy to move this way" in probe["findings"][0] and "43.9 N" in probe["findings"][0]
    assert probe["reason"].startswith("the direct motion fails for the 3 best grasps")


def test_a_goal_outside_the_planners_crust_fails_as_the_planner_does(tmp_path):
    """The goal 3 mm above the table: in the check's 5 mm crust, outside a 1 mm one. With the planner's crust
    at 1 mm no grasp passes the planner's first check at the goal: FAIL, and the planner agrees (its RRT
    stops at the goal, for every grasp)."""
    scene = crate_variant(tmp_path, "crate_goal_up", goal_dz=0.003)
    check = check_scene(scene, 0.005, probe_thickness=0.001)
    assert not check.ok and check.verdict == FAIL and check.probe.verdict == FAIL and check.probe.ends_valid == 0
    assert check.probe.end_rejections == {f"goal: {RejectionKind.NO_CONTACT}": check.feasible_both}
    assert check.reason.startswith(f"no grasp of {check.feasible_both} feasible at both ends passes the planner's first check")
    assert "not in the planner's crust" in check.probe.findings[0]
    last = format_check(check).splitlines()[-1]
    assert last == f"FAIL: {check.reason}" and check.to_dict()["verdict"] == FAIL
    plan = mjcplan.plan(scene, thickness=0.001, max_grasps=1, optimise_motion=False)
    assert not plan.success and plan.attempts[0].status == RRTStatus.GOAL_INVALID


def test_the_probe_solves_no_ik_the_check_solved(crate, crate_check, monkeypatch):
    """The candidates' ranking (the planner's order) takes check_scene's IK at start and goal: asked to
    solve one again, this run would raise."""
    from mjcplan.planning.probe import probe_scene

    def solve_again(*args):
        raise AssertionError("ik_check called again")

    monkeypatch.setattr("mjcplan.grasping.ranking.ik_check", solve_again)
    again = probe_scene(crate, crate_check)
    assert [p.grasp for p in again.grasps] == [p.grasp for p in crate_check.probe.grasps]


def test_a_mesh_object_is_checked_and_probed_like_boxes():
    """The wedge (a mesh geom and a box) goes through the static checks and the probe: the pads' patch
    casts rays that miss the mesh, which used to end the check with a traceback. With the pads' centre-of-pressure
    margin the direct motion asks more of the three best grasps' pads than they hold (the planner finds another
    path: tests/scenes/wedge_slide.xml), so the probe warns, and says why."""
    from conftest import TEST_SCENES

    result = check_scene(mjcplan.load_scene(TEST_SCENES / "wedge_slide.xml"))
    assert result.ok and result.verdict == WARN, format_check(result)
    assert result.feasible_both > 0 and result.probe is not None
    assert "the grasp cannot transmit the wrench" in format_check(result)


def test_a_gripper_collision_on_the_direct_motion_is_named_as_one(scenes):
    """The probe's finding for an IK failure whose cause is the gripper cutting the environment says that,
    not that the wrist does not reach."""
    from mjcplan.planning.probe import IK_FAILURE, GraspProbe, _motion_finding

    probe = GraspProbe(152, 0, IK_FAILURE, 0.1, np.nan, "gripper collision: gripper cuts lower_table_top",
                       20.0, (0.0, 0.1))
    text = _motion_finding(scenes["tatami_flip"], probe)
    assert "gripper cuts lower_table_top" in text and "pass through the environment" in text
    assert "does not reach" not in text
    reach = _motion_finding(scenes["tatami_flip"], GraspProbe(3, 0, IK_FAILURE, 0.1, np.nan, "no IK", 20.0, (0.0, 0.1)))
    assert "does not reach the grasp" in reach
