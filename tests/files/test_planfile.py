"""Plan files through the API, on a plan made up in memory (no planning): every array and scalar comes
back as saved, a newer version is refused, a NaN and a foreign scene are one-line errors. The CLI's view
of malformed files (missing arrays, wrong shapes, bad headers) is tests/cli/test_robustness.py's."""

import dataclasses
import json

import numpy as np
import pytest

import mjcplan
from mjcplan.errors import PlanFileError
from mjcplan.grasping.grasps import Grasp
from mjcplan.robot.motion import RobotTrajectory
from mjcplan.outcomes import PlanStage, RejectionKind, RRTStatus
from mjcplan.planning.plan import GraspAttempt, ManipulationPlan
from mjcplan.files.planfile import VERSION, check_scene, load_plan, save_plan

STEPS = 6


@pytest.fixture(scope="module")
def scene():
    return mjcplan.load_scene("tatami_flip")


def trajectory(rng, nq: int, torque_limited: bool) -> RobotTrajectory:
    return RobotTrajectory(
        success=True, reason="", qpos=rng.normal(size=(STEPS, nq)), arm_q=rng.normal(size=(STEPS, 10)),
        predicted_torques=rng.normal(size=(STEPS, 7)), torque_limits=np.array([50, 50, 30, 30, 30, 20, 20.0]),
        hand_forces=rng.normal(size=(STEPS, 3)), hand_torques=rng.normal(size=(STEPS, 3)),
        position_errors=rng.uniform(size=STEPS), rotation_errors=rng.uniform(size=STEPS),
        step_times=rng.uniform(size=STEPS), torque_limited=torque_limited)


def made_up_plan(scene) -> ManipulationPlan:
    rng = np.random.default_rng(0)
    quats = rng.normal(size=(STEPS, 4))
    path = np.hstack([rng.normal(size=(STEPS, 3)), quats / np.linalg.norm(quats, axis=1, keepdims=True)])
    return ManipulationPlan(
        True, "", scene.name, "dynamic", "project", 11,
        grasp=Grasp(path[0].copy(), 0.042, 0.03, 17),
        object_path=path, hand_forces=rng.normal(size=(STEPS, 3)), hand_torques=rng.normal(size=(STEPS, 3)),
        static_hand_forces=rng.normal(size=(STEPS, 3)), thicknesses=rng.uniform(0.01, 0.03, STEPS),
        contact_counts=rng.integers(0, 5, STEPS),
        robot_trajectory=trajectory(rng, scene.model.nq, True), baseline_trajectory=trajectory(rng, scene.model.nq, False),
        stats={"time_total": np.float64(1.5), "iterations": 120, "per_grasp": [0.5, 1.0]},
        attempts=(GraspAttempt(3, PlanStage.ROBOT_MOTION, RRTStatus.SUCCESS, None, "robot motion: step 4",
                               ((RejectionKind.FORCE, 12), ("no contact", 3)), 40, 9, 0.25),
                  GraspAttempt(17, PlanStage.OBJECT_MOTION, RRTStatus.SUCCESS, None, "", (), 120, 31, 0.5, True)))


def rewrite(path, out, header=None, arrays=None):
    """A copy of the plan file ``path`` with its header or arrays edited."""
    with np.load(path) as data:
        contents = {k: data[k] for k in data.files}
    meta = json.loads(bytes(contents["header"]).decode())
    if header:
        meta = header(meta)
    for name, edit in (arrays or {}).items():
        contents[name] = edit(contents[name])
    contents["header"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    with open(out, "wb") as f:
        np.savez(f, **contents)
    return out


def test_every_array_and_scalar_comes_back(scene, tmp_path):
    plan = made_up_plan(scene)
    path = save_plan(plan, scene, tmp_path / "p.npz")
    again, scene_path = load_plan(path, scene=scene)
    assert scene_path == str(scene.path.resolve())
    for f in dataclasses.fields(ManipulationPlan):
        value = getattr(plan, f.name)
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(getattr(again, f.name), value, err_msg=f.name)
            assert getattr(again, f.name).dtype == value.dtype
    for label in ("robot_trajectory", "baseline_trajectory"):
        for f in dataclasses.fields(RobotTrajectory):
            np.testing.assert_array_equal(getattr(getattr(again, label), f.name), getattr(getattr(plan, label), f.name),
                                          err_msg=f"{label}.{f.name}")
    np.testing.assert_array_equal(again.grasp.tcp_in_object, plan.grasp.tcp_in_object)
    assert (again.grasp.width, again.grasp.depth, again.grasp.index) == (0.042, 0.03, 17)
    assert (again.success, again.reason, again.scene_name, again.thickness_mode, again.sampler, again.seed) == \
        (True, "", scene.name, "dynamic", "project", 11)
    assert again.stats == {"time_total": 1.5, "iterations": 120, "per_grasp": [0.5, 1.0]}
    assert again.attempts == plan.attempts  # every field, the enums and the rejection kinds as they were
    assert again.baseline_trajectory.torque_limited is False and again.robot_trajectory.torque_limited is True
    assert [p.name for p in tmp_path.iterdir()] == ["p.npz"]  # no temporary left behind


def test_a_failed_plan_without_grasp_or_trajectory_round_trips(scene, tmp_path):
    plan = ManipulationPlan(False, "no grasp of 3 tried succeeded", scene.name, "0.015", "uniform", 0)
    again, _ = load_plan(save_plan(plan, scene, tmp_path / "failed.npz"))
    assert not again.success and again.reason == plan.reason
    assert again.grasp is None and again.robot_trajectory is None and again.baseline_trajectory is None
    assert again.object_path.shape == (0, 7)


def test_a_newer_version_is_refused_with_what_to_do(scene, tmp_path):
    path = save_plan(made_up_plan(scene), scene, tmp_path / "p.npz")
    newer = rewrite(path, tmp_path / "newer.npz", header=lambda meta: {**meta, "version": VERSION + 1})
    with pytest.raises(PlanFileError, match=f"version {VERSION + 1} plan file.*upgrade mjcplan") as err:
        load_plan(newer)
    assert "\n" not in str(err.value)


def test_a_nan_in_the_hand_forces_is_one_line(scene, tmp_path):
    path = save_plan(made_up_plan(scene), scene, tmp_path / "p.npz")
    bad = rewrite(path, tmp_path / "nan.npz", arrays={"plan_hand_forces": lambda a: np.where(a > 1.0, np.nan, a)})
    with pytest.raises(PlanFileError, match="'plan_hand_forces' contains NaN") as err:
        load_plan(bad)
    assert "\n" not in str(err.value)


def test_another_scene_is_refused(scene, tmp_path):
    plan, _ = load_plan(save_plan(made_up_plan(scene), scene, tmp_path / "p.npz"))
    other = mjcplan.load_scene("cabinet_upright")
    with pytest.raises(PlanFileError, match="planned in another scene"):
        check_scene(plan, other)
    check_scene(plan, scene)  # its own scene passes


def test_a_plan_is_never_saved_over_its_scene(scene, tmp_path):
    import shutil

    from mjcplan.errors import ParameterError

    copy = tmp_path / "s.xml"
    shutil.copyfile(scene.path, copy)
    copy.write_text(copy.read_text().replace('file="../', f'file="{scene.path.parent.parent}/'))
    plan = ManipulationPlan(False, "nothing", scene.name, "0.015", "uniform", 0)
    with pytest.raises(ParameterError, match="plan file '.*s.xml' is the input"):
        save_plan(plan, copy, copy)
    assert "<mujoco" in copy.read_text()
