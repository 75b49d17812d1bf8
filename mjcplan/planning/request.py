"""What :func:`mjcplan.plan` is asked to do, checked once: a frozen :class:`PlanningRequest` (crust
thickness, sampler, friction model, limits, RRT settings, seed, how many grasps, which stages, the
object-motion planner and its smoothing). Every stage below reads its choices from the request and checks
none of them again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjcplan.contact.crust import COMPILED_MARGIN
from mjcplan.contact.grasp_wrench import check_grip_margin
from mjcplan.errors import ParameterError, check_int, check_number, short
from mjcplan.planning.constraints import DYNAMIC
from mjcplan.planning.ompl_problem import OWN_PLANNER, check_planner, check_projection, check_smoothing
from mjcplan.planning.rrt import RRTLimits, RRTSettings
from mjcplan.planning.samplers import SAMPLERS

# "kinetic": every RRT edge's steps are checked with kinetic friction where contacts slide and a settled
# step without a balance fails the grasp; "static": the paper's QP only, and where the executed (kinetic)
# balance has no solution the static force is kept, counted in ``plan.stats["executed_infeasible"]``.
FRICTION_MODELS = ("kinetic", "static")

# A margin in planning (docs/design.md §12), on request: with grip_margin < 1 the first search limits the
# hand to what the pads transmit at that share of the grip force (grasps ranked with it too), for at most
# margin_time seconds; where it finds no plan, the search runs again at the full grip (the same seed: the
# plan the full limit gives). SUGGESTED_GRIP_MARGIN covers the standard uncertainty's weakest grip with its
# least pad friction (0.8 x 0.8), and MuJoCo's pads, which start to rock about the approach axis before the
# rectangle's bound. Off by default (1.0): measured, it helps one task and costs another (§12).
GRIP_MARGIN = 1.0
SUGGESTED_GRIP_MARGIN = 0.6
MARGIN_TIME = 10.0  # s


def check_thickness_mode(thickness) -> str | float:
    """``"dynamic"`` or a fixed crust thickness in metres (0 < t <= the compiled margin), else a one-line
    :class:`~mjcplan.errors.ParameterError`."""
    if isinstance(thickness, str):
        if thickness != DYNAMIC:
            raise ParameterError(f"thickness must be 'dynamic' or a number of metres, got {short(thickness)}")
        return DYNAMIC
    try:
        value = float(thickness)
    except (TypeError, ValueError):
        raise ParameterError(f"thickness must be 'dynamic' or a number of metres, got {short(thickness)}") from None
    if not np.isfinite(value) or value <= 0:
        raise ParameterError(f"crust thickness must be > 0 m (or 'dynamic'), got {short(thickness)}")
    if value > COMPILED_MARGIN:
        raise ParameterError(f"crust thickness {value} m is above the supported {COMPILED_MARGIN} m: is it in cm?")
    return value


@dataclass(frozen=True)
class PlanningRequest:
    """The choices of one :func:`~mjcplan.plan` call (see its docstring); constructing one checks them.

    ``seed`` may be a :class:`numpy.random.Generator`: one integer is drawn from it, and the request (and
    the plan) records that integer."""

    thickness: float | str = DYNAMIC
    sampler: str = "project"
    friction: str = "kinetic"
    limits: RRTLimits = RRTLimits()
    settings: RRTSettings | None = None  # None: the sampler's own
    seed: int = 0
    max_grasps: int | None = None  # None: every candidate
    optimise_motion: bool = True
    baseline: bool = False  # also the sequential-IK trajectory without the torque limit
    # "rrt" (ours) or "ompl:NAME", any OMPL geometric planner on the crust problem (planning/ompl_problem.py)
    planner: str = OWN_PLANNER
    smoothing: str = "ours"  # our shortcut smoothing, or "ompl" (OMPL's PathSimplifier, OMPL planners only)
    grip_margin: float = GRIP_MARGIN  # 1.0: the full grip only (the paper's problem); e.g. 0.6 for a margin
    margin_time: float = MARGIN_TIME  # s of the search with the margin before the full grip's

    def __post_init__(self):
        seed = self.seed
        if isinstance(seed, np.random.Generator):  # a seed or a Generator (docs/design.md §2); an int is kept
            seed = int(seed.integers(2**63))
        object.__setattr__(self, "seed", check_int(seed, "seed", minimum=0))
        if not isinstance(self.limits, RRTLimits):
            raise ParameterError(f"limits must be an RRTLimits(max_iterations, smoothing_iterations, max_time), not {self.limits!r}")
        if self.max_grasps is not None:
            check_int(self.max_grasps, "max_grasps", minimum=1)
        object.__setattr__(self, "thickness", check_thickness_mode(self.thickness))
        if not isinstance(self.sampler, str) or self.sampler not in SAMPLERS:
            raise ParameterError(f"unknown sampler {short(self.sampler)}: use one of {', '.join(SAMPLERS)}")
        if not isinstance(self.friction, str) or self.friction not in FRICTION_MODELS:
            raise ParameterError(f"unknown friction model {short(self.friction)}: use one of {', '.join(FRICTION_MODELS)}")
        if self.settings is not None and not isinstance(self.settings, RRTSettings):
            raise ParameterError(f"settings must be an RRTSettings or None, not {short(self.settings)}")
        for name in ("optimise_motion", "baseline"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ParameterError(f"{name} must be True or False, got {short(getattr(self, name))}")
        check_smoothing(self.smoothing, check_planner(self.planner))
        object.__setattr__(self, "grip_margin", check_grip_margin(self.grip_margin))
        object.__setattr__(self, "margin_time", check_number(self.margin_time, "margin_time", 0.0, inclusive=False,
                                                             what="a finite number of seconds > 0"))
        check_projection(self.planner, self.sampler)

    @property
    def thickness_mode(self) -> str:
        """The thickness as the plan records it: ``"dynamic"`` or the metres as text."""
        return DYNAMIC if self.thickness == DYNAMIC else f"{self.thickness:g}"
