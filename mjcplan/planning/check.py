"""Can this task be attempted? A scene's start and goal, and its grasps, checked before any planning.

:func:`check_scene` answers, for the start and the goal pose of the object:

- **contact**: the crust classification (:func:`mjcplan.contact.crust.classify`) at ``thickness`` (default 5 mm, the
  paper's thinnest crust): ``contact`` (resting on its supports, named), ``collision`` (penetrating, by how
  much and into what) or ``free`` (floating, how far above the nearest environment geom, measured up to
  10 cm);
- **at rest by itself**: the object alone in the environment (the robot removed), let go for
  ``SETTLE_TIME`` of physics: how far it moves and turns. More than ``REST_MOTION`` / ``REST_ROTATION`` means
  it is not at rest where the scene puts it (it would be held, or it slides or tips);
- **grasps**: every annotated grasp (:func:`mjcplan.grasping.annotation.annotate_grasps`) checked at both poses by
  :func:`mjcplan.grasping.feasibility.check_grasp`, the rejections counted by cause (:data:`~mjcplan.grasping.grasps.REJECTION_CAUSES`)
  and by what was hit; the nearest misses (rejected grasps with the smallest ``PoseCheck.miss``: how deep the
  gripper cut, how far beyond the reach, how far the IK stopped short); one sentence of advice per dominant
  cause.

The task can be attempted (:attr:`SceneCheck.ok`) when the start and the goal are both in contact, neither
penetrates, and some grasp is feasible at both; otherwise :attr:`SceneCheck.reason` says why, in one line.
Then (``probe=True``, the default) :func:`mjcplan.planning.probe.probe_scene` asks the planner's own questions
at the ends (a necessary condition: when no grasp passes them the check fails) and along the direct motion
(a heuristic: :attr:`SceneCheck.verdict` ``warn`` when it fails for the best grasps, with one line each of
what looks infeasible and what to change in ``probe.findings``).
:func:`mjcplan.files.render.render_check` draws the start and the goal with the grasps coloured by their outcome (the paper's
Fig. 5b: green feasible, red collided, yellow unreachable, grey too wide).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from mjcplan.contact.crust import COLLISION, COMPILED_MARGIN, CONTACT, check_thickness, classify, planning_spec
from mjcplan.contact.nudge import rest_warning
from mjcplan.errors import ParameterError, check_number
from mjcplan.grasping.annotation import annotate_grasps
from mjcplan.grasping.feasibility import WIDTH_CLEARANCE, check_grasp
from mjcplan.grasping.grasps import FEASIBLE, GRIPPER_COLLISION, IK_FAILED, OUT_OF_REACH, ROBOT_COLLISION, TOO_WIDE
from mjcplan.planning.probe import FAIL, OK, WARN, ProbeResult, format_probe, probe_scene
from mjcplan.planning.request import check_thickness_mode
from mjcplan.poses import rotation_angle
from mjcplan.robot.kinematics import ArmModel
from mjcplan.scene import Scene, require_scene

SETTLE_TIME = 0.5  # s of physics with the object alone
MAX_SETTLE_TIME = 60.0  # s: check_scene's settling is bounded (a huge one would simulate for ever)
REST_MOTION = 0.005  # m: moving more than this alone, the object is not at rest
REST_ROTATION = np.radians(2.0)  # rad
DEFAULT_THICKNESS = 0.005  # m
NEAREST_MISSES = 5


@dataclass(frozen=True)
class PoseReport:
    """The object at one of the scene's poses (``name``: "start" or "goal")."""

    name: str
    status: str  # free | contact | collision, at ``thickness``
    thickness: float  # m
    distance: float  # m, the smallest signed object-environment distance (inf beyond 10 cm)
    nearest: str  # the environment geom at that distance ("" beyond 10 cm)
    supports: tuple  # environment geoms within the thickness
    settle_motion: float  # m the object moves alone in SETTLE_TIME
    settle_rotation: float  # rad it turns
    feasible: int  # grasps feasible at this pose
    rejections: dict  # cause -> grasps rejected here for it
    hit: dict  # "cause: geom" -> grasps that cut that geom here

    @property
    def at_rest(self) -> bool:
        return bool(self.settle_motion <= REST_MOTION and self.settle_rotation <= REST_ROTATION)


