import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
# The tests never write into the user's ~/.cache: the grasp cache goes to a folder of this run (the CLI
# subprocesses inherit it), unless the caller chose one.
if "MJCPLAN_CACHE" not in os.environ:
    import tempfile

    os.environ["MJCPLAN_CACHE"] = tempfile.mkdtemp(prefix="mjcplan-test-cache-")

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "mjcf" / "scenes"
SCENE_NAMES = ("tatami_flip", "tatami_unload", "cabinet_lower_table", "cabinet_upright")
# The example tasks (one kind of contact each, mjcf/README.md): built-in too, tested by tests/test_examples.py.
EXAMPLE_SCENES = ("crate_push", "crate_turn", "crate_tumble", "board_lean", "plank_pivot")


@pytest.fixture(scope="session")
def scenes():
    import mjcplan

    return {name: mjcplan.load_scene(SCENES / f"{name}.xml") for name in SCENE_NAMES}


# The task the replay, log and environment tests run on: it plans in about a second and holds with the
# friction grasp (tests/test_tasks_physics.py tracks the others).
SUPPORTED_TASK = "cabinet_upright"


@pytest.fixture(scope="session")
def supported_plan(scenes):
    import mjcplan

    scene = scenes[SUPPORTED_TASK]
    plan = mjcplan.plan(scene, thickness="dynamic", seed=0, limits=mjcplan.RRTLimits(max_time=60))
    assert plan.success, plan.reason
    return scene, plan


def goal_moved(scene, dy: float = 0.0, dz: float = 0.0):
    """The scene with its goal pose shifted (m): up to float it, sideways past the reach."""
    import dataclasses

    goal = scene.goal_pose.copy()
    goal[1] += dy
    goal[2] += dz
    return dataclasses.replace(scene, goal_pose=goal)


def replay_report(**changes):
    """A replay report made up without physics (every clause within its tolerance), with ``changes``."""
    import dataclasses

    import numpy as np

    from mjcplan.envs.measurements import ReplayReport

    LIMITS = np.array([50, 50, 30, 30, 30, 20, 20.0])
    peak = LIMITS * 0.6
    base = ReplayReport(
        scene_name="toy", variant="with everything", torque_limits_mode="reported", grasp_model="friction", grip_force=30.0,
        peak_torque=peak, torque_limits=LIMITS, peak_torque_ratio=peak / LIMITS, peak_hand_force=20.0,
        peak_hand_force_predicted=19.0, payload_force=34.3, hand_force_error_rms=0.5, peak_hand_torque=0.2,
        peak_grasp_wrench=np.zeros(6), in_hand_slip=0.001, in_hand_rotation=0.01, grasp_offset=0.004,
        grasp_offset_rotation=0.003, hold_drift=0.0, hold_drift_rotation=0.0,
        release_distance=0.05, max_tracking_error=0.002, goal_position_error=0.005, goal_rotation_error=0.01,
        rest_position_error=0.006, rest_rotation_error=0.01, hand_force_after_release=0.0, compliance_peak=np.zeros(2), sim_time=4.0, wall_time=2.0,
        log_path=None)
    return dataclasses.replace(base, **changes)
