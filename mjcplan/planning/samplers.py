"""Samplers for the object-motion RRT.

- :class:`UniformSampler` (the paper's): positions uniform in a box around start and goal, orientations
  uniform on SO(3) or about the start-to-goal rotation axis; a steered pose is kept only if it happens to
  fall inside the crust. Thin crusts then fail, as in the paper's Table I (0 % at 0.5 cm on task 1).
  ``plan(sampler="uniform")`` is the paper's planner: :func:`paper_sampler` and :func:`paper_settings`
  (straight-line steering, the settings of :data:`PAPER_RRT`; ``benchmarks/results/paper_fit.md`` has the
  sweep that chose them and why they are a reading of the paper).
- :class:`ProjectSampler` (ours): the steered pose is moved onto the crust along the contact normal, as
  constrained planners such as CBiRRT project onto their constraint manifold: a pose too far from the
  environment is pushed towards it along the nearest contact's normal, a penetrating one pushed out along
  the deepest contact's, each time to the middle of its band, until it is in the band (at most
  ``iterations`` times) or dropped. The band is the crust, or with ``band`` (what ``plan`` gives it with
  kinetic friction: the supports' touching gap) only its part that close to the environment: the pose is
  projected onto the supports it will rest on, not anywhere in the crust (docs/design.md §7). A thin crust
  then costs nothing, and a thick one no more than a thin one: the projection lands in the band anyway.
  ``plan(sampler="project")`` also steers along screw motions (see :mod:`mjcplan.planning.space`).

Both are registered by name (:data:`SAMPLERS`, :func:`register_sampler`): ``plan(sampler=NAME)`` looks the
name up, so a new sampler is one registered factory.
"""

from __future__ import annotations

import copy
from typing import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from mjcplan.contact.crust import COMPILED_MARGIN, PENETRATION_TOLERANCE
from mjcplan.planning.constraints import SUPPORT_GAP, CrustConstraint, tcp_position
from mjcplan.planning.rrt import RRTSettings
from mjcplan.planning.space import rotation_weight
from mjcplan.poses import make_pose, rotation
from mjcplan.scene import Scene

# The paper's planner, one configuration for every task (chosen in benchmarks/results/paper_fit.md).
# Sampler: positions in the start/goal box grown by ``margin`` (m: 0.6 holds the flip's upright tatami,
# whose centre rises 0.40 m); orientations about the start-to-goal rotation axis, tilted off it by up to
# ``spread`` (rad). RRT: as the authors' WRS ``RRT`` (motion/probabilistic/rrt.py): one tree from the start,
# a goal sample 30 % of the time (its ``rand_rate=70``) followed greedily, straight-line steering (position)
# + slerp (orientation); step sizes and the rest are RRTSettings' defaults (3 cm, 6 deg). Unlike WRS, a random
# sample gets one step (``extend="step"``): WRS's full extension (``extend="full"``) was measured too and met the
# Table I criteria of paper_fit.md no better (paper_fit.md, "WRS's full extension").
PAPER_SAMPLER = {"margin": 0.6, "orientation": "axis", "spread": float(np.radians(70.0))}
PAPER_RRT = {"steer": "linear", "bidirectional": False, "goal_bias": 0.3}


class UniformSampler:
    """Positions uniform in the box ``[low, high]``; orientations uniform on SO(3) (``axis=None``) or, with
    ``axis`` (a world-frame unit vector), ``reference`` turned by an angle uniform in [-pi, pi) about
    ``axis`` and then by a random rotation of angle uniform in [0, ``spread``] about a uniform axis."""

    def __init__(self, low: np.ndarray, high: np.ndarray, reference: Rotation | None = None,
                 axis: np.ndarray | None = None, spread: float = 0.0):
        self.low = np.asarray(low, dtype=float)
        self.high = np.asarray(high, dtype=float)
        self.reference = reference
        self.axis = None if axis is None else np.asarray(axis, dtype=float)
        self.spread = float(spread)

    @staticmethod
    def around(start: np.ndarray, goal: np.ndarray, margin: float = 0.3, orientation: str = "so3",
               spread: float = 0.0) -> "UniformSampler":
        """The box around start and goal positions grown by ``margin``; ``orientation="so3"`` samples
        SO(3) uniformly, ``"axis"`` about the world axis of the start-to-goal rotation (see the class
        docstring; a start and goal of the same orientation have no axis: then only the ``spread``)."""
        low = np.minimum(start[:3], goal[:3]) - margin
        high = np.maximum(start[:3], goal[:3]) + margin
        if orientation == "so3":
            return UniformSampler(low, high)
        if orientation != "axis":
            raise ValueError(f"orientation must be 'so3' or 'axis', got {orientation!r}")
        start_rotation = rotation(start)
        turn = (rotation(goal) * start_rotation.inv()).as_rotvec()  # world frame
        angle = np.linalg.norm(turn)
        axis = turn / angle if angle > 1e-9 else None
        return UniformSampler(low, high, reference=start_rotation, axis=axis, spread=spread)

    def orientation(self, rng: np.random.Generator) -> Rotation:
        if self.reference is None:
            return Rotation.random(random_state=rng)
        turned = self.reference
        if self.axis is not None:
            turned = Rotation.from_rotvec(rng.uniform(-np.pi, np.pi) * self.axis) * turned
        if self.spread > 0.0:
            direction = rng.normal(size=3)
            direction /= np.linalg.norm(direction)
            turned = Rotation.from_rotvec(rng.uniform(0.0, self.spread) * direction) * turned
        return turned

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        position = rng.uniform(self.low, self.high)
        return make_pose(position, self.orientation(rng))

    def refine(self, pose: np.ndarray, rng: np.random.Generator) -> np.ndarray | None:
        return pose


