"""The loop of the paper's Fig. 2: for each candidate grasp, best first, plan the object motion (RRT with
crust contact and force constraints), then the robot motion; a failure at either stage moves on to the
next grasp.

Between the two stages the object path is made executable: each pose is lowered onto its support
(:func:`settle_path`; the crust tolerates gaps a stiff arm would not close) and the hand wrench is
recomputed as it will be executed (:func:`executed_hand_forces`); the static
forces of the paper's QP are kept in ``plan.static_hand_forces``.

With ``friction="kinetic"`` (the default) the RRT's edges are checked with kinetic friction too
(:meth:`~mjcplan.constraints.ObjectMotionValidity.motion`), and a settled step without a balance fails
the grasp; ``friction="static"`` is the paper's planner (static QP only), whose executed forces keep the
static force where the kinetic QP fails, counted in ``plan.stats["executed_infeasible"]``. After settling,
only supports within :data:`SUPPORT_GAP` (2 mm) carry load.

``plan(scene, thickness="dynamic" | metres, sampler="project" | "uniform", seed=0)`` returns a
:class:`ManipulationPlan`. Limits (the paper's by default) bound each RRT's iterations and the whole
call's time: grasp filtering (annotation included), every grasp's RRT and motion share ``limits.max_time``.
Every argument is checked first (:class:`~mjcplan.errors.ParameterError`, one line).
"""

from __future__ import annotations

import logging
import time
import weakref
from dataclasses import dataclass, field

import numpy as np

from .constraints import DYNAMIC, CrustConstraint, ObjectMotionValidity
from .contacts import ContactSet
from .crust import COMPILED_MARGIN
from .errors import ParameterError, check_int
from .grasps import GraspCandidate, GraspFilteringTimeout, filter_grasps
from .rrt import RRT, RRTLimits, RRTSettings
from .samplers import ProjectSampler, UniformSampler, paper_sampler, paper_settings
from .scene import Scene

SAMPLERS = ("project", "uniform")
# "kinetic": every RRT edge's steps are checked with kinetic friction where contacts slide and a settled
# step without a balance fails the grasp; "static": the paper's QP only, and where the executed (kinetic)
# balance has no solution the static force is kept, counted in ``plan.stats["executed_infeasible"]``.
FRICTION_MODELS = ("kinetic", "static")
logger = logging.getLogger(__name__)


def _log_stage(number: int, candidates: list, stage: str, t0: float, limits: RRTLimits, outcome: str = "") -> None:
    """One line per grasp and stage (the loop of Fig. 2), with the time budget; a record marked
    ``mjcplan_stage`` is a progress step (the CLI's planning bar shows it)."""
    elapsed = time.perf_counter() - t0
    logger.info("grasp %d/%d (#%d): %s%s (%.1f of %.0f s)", number + 1, len(candidates), candidates[number].grasp.index,
                stage, f" {outcome}" if outcome else "", elapsed, limits.max_time, extra={"mjcplan_stage": not outcome})


@dataclass
class ManipulationPlan:
    """The planner's output (the paper's green box): object path, grasp, forces, robot trajectory."""

    success: bool
    reason: str
    scene_name: str
    thickness_mode: str
    sampler: str
    seed: int
    grasp: object = None  # Grasp
    object_path: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    hand_forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    hand_torques: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    static_hand_forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # the paper's static QP
    thicknesses: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contact_counts: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    robot_trajectory: object = None  # RobotTrajectory, once motion is optimised
    baseline_trajectory: object = None  # sequential IK without the torque limit (the paper's comparison)
    stats: dict = field(default_factory=dict)
    grasp_outcomes: list = field(default_factory=list)  # one dict per grasp tried


