"""Model error for Monte Carlo verification (docs/design.md §12): what a real robot meets that the plan did
not assume. :class:`Uncertainty` is the set of ranges; :func:`draw` picks one :class:`Perturbation` from it
(seeded per trial); :meth:`Perturbation.apply` changes a compiled replay model as stated.

Each factor is drawn uniformly and independently:

- ``pad_friction``, ``support_friction``, ``object_friction``: scales of the sliding friction (column 0 of
  ``geom_friction``) of the two finger pads, of every environment geom, and of the object's geoms. MuJoCo
  takes the larger friction of a touching pair (the pads have priority 1, so theirs alone holds the object);
- ``mass``: the object's mass and its inertia scaled together (the same density error everywhere);
- ``grip_force``: the gripper actuator's force range (the grip force per pad);
- ``base_stiffness``: the stiffness of the base's two compliance hinges;
- ``position`` (m) and ``yaw`` (rad): the object's start displaced in the world, ±``position`` in x and y,
  ±``yaw`` about the vertical through its centre of mass; the plan stays as it was made (as a robot would
  execute it), and the displaced object settles on its support before the episode;
- ``perception_position`` (m) and ``perception_yaw`` (rad): the error of the one observation of the object's
  pose a tolerant execution takes before the grasp (:mod:`mjcplan.envs.execution`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

import mujoco
import numpy as np

from mjcplan.bodies import COMPLIANCE_JOINTS, OBJECT_BODY, environment_geoms
from mjcplan.errors import ParameterError

SCALE_FACTORS = ("pad_friction", "support_friction", "object_friction", "mass", "grip_force", "base_stiffness")
OFFSET_FACTORS = ("position", "yaw", "perception_position", "perception_yaw")
PAD_GEOMS = ("left_pad", "right_pad")


def _scale_range(value, name: str) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ParameterError(f"uncertainty {name} must be a (low, high) pair of scales, e.g. (0.8, 1.2), not {value!r}") from None
    if not (math.isfinite(low) and math.isfinite(high) and 0 < low <= high):
        raise ParameterError(f"uncertainty {name} = ({low}, {high}): scales must be finite with 0 < low <= high, e.g. (0.8, 1.2)")
    return low, high


@dataclass(frozen=True)
class Uncertainty:
    """The ranges trials draw from (see the module docstring); the defaults are the standard set."""

    pad_friction: tuple[float, float] = (0.8, 1.2)
    support_friction: tuple[float, float] = (0.8, 1.2)
    object_friction: tuple[float, float] = (0.8, 1.2)
    mass: tuple[float, float] = (0.9, 1.1)
    grip_force: tuple[float, float] = (0.8, 1.2)
    base_stiffness: tuple[float, float] = (0.8, 1.2)
    position: float = 0.01  # m, ± in x and in y
    yaw: float = math.radians(2.0)  # rad, ± about the vertical through the centre of mass
    perception_position: float = 0.002  # m, ± in x and y of the observed pose
    perception_yaw: float = math.radians(0.5)  # rad

    def __post_init__(self):
        for name in SCALE_FACTORS:
            object.__setattr__(self, name, _scale_range(getattr(self, name), name))
        for name in OFFSET_FACTORS:
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ParameterError(f"uncertainty {name} must be a half-width (a number >= 0), not {value!r}") from None
            if not (math.isfinite(value) and value >= 0):
                raise ParameterError(f"uncertainty {name} = {value}: a half-width must be finite and >= 0")
            object.__setattr__(self, name, value)
        if self.position > 0.1 or self.yaw > math.radians(30.0):
            raise ParameterError(f"uncertainty position {self.position} m / yaw {math.degrees(self.yaw):.1f} deg: more than "
                                 "10 cm / 30 deg is another task, not an error of this one (yaw is in radians)")

    @classmethod
    def nominal(cls) -> Uncertainty:
        """No error at all (every trial is the nominal replay, displaced by nothing, settled)."""
        return cls(**{name: (1.0, 1.0) for name in SCALE_FACTORS}, **{name: 0.0 for name in OFFSET_FACTORS})

    def only(self, name: str, value) -> Uncertainty:
        """Every factor nominal but ``name``, fixed at ``value`` (a scale, or an offset drawn as ±value)."""
        if name not in SCALE_FACTORS + OFFSET_FACTORS:
            raise ParameterError(f"unknown uncertainty factor {name!r}: one of {', '.join(SCALE_FACTORS + OFFSET_FACTORS)}")
        return replace(Uncertainty.nominal(), **{name: (value, value) if name in SCALE_FACTORS else value})

    def to_dict(self) -> dict:
        return {name: list(v) if isinstance(v, tuple) else v for name, v in asdict(self).items()}


@dataclass(frozen=True)
class Perturbation:
    """One trial's draw: the scales, the object's displacement (m, m, rad) and the observation's error."""

    pad_friction: float = 1.0
    support_friction: float = 1.0
    object_friction: float = 1.0
    mass: float = 1.0
    grip_force: float = 1.0
    base_stiffness: float = 1.0
    dx: float = 0.0
    dy: float = 0.0
    dyaw: float = 0.0
    perceived_dx: float = 0.0
    perceived_dy: float = 0.0
    perceived_dyaw: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def displaced(self) -> bool:
        return bool(self.dx or self.dy or self.dyaw)

    def apply(self, model: mujoco.MjModel) -> None:
        """Change a compiled replay model (``build_physics_model``'s) in place, as the module docstring says."""
        pads = [model.geom(name).id for name in PAD_GEOMS]
        body = model.body(OBJECT_BODY).id
        objects = np.flatnonzero(model.geom_bodyid == body)
        model.geom_friction[pads, 0] *= self.pad_friction
        model.geom_friction[environment_geoms(model), 0] *= self.support_friction
        model.geom_friction[objects, 0] *= self.object_friction
        model.body_mass[body] *= self.mass
        model.body_inertia[body] *= self.mass
        model.actuator_forcerange[model.actuator("gripper").id] *= self.grip_force
        for joint in COMPLIANCE_JOINTS:
            model.jnt_stiffness[model.joint(joint).id] *= self.base_stiffness
        data = mujoco.MjData(model)
        mujoco.mj_setConst(model, data)  # the derived constants (subtree masses, inverse weights) of the new masses


def draw(uncertainty: Uncertainty, seed: int, trial: int) -> Perturbation:
    """Trial ``trial``'s perturbation: its own generator from (``seed``, ``trial``), so a trial is the same
    whichever worker runs it and in whichever order."""
    for name, value in (("seed", seed), ("trial", trial)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ParameterError(f"{name} must be an integer >= 0, got {value!r}")
    rng = np.random.default_rng([int(seed), int(trial)])
    values = {name: float(rng.uniform(*getattr(uncertainty, name))) for name in SCALE_FACTORS}
    for names, half in ((("dx", "dy"), uncertainty.position), (("dyaw",), uncertainty.yaw),
                        (("perceived_dx", "perceived_dy"), uncertainty.perception_position),
                        (("perceived_dyaw",), uncertainty.perception_yaw)):
        for name in names:
            values[name] = float(rng.uniform(-half, half))
    return Perturbation(**values)


def perturbation_fields() -> tuple[str, ...]:
    return tuple(f.name for f in fields(Perturbation))