class ProjectSampler(UniformSampler):
    """Uniform samples, each steered pose projected onto the crust (the module docstring); with ``band``
    (m) onto the part of it within ``band`` of the environment."""

    def __init__(self, low, high, crust: CrustConstraint, grasp_position: np.ndarray,
                 search_radius: float = 0.9 * COMPILED_MARGIN, iterations: int = 4, band: float | None = None):
        super().__init__(low, high)
        self.crust = crust
        self.grasp_position = np.asarray(grasp_position, dtype=float)
        self.search_radius = search_radius
        self.iterations = iterations
        self.band = None if band is None else float(band)

    def on_supports(self, band: float = SUPPORT_GAP) -> "ProjectSampler":
        """The same sampler projecting within ``band`` of the environment: onto the supports a pose of the
        kinetic check rests on (``SUPPORT_GAP``: the gap within which a support carries load). A copy, so a
        subclass and its own settings stay."""
        moved = copy.copy(self)
        moved.band = float(band)
        return moved

    def refine(self, pose: np.ndarray, rng: np.random.Generator) -> np.ndarray | None:
        pose = pose.copy()
        for _ in range(self.iterations):
            thickness = self.crust.thickness_at(tcp_position(pose, self.grasp_position))
            if thickness <= 0.0:
                return None
            state = self.crust.crust.classify_unchecked(pose, self.search_radius)
            contacts = state.contacts
            if len(contacts) == 0:
                return None  # nothing to lean on within the search radius
            distances = contacts.distances
            deepest = int(np.argmin(distances))
            gap = distances[deepest]
            band = thickness if self.band is None else min(thickness, self.band)
            if -PENETRATION_TOLERANCE <= gap <= band:
                return pose
            # Nearest contact when free, deepest when penetrating: the same argmin. Move it to the band's middle.
            pose[:3] += (0.5 * band - gap) * contacts.normals[deepest]
        thickness = self.crust.thickness_at(tcp_position(pose, self.grasp_position))
        state = self.crust.crust.classify_unchecked(pose, thickness)
        return pose if state.status == "contact" else None


def paper_sampler(start: np.ndarray, goal: np.ndarray) -> UniformSampler:
    """The paper's sampler for a start and goal pose (:data:`PAPER_SAMPLER`)."""
    return UniformSampler.around(start, goal, **PAPER_SAMPLER)


def paper_settings(rotation_weight: float) -> RRTSettings:
    """The paper's RRT settings (:data:`PAPER_RRT`) with the scene's metric weight (m/rad)."""
    return RRTSettings(rotation_weight=rotation_weight, **PAPER_RRT)


# --- The registry: ``plan(sampler=NAME)`` looks the name up here -------------------------------------------

# A sampler's factory: (scene, thickness (metres or "dynamic"), the grasp's TCP in the object frame (7,)) ->
# the sampler and the RRT settings it is planned with by default.
SamplerFactory = Callable[[Scene, "float | str", np.ndarray], "tuple[UniformSampler, RRTSettings]"]
SAMPLERS: dict[str, SamplerFactory] = {}


def register_sampler(name: str):
    """Register a sampler factory under ``name`` (a decorator); ``plan(sampler=name)`` then uses it."""
    def register(factory: SamplerFactory) -> SamplerFactory:
        SAMPLERS[name] = factory
        return factory
    return register


@register_sampler("project")
def projection_sampler(scene: Scene, thickness, grasp_pose: np.ndarray) -> tuple[ProjectSampler, RRTSettings]:
    """Ours: samples projected onto the crust, steered along screw motions, the direct start-goal edge tried
    first (on the nine built-in tasks the plans are bit for bit those without it, where smoothing ended on
    that edge anyway, in 0.1-0.8 s instead of 0.4-7 s where it holds; docs/design.md §13)."""
    bounds = UniformSampler.around(scene.start_pose, scene.goal_pose)
    sampler = ProjectSampler(bounds.low, bounds.high, CrustConstraint(scene, thickness), grasp_pose[:3])
    return sampler, RRTSettings(rotation_weight=rotation_weight(scene), steer="screw", try_direct=True)


@register_sampler("uniform")
def uniform_sampler(scene: Scene, thickness, grasp_pose: np.ndarray) -> tuple[UniformSampler, RRTSettings]:
    """The paper's: uniform samples kept only where they land in the crust, straight-line steering."""
    return paper_sampler(scene.start_pose, scene.goal_pose), paper_settings(rotation_weight(scene))
