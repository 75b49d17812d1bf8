import os
import subprocess
import sys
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
# Five more examples written from README's task-writing section alone (up a ramp, a cylinder, a yaw about one end,
# stood on an edge, a round object with a symmetric goal): built-in too, tested by tests/test_more_examples.py.
MORE_EXAMPLE_SCENES = ("plank_ramp", "disc_pull", "beam_turn", "panel_stand", "pipe_roll")


@pytest.fixture(scope="session")
def scenes():
    import mjcplan

    return {name: mjcplan.load_scene(SCENES / f"{name}.xml") for name in SCENE_NAMES}


# The task the replay, log and environment tests run on: it plans in about a second and holds with the
# friction grasp (tests/envs/test_tasks_physics.py tracks the others).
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


# ------------------------------------------------------------------------------------------------------------
# Helpers shared by several test files (each file imports what it uses from here).

TEST_SCENES = ROOT / "tests" / "scenes"  # small scenes of the tests' own (data, not a test folder)
BOARD = TEST_SCENES / "board_on_floor.xml"
CASE_NO_WALL = TEST_SCENES / "case_no_wall.xml"
PANEL_LEAN = TEST_SCENES / "panel_lean.xml"
BOX_TIP = TEST_SCENES / "box_tip_v3.xml"


def board_variant(tmp_path, goal_robot="0 0 0 1.5708", goal_z="0.01"):
    """board_on_floor.xml with absolute includes, the goal keyframe's robot start and object height changed."""
    text = BOARD.read_text().replace('"../../mjcf/', f'"{ROOT}/mjcf/')
    changed = text.replace('<key name="goal" qpos="0 0 0 1.5708', f'<key name="goal" qpos="{goal_robot}')
    changed = changed.replace("0.3 0.6 0.01 1 0 0 0", f"0.3 0.6 {goal_z} 1 0 0 0")
    path = tmp_path / f"board_{len(list(tmp_path.iterdir()))}.xml"
    path.write_text(changed)
    return path


# --- scene files written by a test (tests/test_scene.py, tests/test_keyframes.py) ---------------------------

ROBOT_XML = ROOT / "mjcf" / "mobile_xarm7.xml"
GOOD_OBJECT = '<body name="object" pos="2 0 0.5"><freejoint/><geom type="box" size="0.1 0.1 0.1" mass="1"/></body>'


def write_scene(tmp_path, body_xml, keys=True, name="bad.xml"):
    """A scene of the robot, a floor and ``body_xml``, with start and goal keyframes unless ``keys`` is false."""
    keyframes = """
  <keyframe>
    <key name="start" qpos="0 0 0 0 0 0 0 0 0 0 0 0  0 0 0.5 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 0 0 0 0 0 0 0 0 0  0.1 0 0.5 1 0 0 0"/>
  </keyframe>""" if keys else ""
    text = f"""<mujoco>
  <include file="{ROBOT_XML}"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05"/>
    {body_xml}
  </worldbody>{keys and keyframes or ''}
</mujoco>"""
    path = tmp_path / name
    path.write_text(text)
    return path


def one_line_scene_error(path, match):
    """load_scene(path) raises a SceneError matching ``match``, in one short line; returns the message."""
    import mjcplan

    with pytest.raises(mjcplan.SceneError, match=match) as info:
        mjcplan.load_scene(path)
    message = str(info.value)
    assert "\n" not in message and len(message) < 300
    return message


# --- planning ----------------------------------------------------------------------------------------------

# (scene, thickness) pairs with no plan once the RRT's edges carry kinetic friction, planned
# here with the paper's static QP, which these tests are about (tests/planning/test_kinetic.py checks the kinetic
# planner). The re-laid cabinet_lower_table plans kinetically with the dynamic thickness (1.80-1.97 cm along
# its path); in a fixed 3 cm crust no grasp of 12 had a settled path in 60 s (the RRT's poses float in the
# crust, and after settling 36 of 51 steps have no balance with only the touching supports).
# (tests/planning/test_planning.py and tests/robot/test_motion.py)
STATIC_ONLY = {("cabinet_lower_table", 0.03)}


# --- the force QP (tests/contact/test_statics.py, test_grasp_wrench.py, test_qp.py) ------------------------


def assert_balanced(result, tol=1e-6):
    assert result.feasible, result.reason
    assert result.force_residual < tol and result.moment_residual < tol


def plank_pivot(theta, length=1.0):
    """A zero-thickness plank of ``length`` pivoting on its edge x = 0 (two contacts y = ±0.2), raised by theta."""
    import numpy as np

    from mjcplan.contact.contacts import ContactSet

    direction = np.array([np.cos(theta), 0.0, np.sin(theta)])
    contacts = ContactSet.from_points([[0, -0.2, 0], [0, 0.2, 0]], [[0, 0, 1], [0, 0, 1]])
    return contacts, 0.5 * length * direction, length * direction


# --- the CLI as a subprocess (tests/cli/) ------------------------------------------------------------------

CLI = [sys.executable, "-m", "mjcplan.cli"]


def run_cli(*args, cwd=None):
    # this checkout's package, whatever the working folder (a relative PYTHONPATH would not follow a cwd)
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    return subprocess.run(CLI + list(args), capture_output=True, text=True, cwd=cwd or ROOT, env=env, timeout=600)


def assert_one_line_error(result, *expect_missing):
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    lines = [l for l in result.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("mjcplan: error:"), result.stderr
    for path in expect_missing:
        assert not os.path.exists(path)


@pytest.fixture(scope="session")
def demo(tmp_path_factory):
    """``mjcplan demo`` run once: (its CompletedProcess, its output folder)."""
    out = tmp_path_factory.mktemp("demo")
    result = run_cli("demo", "--out", str(out))
    return result, out


# --- a real replay's MCAP log (tests/files/) ---------------------------------------------------------------

ROBOT_FRAMES = ("base", *(f"link{i}" for i in range(1, 8)), "gripper_base", "left_finger", "right_finger")


@pytest.fixture(scope="session")
def task_log(supported_plan, tmp_path_factory):
    """The supported task replayed with its log: (scene, report, metadata, messages, schemas)."""
    from mjcplan.envs.replaying import replay
    from mjcplan.files.logfile import read_log

    scene, plan = supported_plan
    report = replay(scene, plan, torque_limits="reported", log_path=tmp_path_factory.mktemp("logs") / "task.mcap")
    metadata, messages, schemas = read_log(report.log_path)
    return scene, report, metadata, messages, schemas


def assert_same_report(a, b):
    """Two replay reports the same bit for bit, every field but the wall time and the log's own."""
    import dataclasses

    import numpy as np

    skip = {"wall_time", "log_path", "message_counts"}
    for field in dataclasses.fields(a):
        if field.name in skip:
            continue
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=field.name)
        else:
            assert x == y or (x != x and y != y), f"{field.name}: {x!r} != {y!r}"