@dataclass(frozen=True)
class Miss:
    """A rejected grasp and by how much it missed (``PoseCheck.miss``, m; nan when not measured)."""

    grasp: int  # Grasp.index
    where: str  # "start" | "goal" | "start and goal"
    cause: str
    geoms: tuple
    miss: float
    detail: str


@dataclass(frozen=True)
class SceneCheck:
    """What :func:`check_scene` found (see the module docstring)."""

    scene: str
    grasps: int  # annotated
    too_wide_pairs: int  # antipodal pairs wider than the gripper, never annotated
    feasible_both: int  # grasps feasible at the start and at the goal
    start: PoseReport
    goal: PoseReport
    nearest_misses: tuple  # Miss, nearest first
    advice: tuple  # sentences: what to change
    reason: str  # "" when ok, else one line
    outcomes: tuple = ()  # (Grasp, start PoseCheck, goal PoseCheck) for every grasp, for the picture
    warnings: tuple = ()  # sentences that do not stop the task: a goal the object rolls or tips from (contact.nudge)
    probe: ProbeResult | None = None  # the feasibility probe, when asked for and the static checks pass

    @property
    def ok(self) -> bool:
        return not self.reason

    @property
    def verdict(self) -> str:
        """``fail`` (not :attr:`ok`), ``warn`` (the probe's direct motion or an end's support gap looks bad,
        or a warning: the goal a neutral rest) or ``ok``."""
        if not self.ok:
            return FAIL
        verdict = self.probe.verdict if self.probe is not None else OK
        return WARN if verdict == OK and self.warnings else verdict

    def to_dict(self) -> dict:
        def pose(report: PoseReport) -> dict:
            return {"status": report.status, "thickness": report.thickness, "distance": _finite(report.distance),
                    "nearest": report.nearest, "supports": list(report.supports), "at_rest": report.at_rest,
                    "settle_motion": _finite(report.settle_motion), "settle_rotation": _finite(report.settle_rotation),
                    "feasible_grasps": report.feasible, "rejections": dict(report.rejections), "hit": dict(report.hit)}

        return {"scene": self.scene, "ok": self.ok, "verdict": self.verdict, "reason": self.reason, "grasps": self.grasps,
                "too_wide_pairs": self.too_wide_pairs, "feasible_both": self.feasible_both,
                "start": pose(self.start), "goal": pose(self.goal), "advice": list(self.advice), "warnings": list(self.warnings),
                "nearest_misses": [{"grasp": m.grasp, "where": m.where, "cause": m.cause, "geoms": list(m.geoms),
                                    "miss": _finite(m.miss), "detail": m.detail} for m in self.nearest_misses],
                "probe": self.probe.to_dict() if self.probe is not None else None}


def _finite(value: float):
    return float(value) if np.isfinite(value) else None


def settle(scene: Scene, pose: np.ndarray, duration: float = SETTLE_TIME) -> tuple[float, float]:
    """(m moved, rad turned) by the object let go at ``pose`` alone in the environment for ``duration`` s
    of the scene's own physics (the robot removed: an MjSpec edit)."""
    model = planning_spec(scene).compile()
    data = mujoco.MjData(model)
    adr = int(model.jnt_qposadr[model.body_jntadr[model.body("object").id]])
    data.qpos[adr : adr + 7] = pose
    for _ in range(max(1, int(round(duration / model.opt.timestep)))):
        mujoco.mj_step(model, data)
    end = data.qpos[adr : adr + 7].copy()
    if not np.all(np.isfinite(end)):
        return np.inf, np.inf
    return float(np.linalg.norm(end[:3] - pose[:3])), float(rotation_angle(pose, end))


def _pose_contact(scene: Scene, pose: np.ndarray, thickness: float) -> tuple:
    """(status, distance, nearest geom, supports) of the object at ``pose``."""
    state = classify(scene, pose, thickness)
    wide = classify(scene, pose, COMPILED_MARGIN)  # the nearest geom within 10 cm, wherever it is
    nearest = ""
    if len(wide.contacts):
        nearest = scene.geom_name(int(wide.contacts.geoms[int(np.argmin(wide.contacts.distances))]))
    supports = tuple(sorted({scene.geom_name(int(g)) for g in state.contacts.geoms}))
    return state.status, wide.min_distance, nearest, supports


