"""TODO"""
from mjcplan.envs.environment import *  # noqa: F401,F403  (stage 1)
from mjcplan.envs.environment import (ManipulationTask, PlanPolicy, ReplayTiming, build_physics_model, load)  # noqa: F401
