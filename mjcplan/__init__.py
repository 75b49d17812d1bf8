"""mjcplan: plan and physically verify contact-rich manipulation of objects too heavy for the robot.

Reference implementation of Nakatsuru, Wan, Harada, "Implicit Contact-Rich Manipulation Planning for a
Manipulator with Insufficient Payload". The subpackages follow the boxes of the paper's Fig. 2, top to
bottom (docs/design.md §1): ``scene`` -> ``contact`` (crust, compliance, force QP) and ``robot`` (kinematics,
torque-limited IK) -> ``grasping`` -> ``planning`` (RRT in the crust, the grasp loop) -> ``files`` (plans,
logs) -> ``envs`` (the dm_control task, the replay) -> ``cli``. This module is the public face: every name
the README shows imports from here.
"""

import os as _os

# Offscreen rendering needs the GL backend chosen before mujoco is first imported; EGL works headless.
_os.environ.setdefault("MUJOCO_GL", "egl")

from mjcplan import envs  # mjcplan.envs.load(scene), mjcplan.envs.PlanPolicy(scene, plan): the dm_control interface
from mjcplan.contact.compliance import dynamic_thickness
from mjcplan.contact.contacts import Contact, ContactSet
from mjcplan.contact.crust import CrustState, classify, expanded_mesh
from mjcplan.contact.grasp_wrench import GraspWrenchModel
from mjcplan.contact.statics import HandForceResult, min_hand_force
from mjcplan.envs.measurements import ReplayReport
from mjcplan.envs.replaying import replay
from mjcplan.errors import MjcplanError, ParameterError, PoseError, SceneError
from mjcplan.grasping.ranking import candidate_grasps
from mjcplan.outcomes import CrustStatus, PlanStage, Rejection, RejectionKind, RRTStatus
from mjcplan.planning.check import SceneCheck, check_scene
from mjcplan.planning.pipeline import plan
from mjcplan.planning.plan import GraspAttempt, ManipulationPlan, PlanFailure
from mjcplan.planning.request import PlanningRequest
from mjcplan.planning.rrt import RRTLimits, RRTSettings
from mjcplan.robot.motion import RobotTrajectory
from mjcplan.scene import Scene, load_scene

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
    "PlanningRequest",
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
