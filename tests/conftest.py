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
