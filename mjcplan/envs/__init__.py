"""TODO"""
from mjcplan.envs.model import ARM, JOINT_NAMES, build_physics_model  # noqa: F401
from mjcplan.envs.policy import KD, KP, PlanPolicy  # noqa: F401
from mjcplan.envs.schedule import ReplayTiming  # noqa: F401
from mjcplan.envs.task import DROP_HEIGHT, TORQUE_PENALTY, ManipulationTask, load  # noqa: F401