def _rejection_counts(checks: list) -> tuple[int, dict, dict]:
    feasible = sum(1 for check in checks if check.status == FEASIBLE)
    causes = Counter(check.cause or check.status for check in checks if check.status != FEASIBLE)
    hit = Counter(f"{check.cause}: {geom}" for check in checks if check.status != FEASIBLE for geom in check.geoms)
    return feasible, dict(causes.most_common()), dict(hit.most_common())


def check_scene(scene: Scene, thickness: float = DEFAULT_THICKNESS, settle_time: float = SETTLE_TIME,
                probe: bool = True, probe_thickness="dynamic") -> SceneCheck:
    """Check ``scene`` before planning: see the module docstring. ``probe``: also the feasibility probe, with
    the planner's crust ``probe_thickness`` (its default, ``"dynamic"``, or metres)."""
    require_scene(scene, "check_scene()")
    thickness = check_thickness(thickness)
    if not check_number(settle_time, "settle_time", 0.0) <= MAX_SETTLE_TIME:
        raise ParameterError(f"settle_time is at most {MAX_SETTLE_TIME:g} s of physics, got {settle_time!r}")
    grasp_set = annotate_grasps(scene)
    arm = ArmModel(scene)
    outcomes = tuple((g, check_grasp(scene, g, scene.start_pose, arm), check_grasp(scene, g, scene.goal_pose, arm))
                     for g in grasp_set.grasps)
    reports = []
    for index, (name, pose) in enumerate((("start", scene.start_pose), ("goal", scene.goal_pose))):
        status, distance, nearest, supports = _pose_contact(scene, pose, thickness)
        motion, turn = settle(scene, pose, settle_time)
        feasible, causes, hit = _rejection_counts([outcome[1 + index] for outcome in outcomes])
        reports.append(PoseReport(name, status, thickness, distance, nearest, supports, motion, turn, feasible, causes, hit))
    start, goal = reports
    both = sum(1 for _, s, g in outcomes if s.status == FEASIBLE and g.status == FEASIBLE)
    misses = _nearest_misses(outcomes)
    advice = _advice(scene, start, goal, both, grasp_set.infeasible_width, len(outcomes), misses)
    warning = rest_warning(scene, scene.goal_pose) if goal.status == CONTACT and goal.at_rest else ""
    result = SceneCheck(scene.name, len(outcomes), grasp_set.infeasible_width, both, start, goal, misses, advice,
                        _reason(start, goal, both, len(outcomes)), outcomes, (warning,) if warning else ())
    if not probe or not result.ok:
        return result
    found = probe_scene(scene, result, check_thickness_mode(probe_thickness))
    return replace(result, probe=found, reason=found.reason if found.verdict == FAIL else "")


def _reason(start: PoseReport, goal: PoseReport, both: int, annotated: int) -> str:
    for report in (start, goal):
        if report.status == COLLISION:
            return f"the object penetrates {report.nearest} by {-report.distance * 1000:.1f} mm at the {report.name}"
    for report in (start, goal):
        if report.status != CONTACT:
            where = (f"{report.distance * 1000:.1f} mm from {report.nearest}" if np.isfinite(report.distance)
                     else "more than 10 cm from any environment geom")
            return f"the object floats at the {report.name} ({where}; the crust is {report.thickness * 1000:.0f} mm)"
    for report in (start, goal):
        if not report.at_rest:  # the replay lets go at the goal: the object must stay there by itself
            return (f"the object does not stay at the {report.name} by itself (alone for {SETTLE_TIME:g} s it moves "
                    f"{report.settle_motion * 1000:.1f} mm / {np.degrees(report.settle_rotation):.1f} deg): give it a support "
                    f"there or choose a resting pose")
    if annotated == 0:
        return "no grasp is annotated on the object: it has no feature the gripper can pinch"
    if both == 0:
        return (f"no grasp of {annotated} is feasible at both start and goal (start: {_tally(start)}; "
                f"goal: {_tally(goal)})")
    return ""


