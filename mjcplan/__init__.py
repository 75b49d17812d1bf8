"""mjcplan: plan and physically verify contact-rich manipulation of objects too heavy for the robot.

Reference implementation of Nakatsuru, Wan, Harada, "Implicit Contact-Rich Manipulation Planning for a
Manipulator with Insufficient Payload". The subpackages follow the boxes of the paper's Fig. 2, top to
bottom (docs/design.md §1): ``scene`` -> ``contact`` (crust, compliance, force QP) and ``robot`` (kinematics,
torque-limited IK) -> ``grasping`` -> ``planning`` (RRT in the crust, the grasp loop) -> ``files`` (plans,
logs) -> ``envs`` (the dm_control task, the replay) -> ``cli``. This module is the public face: every name
the README shows imports from here.

The names load on first use (a module ``__getattr__``, PEP 562): ``import mjcplan`` imports none of
MuJoCo, trimesh, fcl, mink or dm_control, so the command line's ``--help`` and ``scenes`` answer at once;
``from mjcplan import plan`` imports what the planner needs, the first time it is asked for.
"""

import importlib as _importlib
import importlib.util as _importlib_util
import os as _os
from typing import TYPE_CHECKING

# Offscreen rendering needs the GL backend chosen before mujoco is first imported; EGL works headless.
_os.environ.setdefault("MUJOCO_GL", "egl")

# Each public name and the module that defines it (``envs`` is the dm_control subpackage itself).
_SOURCES = {
    "envs": "mjcplan.envs",  # mjcplan.envs.load(scene), mjcplan.envs.PlanPolicy(scene, plan): the dm_control interface
    "Contact": "mjcplan.contact.contacts",
    "ContactSet": "mjcplan.contact.contacts",
    "CrustState": "mjcplan.contact.crust",
    "CrustStatus": "mjcplan.outcomes",
    "GraspAttempt": "mjcplan.planning.plan",
    "GraspWrenchModel": "mjcplan.contact.grasp_wrench",
    "HandForceResult": "mjcplan.contact.statics",
    "MjcplanError": "mjcplan.errors",
    "ParameterError": "mjcplan.errors",
    "PoseError": "mjcplan.errors",
    "Scene": "mjcplan.scene",
    "SceneError": "mjcplan.errors",
    "ManipulationPlan": "mjcplan.planning.plan",
    "PlanFailure": "mjcplan.planning.plan",
    "PlanningRequest": "mjcplan.planning.request",
    "PlanStage": "mjcplan.outcomes",
    "Rejection": "mjcplan.outcomes",
    "RejectionKind": "mjcplan.outcomes",
    "RRTStatus": "mjcplan.outcomes",
    "RRTLimits": "mjcplan.planning.rrt",
    "RRTSettings": "mjcplan.planning.rrt",
    "ReplayReport": "mjcplan.envs.measurements",
    "RobotTrajectory": "mjcplan.robot.motion",
    "SceneCheck": "mjcplan.planning.check",
    "candidate_grasps": "mjcplan.grasping.ranking",
    "check_scene": "mjcplan.planning.check",
    "classify": "mjcplan.contact.crust",
    "plan": "mjcplan.planning.pipeline",
    "replay": "mjcplan.envs.replaying",
    "dynamic_thickness": "mjcplan.contact.compliance",
    "expanded_mesh": "mjcplan.contact.crust",
    "load_scene": "mjcplan.scene",
    "min_hand_force": "mjcplan.contact.statics",
    "Perturbation": "mjcplan.envs.uncertainty",
    "Uncertainty": "mjcplan.envs.uncertainty",
    "VerifyResult": "mjcplan.envs.montecarlo",
    "verify": "mjcplan.envs.montecarlo",
}
__all__ = list(_SOURCES)
__version__ = "0.1.0"


def __getattr__(name: str):
    """A public name, imported from its module the first time it is asked for (then a plain attribute);
    a submodule (``mjcplan.tasks``) as ``import mjcplan.tasks`` would give it."""
    source = _SOURCES.get(name)
    if source is None:
        if name.startswith("_") or _importlib_util.find_spec(f"{__name__}.{name}") is None:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        return _importlib.import_module(f"{__name__}.{name}")
    module = _importlib.import_module(source)
    value = module if source == f"{__name__}.{name}" else getattr(module, name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # what the names are, for type checkers and editors (never run)
    from mjcplan import envs  # noqa: F401
    from mjcplan.contact.compliance import dynamic_thickness  # noqa: F401
    from mjcplan.contact.contacts import Contact, ContactSet  # noqa: F401
    from mjcplan.contact.crust import CrustState, classify, expanded_mesh  # noqa: F401
    from mjcplan.contact.grasp_wrench import GraspWrenchModel  # noqa: F401
    from mjcplan.contact.statics import HandForceResult, min_hand_force  # noqa: F401
    from mjcplan.envs.measurements import ReplayReport  # noqa: F401
    from mjcplan.envs.montecarlo import VerifyResult, verify  # noqa: F401
    from mjcplan.envs.replaying import replay  # noqa: F401
    from mjcplan.envs.uncertainty import Perturbation, Uncertainty  # noqa: F401
    from mjcplan.errors import MjcplanError, ParameterError, PoseError, SceneError  # noqa: F401
    from mjcplan.grasping.ranking import candidate_grasps  # noqa: F401
    from mjcplan.outcomes import CrustStatus, PlanStage, Rejection, RejectionKind, RRTStatus  # noqa: F401
    from mjcplan.planning.check import SceneCheck, check_scene  # noqa: F401
    from mjcplan.planning.pipeline import plan  # noqa: F401
    from mjcplan.planning.plan import GraspAttempt, ManipulationPlan, PlanFailure  # noqa: F401
    from mjcplan.planning.request import PlanningRequest  # noqa: F401
    from mjcplan.planning.rrt import RRTLimits, RRTSettings  # noqa: F401
    from mjcplan.robot.motion import RobotTrajectory  # noqa: F401
    from mjcplan.scene import Scene, load_scene  # noqa: F401
