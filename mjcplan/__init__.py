"""mjcplan: plan and physically verify contact-rich manipulation of objects too heavy for the robot.

Reference implementation of Nakatsuru, Wan, Harada, "Implicit Contact-Rich Manipulation Planning for a
Manipulator with Insufficient Payload". The modules follow the boxes of the paper's Fig. 2, top to bottom:
``scene`` -> ``grasps`` -> ``compliance`` -> ``crust`` -> ``statics`` -> ``rrt`` -> ``motion`` -> ``envs`` -> ``replay``.
"""

import os as _os

# Offscreen rendering needs the GL backend chosen before mujoco is first imported; EGL works headless.
_os.environ.setdefault("MUJOCO_GL", "egl")

from .errors import MjcplanError, ParameterError, PoseError, SceneError
from .outcomes import CrustStatus, PlanStage, Rejection, RejectionKind, RRTStatus
from .scene import Scene, load_scene
from .contacts import Contact, ContactSet
from .compliance import dynamic_thickness
from .crust import CrustState, classify, expanded_mesh
from .statics import GraspWrenchModel, HandForceResult, min_hand_force
from .grasps import candidate_grasps
from .rrt import RRTLimits, RRTSettings
from .pipeline import GraspAttempt, ManipulationPlan, PlanFailure, plan
from .motion import RobotTrajectory
from .replaying import ReplayReport, replay
from .check import SceneCheck, check_scene
from . import envs  # mjcplan.envs.load(scene), mjcplan.envs.PlanPolicy(scene, plan): the dm_control interface

__all__ = [
    "envs",
    "Contact",
    "ContactSet",
    "CrustState",
    "CrustStatus",
    "GraspAttempt",
    "GraspWrenchModel",
    "HandForceResult",
    "MjcplanError",
    "ParameterError",
    "PoseError",
    "Scene",
    "SceneError",
    "ManipulationPlan",
    "PlanFailure",
    "PlanStage",
    "Rejection",
    "RejectionKind",
    "RRTStatus",
    "RRTLimits",
    "RRTSettings",
    "ReplayReport",
    "RobotTrajectory",
    "SceneCheck",
    "candidate_grasps",
    "check_scene",
    "classify",
    "plan",
    "replay",
    "dynamic_thickness",
    "expanded_mesh",
    "load_scene",
    "min_hand_force",
]
__version__ = "0.1.0"