def _tally(report: PoseReport) -> str:
    """"12 feasible, most rejected: gripper collision with floor (150)"."""
    text = f"{report.feasible} feasible"
    if report.rejections:
        cause, count = next(iter(report.rejections.items()))
        geoms = [key.split(": ", 1)[1] for key in report.hit if key.startswith(f"{cause}: ")]
        text += f", most rejected: {cause}" + (f" with {geoms[0]}" if geoms else "") + f" ({count})"
    return text


def _nearest_misses(outcomes) -> tuple:
    """Rejected grasps, those feasible at one end first, then by how little they missed."""
    rows = []
    for grasp, start, goal in outcomes:
        failed = [(name, check) for name, check in (("start", start), ("goal", goal)) if check.status != FEASIBLE]
        if not failed:
            continue
        name, check = failed[0]
        where = "start and goal" if len(failed) == 2 else name
        miss = check.miss if np.isfinite(check.miss) else np.inf
        rows.append((len(failed), miss, grasp.index, Miss(grasp.index, where, check.cause or check.status,
                                                          tuple(check.geoms), check.miss, check.detail)))
    rows.sort(key=lambda row: row[:3])
    return tuple(row[3] for row in rows[:NEAREST_MISSES])


def _cause_advice(scene: Scene, report: PoseReport, misses: tuple) -> str:
    """One sentence for the commonest rejection at ``report``'s pose."""
    cause = next(iter(report.rejections))
    nearest = [m for m in misses if m.cause == cause and report.name in m.where and np.isfinite(m.miss)]
    phrase = {GRIPPER_COLLISION: "the shallowest cuts {} mm into it", OUT_OF_REACH: "the nearest {} mm beyond it",
              IK_FAILED: "the nearest stops {} mm short"}.get(cause, "missed by {} mm")
    near = f" ({phrase.format(f'{nearest[0].miss * 1000:.0f}')})" if nearest else ""
    pinch = (scene.robot.gripper_max_opening - 2 * WIDTH_CLEARANCE) * 1000
    geoms = [key.split(": ", 1)[1] for key in report.hit if key.startswith(f"{cause}: ")]
    what = ", ".join(geoms[:3]) or "the environment"
    if cause == GRIPPER_COLLISION:
        return (f"the fingers collide with {what} at the {report.name}{near}: raise the object or give it a feature "
                f"<= {pinch:.0f} mm the pads can pinch with room for a finger (about 4 cm) around it")
    if cause == ROBOT_COLLISION:
        return f"the arm collides with {what} at the {report.name}: move the object or that geom so the arm passes clear"
    if cause == OUT_OF_REACH:
        return (f"the grasps at the {report.name} lie beyond the arm's reach{near}: bring the object within "
                f"{scene.robot.tcp_reach:.3f} m of the shoulder ({scene.robot.shoulder_offset[2]:.3f} m up, over the "
                f"base's slide x in [{scene.robot.base_range[0]:g}, {scene.robot.base_range[1]:g}] m)")
    if cause == IK_FAILED:
        return (f"IK does not reach the grasps at the {report.name}{near}: the wrist (at most 649 mm from the shoulder), "
                "not the TCP's reach, is the limit; bring the object nearer the robot or give it features facing it")
    if cause == TOO_WIDE:
        return f"the grasped features are wider than the gripper: give the object a feature <= {pinch:.0f} mm thick"
    return f"{report.rejections[cause]} grasps are rejected at the {report.name} ({cause})"


