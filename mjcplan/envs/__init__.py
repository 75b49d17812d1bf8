"""The tasks as dm_control environments, the plan as their policy, and the replay (paper Sec. VI.C;
docs/design.md §9).

- :mod:`~mjcplan.envs.model`: the physics model, an :class:`mujoco.MjSpec` edit of the scene;
- :mod:`~mjcplan.envs.schedule`: the plan's timing and the phases' durations;
- :mod:`~mjcplan.envs.task`: the dm_control Task and :func:`load` (the environment);
- :mod:`~mjcplan.envs.policy`: :class:`PlanPolicy`, the plan as a controller;
- :mod:`~mjcplan.envs.measurements`: what a replay measured and its verdict;
- :mod:`~mjcplan.envs.replaying`: :func:`mjcplan.replay`, the policy run in the environment;
- :mod:`~mjcplan.envs.compare`: the same motion with and without a support.

``mjcplan.envs.load(scene)`` and ``mjcplan.envs.PlanPolicy(scene, plan)`` are the dm_control interface.
"""

from mjcplan.envs.compare import SupportComparison, compare_supports  # noqa: F401
from mjcplan.envs.measurements import Measurements, ReplayReport  # noqa: F401
from mjcplan.envs.model import ARM, JOINT_NAMES, build_physics_model  # noqa: F401
from mjcplan.envs.policy import KD, KP, PlanPolicy  # noqa: F401
from mjcplan.envs.schedule import ReplayTiming  # noqa: F401
from mjcplan.envs.task import DROP_HEIGHT, TORQUE_PENALTY, ManipulationTask, load  # noqa: F401
