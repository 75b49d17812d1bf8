"""The four tasks with the real grasp: planned (seed 0, dynamic thickness), then replayed with the fingers
holding the object by friction at the gripper's 30 N. This is the physical truth the planner answers to:
a task is marked xfail (strict, so it is noticed when it starts to pass) while its plan asks more than the
grip, the payload or the joints give; the measured reasons are in benchmarks/results/replay.md."""

import pytest

import mjcplan
from conftest import SCENE_NAMES

# Measured with the planner of this commit (python -m benchmarks.replay_table): what fails, and why.
KNOWN_FAILURES: dict = {}  # task -> measured reason; all four hold since the cabinet_lower_table re-layout


@pytest.mark.parametrize("task", [
    pytest.param(name, marks=pytest.mark.xfail(strict=True, reason=KNOWN_FAILURES[name])) if name in KNOWN_FAILURES else name
    for name in SCENE_NAMES
])
def test_task_holds_with_the_friction_grasp(scenes, task):
    scene = scenes[task]
    plan = mjcplan.plan(scene, thickness="dynamic", seed=0, limits=mjcplan.RRTLimits(max_time=60))
    assert plan.success, plan.reason
    report = mjcplan.replay(scene, plan, grasp="friction")
    assert report.ok, report.verdict
    # The grip holds: the object moves in the hand by at most a couple of mm once the pads took hold (measured
    # 0.4-0.6 mm), and the pads took hold where the compliant base's lean put them (1-4 mm off the plan).
    assert report.in_hand_slip < 0.002, report.verdict
    assert report.grasp_offset < 0.006, report.verdict