def check_thickness_mode(thickness) -> str | float:
    if isinstance(thickness, str):
        if thickness != DYNAMIC:
            raise ParameterError(f"thickness must be 'dynamic' or a number of metres, got {thickness!r}")
        return DYNAMIC
    try:
        value = float(thickness)
    except (TypeError, ValueError):
        raise ParameterError(f"thickness must be 'dynamic' or a number of metres, got {thickness!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise ParameterError(f"crust thickness must be > 0 m (or 'dynamic'), got {thickness!r}")
    if value > COMPILED_MARGIN:
        raise ParameterError(f"crust thickness {value} m is above the supported {COMPILED_MARGIN} m: is it in cm?")
    return value


_GRASPS: "weakref.WeakKeyDictionary[Scene, list]" = weakref.WeakKeyDictionary()


def scene_candidates(scene: Scene, deadline: float | None = None) -> list:
    """The scene's grasp candidates, filtered once per loaded scene (a filtering cut short by ``deadline``
    raises :class:`~mjcplan.grasps.GraspFilteringTimeout` and is not kept)."""
    if scene not in _GRASPS:
        _GRASPS[scene] = filter_grasps(scene, deadline=deadline).candidates
    return _GRASPS[scene]


def _check_plan_arguments(scene, seed, limits, max_grasps):
    """plan()'s arguments, before any work: (seed as an int; a Generator gives one draw of it)."""
    if not isinstance(scene, Scene):
        raise ParameterError(f"plan() takes a Scene, not {type(scene).__name__} {scene!r}: load it with "
                             "mjcplan.load_scene(name_or_path) first")
    if isinstance(seed, np.random.Generator):  # GUIDE: a seed or a Generator; the plan records an int
        seed = int(seed.integers(2**63))
    seed = check_int(seed, "seed", minimum=0)
    if not isinstance(limits, RRTLimits):
        raise ParameterError(f"limits must be an RRTLimits(max_iterations, smoothing_iterations, max_time), not {limits!r}")
    if max_grasps is not None:
        check_int(max_grasps, "max_grasps", minimum=1)
    return seed


def rotation_weight(scene: Scene) -> float:
    """Metric weight (m/rad): half the object's largest CoM-to-surface distance."""
    return 0.5 * float(np.max(np.linalg.norm(scene.object.mesh.vertices - scene.object.com, axis=1)))


SETTLE_GAP = 5e-4  # m: how far above its support a settled pose is left


def settle_path(scene: Scene, path: np.ndarray, infos: list, validity: ObjectMotionValidity, max_step: float = 0.01,
                max_turn: float = np.radians(2.0)):
    """Lower each pose of a crust path onto its support: translate it along the nearest contact's normal
    until that gap is ``SETTLE_GAP``, and keep the move only if the pose stays valid (contact, force,
    reach) and the path's spacing bounds still hold.

    Planning in the crust tolerates a gap of up to the thickness, which the real robot's compliance
    closes. The replay's arm is stiff, so an object planned to hover 1.5 cm above the table would really
    hover, and the hand would carry all of its weight. Executing the settled path puts it on its support."""
    from .poses import rotation_angle

    settled, settled_infos, moved = [], [], []
    for pose, info in zip(path, infos):
        best, best_info = pose, info
        if len(info.contacts):
            k = int(np.argmin(info.contacts.distances))
            gap = info.contacts.distances[k]
            if gap > SETTLE_GAP:
                # First along the nearest contact's normal; if that is not valid, straight down, by
                # bisection on how far (the object drops under gravity until something holds it).
                for direction, tries in ((info.contacts.normals[k], 1), (np.array([0.0, 0.0, 1.0]), 8)):
                    shift = gap - SETTLE_GAP
                    for _ in range(tries):
                        candidate = pose.copy()
                        candidate[:3] -= shift * direction
                        ok, _, new_info = validity(candidate)
                        if ok:
                            best, best_info = candidate, new_info
                            break
                        shift *= 0.5
                    if best is not pose:
                        break
        settled.append(best)
        settled_infos.append(best_info)
        moved.append(best is not pose)

    def spaced(a, b):
        return np.linalg.norm(a[:3] - b[:3]) <= max_step + 1e-12 and rotation_angle(a, b) <= max_turn + 1e-12

    # Where a settled pose and its neighbour break the spacing, put both back (the originals are spaced).
    changed = True
    while changed:
        changed = False
        for i in range(len(settled) - 1):
            if not spaced(settled[i], settled[i + 1]):
                for k in (i, i + 1):
                    if moved[k]:
                        settled[k], settled_infos[k], moved[k] = path[k], infos[k], False
                        changed = True
    return np.array(settled), settled_infos


SUPPORT_GAP = 2e-3  # m: after settling, a support farther than this touches nothing and carries no force


def touching(contacts: ContactSet, gap: float = SUPPORT_GAP) -> ContactSet:
    """The contacts within ``gap`` of the object: the supports that carry load in what is executed."""
    keep = contacts.distances <= gap
    if np.all(keep):
        return contacts
    return ContactSet(contacts.points[keep], contacts.normals[keep], contacts.distances[keep], contacts.geoms[keep])


@dataclass(frozen=True)
class ExecutedForces:
    """The hand wrench along a settled path, as it will be executed. ``infeasible`` lists the steps whose
    QP (kinetic where contacts slide, only the touching supports) has no solution within the payload and
    the grasp: nothing falls back to the static force."""

    hand_forces: np.ndarray  # (N, 3)
    hand_torques: np.ndarray  # (N, 3)
    infeasible: tuple  # step indices
    reasons: tuple  # one per infeasible step
    sliding: int  # steps with a sliding contact
    dropped_supports: int  # contacts beyond SUPPORT_GAP, over the whole path


def executed_hand_forces(path: np.ndarray, infos: list, validity: ObjectMotionValidity,
                         gap: float = SUPPORT_GAP) -> ExecutedForces:
    """Hand force and torque along ``path`` with what physics will have: only the supports within ``gap``
    carry load, and each step ``path[i] -> path[i + 1]`` is :meth:`ForceConstraint.step`'s (kinetic
    friction where contacts slide, the single-support margin); the last pose is at rest (static QP)."""
    forces = np.zeros((len(path), 3))
    torques = np.zeros((len(path), 3))
    infeasible, reasons = [], []
    sliding = dropped = 0
    for i, (pose, info) in enumerate(zip(path, infos)):
        contacts = touching(info.contacts, gap)
        dropped += len(info.contacts) - len(contacts)
        result = None
        if i + 1 < len(path):
            result, reason, slides = validity.force.step(pose, path[i + 1], contacts, info.tcp)
            sliding += bool(slides)
        if result is None:
            result, reason = validity.force.check(pose, contacts, info.tcp)
        if reason:
            infeasible.append(i)
            reasons.append(reason)
            forces[i], torques[i] = info.hand_force, info.hand_torque
        else:
            forces[i], torques[i] = result.hand_force, result.hand_torque
    return ExecutedForces(forces, torques, tuple(infeasible), tuple(reasons), sliding, dropped)


def plan_object_motion(scene: Scene, candidate: GraspCandidate, thickness, sampler: str, rng: np.random.Generator,
                       limits: RRTLimits, settings: RRTSettings | None, deadline: float, progress=None,
                       friction: str = "kinetic"):
    """One RRT for one grasp; returns the RRT result."""
    grasp_pose = candidate.grasp.tcp_in_object
    validity = ObjectMotionValidity(scene, grasp_pose, thickness, grasp_width=candidate.grasp.width,
                                    grasp_depth=candidate.grasp.depth)
    if sampler == "project":
        bounds = UniformSampler.around(scene.start_pose, scene.goal_pose)
        chooser = ProjectSampler(bounds.low, bounds.high, CrustConstraint(scene, thickness), grasp_pose[:3])
        settings = settings or RRTSettings(rotation_weight=rotation_weight(scene), steer="screw")
    else:  # the paper's planner (samplers.PAPER_SAMPLER, PAPER_RRT): straight-line steering
        chooser = paper_sampler(scene.start_pose, scene.goal_pose)
        settings = settings or paper_settings(rotation_weight(scene))
    rrt = RRT(chooser, validity, settings, limits, progress, motion=validity.motion if friction == "kinetic" else None)
    result = rrt.plan(scene.start_pose, scene.goal_pose, seed=rng, deadline=deadline)
    if result.success:
        result.path, result.infos = settle_path(scene, result.path, result.infos, validity)
    return result, validity


def plan(scene: Scene, thickness="dynamic", sampler: str = "project", seed: int = 0,
         limits: RRTLimits = RRTLimits(), settings: RRTSettings | None = None, grasps: list | None = None,
         optimise_motion: bool = True, max_grasps: int | None = None, progress=None,
         friction: str = "kinetic") -> ManipulationPlan:
    """Plan the object motion and the robot motion for ``scene``; see the module docstring."""
    seed = _check_plan_arguments(scene, seed, limits, max_grasps)
    thickness = check_thickness_mode(thickness)
    if sampler not in SAMPLERS:
        raise ParameterError(f"unknown sampler {sampler!r}: use one of {', '.join(SAMPLERS)}")
    if friction not in FRICTION_MODELS:
        raise ParameterError(f"unknown friction model {friction!r}: use one of {', '.join(FRICTION_MODELS)}")
    t0 = time.perf_counter()
    mode = DYNAMIC if thickness == DYNAMIC else f"{thickness:g}"
    result = ManipulationPlan(False, "", scene.name, mode, sampler, int(seed))
    try:  # the one deadline covers grasp filtering too
        candidates = scene_candidates(scene, deadline=t0 + limits.max_time) if grasps is None else list(grasps)
    except GraspFilteringTimeout as timeout:
        result.reason = str(timeout)
        result.stats.update(time_grasps=time.perf_counter() - t0, time_total=time.perf_counter() - t0, grasps_tried=0)
        return result
    result.stats["time_grasps"] = time.perf_counter() - t0
    result.stats["candidates"] = len(candidates)
    if not candidates:
        result.reason = "no grasp is reachable without collision at both start and goal"
        return result
    if max_grasps is not None:
        candidates = candidates[:max_grasps]
    rng = np.random.default_rng(seed)
    time_rrt = time_motion = 0.0
    iterations = 0
    for number, candidate in enumerate(candidates):
        remaining = limits.max_time - (time.perf_counter() - t0)
        if remaining <= 0:
            result.grasp_outcomes.append({"grasp": candidate.grasp.index, "stage": "time", "reason": "time limit"})
            break
        _log_stage(number, candidates, "object motion", t0, limits)
        rrt_result, validity = plan_object_motion(scene, candidate, thickness, sampler, rng, limits, settings, remaining, progress,
                                                  friction)
        time_rrt += rrt_result.time_search + rrt_result.time_smoothing
        iterations += rrt_result.iterations
        outcome = {"grasp": candidate.grasp.index, "stage": "object motion", "iterations": rrt_result.iterations,
                   "nodes": rrt_result.nodes, "time": rrt_result.time_search + rrt_result.time_smoothing,
                   "reason": rrt_result.reason}
        if not rrt_result.success:
            _log_stage(number, candidates, "object motion", t0, limits, f"failed: {rrt_result.reason}")
            result.grasp_outcomes.append(outcome)
            if rrt_result.reason.startswith(("start pose is invalid", "goal pose is invalid")) and "force" not in rrt_result.reason and "reach" not in rrt_result.reason:
                break  # the start or goal itself is not in contact: no grasp changes that
            continue
        path, infos = rrt_result.path, rrt_result.infos
        result.object_path = path
        result.grasp = candidate.grasp
        result.static_hand_forces = np.array([info.hand_force for info in infos])
        executed = executed_hand_forces(path, infos, validity)
        result.stats.update({f"motion_{k}": v for k, v in validity.motion_stats.items()})
        result.stats.update(executed_steps=len(path), executed_sliding=executed.sliding,
                            executed_infeasible=len(executed.infeasible), supports_beyond_gap=executed.dropped_supports)
        if executed.infeasible and friction == "static":
            logger.warning("%s: %d of %d steps keep the static hand force: no kinetic balance (first, step %d: %s)",
                           scene.name, len(executed.infeasible), len(path), executed.infeasible[0], executed.reasons[0])
        elif executed.infeasible:
            outcome.update(stage="executed forces", reason=f"{len(executed.infeasible)} of {len(path)} settled steps have "
                           f"no force balance with kinetic friction and the touching supports (first, step "
                           f"{executed.infeasible[0]}: {executed.reasons[0]})")
            _log_stage(number, candidates, "object motion", t0, limits, f"failed: {outcome['reason']}")
            result.grasp_outcomes.append(outcome)
            continue
        result.hand_forces, result.hand_torques = executed.hand_forces, executed.hand_torques
        result.thicknesses = np.array([info.thickness for info in infos])
        result.contact_counts = np.array([len(info.contacts) for info in infos])
        result.stats.update(iterations=rrt_result.iterations, nodes=rrt_result.nodes,
                            time_search=rrt_result.time_search, time_smoothing=rrt_result.time_smoothing)
        if optimise_motion:
            from .motion import optimise_robot_motion  # the stage below; imported late, it needs the path

            _log_stage(number, candidates, "robot motion", t0, limits)
            t_motion = time.perf_counter()
            trajectory = optimise_robot_motion(scene, candidate, path, result.hand_forces, result.hand_torques)
            time_motion += time.perf_counter() - t_motion
            if not trajectory.success:
                _log_stage(number, candidates, "robot motion", t0, limits, f"failed: {trajectory.reason}")
                outcome.update(stage="robot motion", reason=trajectory.reason)
                result.grasp_outcomes.append(outcome)
                continue
            result.robot_trajectory = trajectory
        outcome["reason"] = ""
        result.grasp_outcomes.append(outcome)
        result.success = True
        result.stats["grasp_rank"] = number
        break
    result.stats.update(time_rrt=time_rrt, time_motion=time_motion, time_total=time.perf_counter() - t0,
                        iterations_total=iterations, grasps_tried=len(result.grasp_outcomes))
    if not result.success:
        reasons = [o["reason"] for o in result.grasp_outcomes if o.get("reason")]
        result.reason = (reasons[0] if len(set(reasons)) == 1 else
                         f"no grasp of {len(result.grasp_outcomes)} tried succeeded; first: {reasons[0] if reasons else 'time limit'}")
        result.object_path = np.zeros((0, 7))
    return result