def _advice(scene: Scene, start: PoseReport, goal: PoseReport, both: int, too_wide: int, annotated: int, misses) -> tuple:
    advice = []
    for report in (start, goal):
        if report.status == COLLISION:
            advice.append(f"raise the object at the {report.name} by {-report.distance * 1000:.1f} mm out of {report.nearest}")
        elif report.status != CONTACT:
            where = f"by {report.distance * 1000:.1f} mm onto {report.nearest}" if np.isfinite(report.distance) else "onto a support"
            advice.append(f"lower the object at the {report.name} {where}: it must rest on the environment")
        elif not report.at_rest:
            advice.append(f"alone at the {report.name} the object moves {report.settle_motion * 1000:.0f} mm and turns "
                          f"{np.degrees(report.settle_rotation):.1f} deg in {SETTLE_TIME} s: it does not rest there by itself")
    if annotated == 0:
        pinch = (scene.robot.gripper_max_opening - 2 * WIDTH_CLEARANCE) * 1000
        advice.append(f"no antipodal feature <= {pinch:.0f} mm was found ({too_wide} pairs too wide): give the object "
                      "a rim, edge or handle the pads can pinch")
    elif both == 0:
        sentences = [_cause_advice(scene, report, misses) for report in (start, goal) if report.rejections]
        if len(sentences) == 2 and sentences[1] == sentences[0].replace("at the start", "at the goal"):
            sentences = [sentences[0].replace("at the start", "at the start and at the goal")]
        advice += sentences
        if start.feasible and goal.feasible:
            advice.append(f"{start.feasible} grasps are feasible at the start and {goal.feasible} at the goal, but no "
                          "grasp at both: the object must be held the same way at both ends")
    return tuple(advice)


def _pose_line(report: PoseReport) -> str:
    if report.status == CONTACT:
        contact = f"in contact with {', '.join(report.supports)}"
    elif report.status == COLLISION:
        contact = f"PENETRATING {report.nearest} by {-report.distance * 1000:.1f} mm"
    elif np.isfinite(report.distance):
        contact = f"FLOATING {report.distance * 1000:.1f} mm from {report.nearest}"
    else:
        contact = "FLOATING more than 10 cm from the environment"
    rest = "at rest by itself" if report.at_rest else "NOT at rest by itself"
    rejected = ", ".join(f"{cause} {count}" for cause, count in report.rejections.items()) or "none"
    by_cause: dict = {}
    for key, count in report.hit.items():
        cause, geom = key.split(": ", 1)
        by_cause.setdefault(cause, []).append(f"{geom} {count}")
    hit = "; ".join(f"{cause} with {', '.join(geoms)}" for cause, geoms in by_cause.items())
    return (f"{report.name:<5}  {contact} (crust {report.thickness * 1000:.0f} mm); {rest} (alone for {SETTLE_TIME} s: "
            f"{report.settle_motion * 1000:.1f} mm, {np.degrees(report.settle_rotation):.1f} deg)\n"
            f"       grasps feasible {report.feasible}; rejected: {rejected}" + (f"\n       hit: {hit}" if hit else ""))


def format_check(check: SceneCheck) -> str:
    """The check as text: one block per pose, the nearest misses, the advice, and a last line OK or FAIL."""
    lines = [(f"{check.scene}: {check.grasps} grasps annotated ({check.too_wide_pairs} antipodal pairs too wide for "
             f"the gripper), {check.feasible_both} feasible at both start and goal"),
             _pose_line(check.start), _pose_line(check.goal)]
    if check.nearest_misses and not check.ok:
        lines.append("nearest misses:")
        for m in check.nearest_misses:
            by = f", missed by {m.miss * 1000:.1f} mm" if np.isfinite(m.miss) else ""
            lines.append(f"  grasp #{m.grasp} at the {m.where}: {m.cause}{by} ({m.detail})")
    lines += [f"advice: {sentence}" for sentence in check.advice] + [f"warning: {sentence}" for sentence in check.warnings]
    if check.probe is not None:
        lines += format_probe(check.probe)
    attempt = f"the task can be attempted ({check.feasible_both} grasps feasible at both ends)"
    if check.verdict == FAIL:
        lines.append(f"FAIL: {check.reason}")
    elif check.verdict == OK:
        passed = [p for p in check.probe.grasps if p.passed] if check.probe is not None else []
        lines.append(f"OK: {attempt}" + (f"; the direct motion passes the probe with grasp #{passed[0].grasp}" if passed else ""))
    else:
        why = check.probe.reason if check.probe is not None and check.probe.verdict == WARN else check.warnings[0]
        lines.append(f"WARN: {attempt}, but {why}")
    return "\n".join(lines)
