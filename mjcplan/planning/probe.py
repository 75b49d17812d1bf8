"""A quick feasibility probe after :func:`~mjcplan.planning.check.check_scene`: does the planner have a chance?

The static check says the task *can be attempted*: start and goal rest on their supports and some grasp is
feasible at both. The probe asks the planner's own questions (:class:`~mjcplan.planning.constraints.ObjectMotionValidity`,
with the planner's default dynamic crust and kinetic friction) in two parts:

- **The ends** (a necessary condition, proved): every grasp feasible at both ends is checked at the start and
  the goal as the RRT checks them first (reach, crust at the thickness its TCP gives, the force QP with the
  grasp's wrench limit within the payload). If no grasp passes both, every grasp's RRT stops at once
  (``START_INVALID``/``GOAL_INVALID``): the verdict is ``FAIL``. A support gap beyond
  :data:`~mjcplan.planning.executed.SUPPORT_GAP` at an end, which the executed forces ignore, is a warning.
- **The direct motion** (a heuristic): for the :data:`PROBE_GRASPS` best candidates, in the planner's order,
  :data:`PROBE_STEPS` steps of the screw motion start -> goal (:func:`~mjcplan.poses.screw_path`; for a turn of
  more than 150° the sense that needs the smaller projection), each interior pose projected into the crust as
  the planner's ``project`` sampler does, checked as an RRT node (reach, crust, force with the grasp) and as
  an RRT edge (kinetic friction where a contact slides), then IK at each pose
  (:func:`~mjcplan.grasping.feasibility.check_grasp`: reach, collisions of gripper and arm) and the arm's static
  torques with that pose's hand force. The base's travel (the TCP's x along the motion, clamped to the
  slide) is reported. If some grasp passes every pose and step, the direct motion is a plan's object path
  up to the RRT's spacing, settling and the robot motion's continuity (sufficient for what is sampled, not
  a proof); if none does, the first failure of each grasp says where and why, and the verdict is ``WARN``:
  the planner searches other motions (a pivot or a tumble's direct motion usually cuts into or leaves its
  support, an honest ``WARN``), it is no proof that none exists.

``FAIL`` proves the planner (default thickness and friction) cannot plan; ``OK`` and ``WARN`` prove nothing,
they rank the chances (measured in README, `mjcplan check`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import qpsolvers

from mjcplan.contact.compliance import base_position_for_tcp
from mjcplan.contact.contacts import slip_directions
from mjcplan.contact.statics import DEFAULT_FRICTION
from mjcplan.grasping.feasibility import check_grasp
from mjcplan.grasping.grasps import FEASIBLE
from mjcplan.grasping.ranking import LazyCandidates
from mjcplan.outcomes import RejectionKind
from mjcplan.planning.constraints import DYNAMIC, ObjectMotionValidity, tcp_position
from mjcplan.planning.executed import SUPPORT_GAP, executed_hand_forces, settle_path, touching
from mjcplan.planning.samplers import projection_sampler
from mjcplan.poses import rotation_angle, screw_path
from mjcplan.scene import Scene

PROBE_GRASPS = 3  # the planner's best candidates probed along the direct motion
PROBE_STEPS = 10  # steps of the direct motion: PROBE_STEPS - 1 interior poses
OK, WARN, FAIL = "ok", "warn", "fail"
IK_FAILURE = "ik"  # GraspProbe.kind of a pose IK does not reach (or reaches only in collision)
TORQUE = "torque"  # GraspProbe.kind of a pose whose static arm torques exceed the limits
EXECUTED = "executed forces"  # GraspProbe.kind of a settled pose or step without a balance (the pipeline's stage)


@dataclass(frozen=True)
class GraspProbe:
    """One grasp along the direct motion: ``kind`` "" when every pose and step passed, else the first
    failure's kind (a :class:`~mjcplan.outcomes.RejectionKind` value, :data:`IK_FAILURE` or :data:`TORQUE`) at
    ``fraction`` of the motion, ``value`` its number (N, m or a torque ratio), ``detail`` its text."""

    grasp: int  # Grasp.index
    rank: int  # 0: the planner's first candidate
    kind: str
    fraction: float
    value: float
    detail: str
    peak_hand_force: float  # N, the largest least hand force over the poses that balanced
    base_travel: tuple  # (min, max) base x along the motion, m (the TCP's x clamped to the slide)
    any_grip_force: float = np.nan  # N, at a force failure: least_force_any_grip there (inf: no balance at all)

    @property
    def passed(self) -> bool:
        return not self.kind


@dataclass(frozen=True)
class ProbeResult:
    """What :func:`probe_scene` found (see the module docstring)."""

    verdict: str  # OK | WARN | FAIL
    ends_valid: int  # grasps feasible at both ends that the planner's first check accepts at both
    ends_checked: int
    end_rejections: dict  # "start: kind" / "goal: kind" -> grasps
    grasps: tuple  # GraspProbe, best candidate first
    findings: tuple  # one line each: what looks infeasible and what to change
    reason: str  # the verdict's line: "" when OK
    time: float  # s

    def to_dict(self) -> dict:
        return {"verdict": self.verdict, "reason": self.reason, "ends_valid": self.ends_valid,
                "ends_checked": self.ends_checked, "end_rejections": dict(self.end_rejections),
                "findings": list(self.findings), "time": self.time,
                "grasps": [{"grasp": g.grasp, "rank": g.rank, "passed": g.passed, "kind": g.kind,
                            "fraction": g.fraction, "value": _finite(g.value), "detail": g.detail,
                            "peak_hand_force": _finite(g.peak_hand_force), "any_grip_force": _finite(g.any_grip_force),
                            "base_travel": list(g.base_travel)}
                           for g in self.grasps]}


def _finite(value: float):
    return float(value) if np.isfinite(value) else None


def _validity(scene: Scene, grasp, thickness) -> ObjectMotionValidity:
    return ObjectMotionValidity(scene, grasp.tcp_in_object, thickness, grasp_width=grasp.width, grasp_depth=grasp.depth)


def check_ends(scene: Scene, grasps: list, thickness=DYNAMIC) -> tuple[set, dict, dict]:
    """(the indices of the grasps valid at both ends, rejections "start: kind" -> count, the first rejection
    of each such key) of the planner's first check of each grasp: its RRT's start and goal validity."""
    valid, counts, examples = set(), {}, {}
    for grasp in grasps:
        validity = _validity(scene, grasp, thickness)
        bad = False
        for name, pose in (("start", scene.start_pose), ("goal", scene.goal_pose)):
            ok, rejection, _ = validity(pose)
            if not ok:
                key = f"{name}: {rejection.kind}"
                counts[key] = counts.get(key, 0) + 1
                examples.setdefault(key, rejection)
                bad = True
        if not bad:
            valid.add(grasp.index)
    return valid, dict(sorted(counts.items(), key=lambda item: -item[1])), examples


def direct_motion(scene: Scene, grasp, thickness=DYNAMIC, steps: int = PROBE_STEPS) -> tuple[np.ndarray, list]:
    """The screw motion start -> goal in ``steps`` steps, each interior pose projected into the crust by
    the planner's ``project`` sampler for ``grasp`` (None where it finds none). For a turn of more than
    150° both senses are tried and the one whose projections move the poses less is kept."""
    start, goal = scene.start_pose, scene.goal_pose
    fractions = np.linspace(0.0, 1.0, steps + 1)
    sampler, _ = projection_sampler(scene, thickness, grasp.tcp_in_object)
    rng = np.random.default_rng(0)  # the projection draws nothing; refine takes a generator
    best = None
    for long_way in ((False, True) if rotation_angle(start, goal) > np.radians(150) else (False,)):
        raw = screw_path(start, goal, fractions, long_way=long_way)
        poses = [raw[0]] + [sampler.refine(pose, rng) for pose in raw[1:-1]] + [raw[-1]]
        moved = sum(np.linalg.norm(p[:3] - r[:3]) if p is not None else 1.0 for p, r in zip(poses, raw))
        if best is None or moved < best[0]:
            best = (moved, poses)
    return fractions, best[1]


FORCE_KINDS = (RejectionKind.PAYLOAD, RejectionKind.GRASP_LIMIT, RejectionKind.FORCE, RejectionKind.KINETIC, EXECUTED)


def least_force_any_grip(scene: Scene, pose: np.ndarray, contacts, next_pose: np.ndarray | None = None,
                         mu: float = DEFAULT_FRICTION, facets: int = 16) -> float:
    """A lower bound of the hand force (N) that holds the object at ``pose`` with ``contacts``, whatever the
    grip and wherever the hand: the force balance alone, the hand's torque free, every support force in
    the pyramid of ``facets`` sides *circumscribing* its friction cone (a contact that slides on the way to
    ``next_pose``: kinetic friction, its one direction). The supports share the weight as best they can."""
    directions = None if next_pose is None else slip_directions(pose, next_pose, contacts)
    weight = np.array([0.0, 0.0, -scene.object.weight])
    columns = []
    wide = mu / np.cos(np.pi / facets)  # the circumscribed pyramid's edges: every cone force is inside
    angles = 2 * np.pi * np.arange(facets) / facets
    for i, normal in enumerate(contacts.normals):
        if directions is not None and np.dot(directions[i], directions[i]) > 0:
            columns.append((normal - mu * directions[i])[:, None])
            continue
        t1 = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(normal, t1)
        columns.append((normal[:, None] + wide * (np.outer(t1, np.cos(angles)) + np.outer(t2, np.sin(angles)))))
    edges = np.hstack(columns) if columns else np.zeros((3, 0))
    n = edges.shape[1]
    P = np.diag(np.concatenate([np.ones(3), np.full(n, 1e-9)]))
    A = np.hstack([np.eye(3), edges])  # F_h + Σ f + G = 0
    lb = np.concatenate([np.full(3, -np.inf), np.zeros(n)])
    x = qpsolvers.solve_qp(P, np.zeros(3 + n), A=A, b=-weight, lb=lb, solver="daqp")
    return float(np.linalg.norm(x[:3])) if x is not None else np.inf


def probe_grasp(scene: Scene, candidate, rank: int, arm, thickness=DYNAMIC, steps: int = PROBE_STEPS) -> GraspProbe:
    """The direct motion for one :class:`~mjcplan.grasping.grasps.GraspCandidate` (see the module docstring)."""
    grasp = candidate.grasp
    validity = _validity(scene, grasp, thickness)
    fractions, poses = direct_motion(scene, grasp, thickness, steps)
    tcps = [tcp_position(p, validity.grasp_position) for p in poses if p is not None]
    bases = [base_position_for_tcp(scene, tcp) for tcp in tcps]
    travel = (float(min(bases)), float(max(bases)))
    infos, peak = [], 0.0

    def failed(kind, k, value, detail, point=np.nan):
        return GraspProbe(grasp.index, rank, str(kind), float(fractions[k]), float(value), detail, peak, travel, point)

    for k, pose in enumerate(poses):
        if pose is None:
            return failed(RejectionKind.PROJECTION, k, np.nan, "the direct motion has no crust pose here (it leaves "
                          "the environment by more than the projection's 9 cm)")
        ok, rejection, info = validity(pose)
        if not ok:
            value = np.nan if rejection.value is None else rejection.value
            point = np.nan
            if rejection.kind in FORCE_KINDS:
                tcp = tcp_position(pose, validity.grasp_position)
                state, _ = validity.crust.check(pose, validity.crust.thickness_at(tcp))
                point = least_force_any_grip(scene, pose, state.contacts)
            return failed(rejection.kind, k, value, rejection.detail, point)
        peak = max(peak, float(np.linalg.norm(info.hand_force)))
        infos.append(info)
    for k in range(len(poses) - 1):  # the RRT's edge check (ObjectMotionValidity.motion), keeping the forces
        result, reason, _ = validity.force.step(poses[k], poses[k + 1], infos[k].contacts, infos[k].tcp)
        if result is not None and reason:
            point = least_force_any_grip(scene, poses[k], infos[k].contacts, poses[k + 1])
            return failed(RejectionKind.KINETIC, k, result.hand_force_norm, reason, point)
        if result is not None:
            peak = max(peak, result.hand_force_norm)
    # What the pipeline executes: the poses lowered onto their supports, only supports within SUPPORT_GAP
    # carrying load (the probe's steps are far apart: no spacing bound).
    poses, infos = settle_path(scene, np.array(poses), infos, validity, max_step=np.inf, max_turn=np.inf)
    executed = executed_hand_forces(poses, infos, validity)
    if executed.infeasible:
        k = executed.infeasible[0]
        contacts = touching(infos[k].contacts)
        point = least_force_any_grip(scene, poses[k], contacts, poses[k + 1] if k + 1 < len(poses) else None)
        return failed(EXECUTED, k, np.nan, f"settled onto the supports within {SUPPORT_GAP * 1000:.0f} mm: "
                      f"{executed.reasons[0]}", point)
    peak = max(peak, float(np.max(np.linalg.norm(executed.hand_forces, axis=1))))
    for k, (pose, force) in enumerate(zip(poses, executed.hand_forces)):
        check = candidate.start if k == 0 else candidate.goal if k == len(poses) - 1 else check_grasp(scene, grasp, pose, arm)
        if check.status != FEASIBLE:
            return failed(IK_FAILURE, k, check.miss, f"{check.cause or check.status}: {check.detail}")
        ratios = np.abs(arm.joint_torques(check.q, force)) / scene.robot.torque_limits
        if np.max(ratios) > 1.0:
            joint = int(np.argmax(ratios))
            return failed(TORQUE, k, float(np.max(ratios)), f"joint{joint + 1} needs {np.max(ratios):.2f} x its torque "
                          f"limit holding {np.linalg.norm(force):.1f} N")
    return GraspProbe(grasp.index, rank, "", 1.0, np.nan, "", peak, travel)


def probe_scene(scene: Scene, check, thickness=DYNAMIC, grasps: int = PROBE_GRASPS, steps: int = PROBE_STEPS) -> ProbeResult:
    """The probe of the module docstring after ``check`` (a :class:`~mjcplan.planning.check.SceneCheck` that is
    ok: the grasps it found feasible at both ends are the planner's candidates)."""
    t0 = time.perf_counter()
    both = [g for g, s, e in check.outcomes if s.status == FEASIBLE and e.status == FEASIBLE]
    valid, counts, examples = check_ends(scene, both, thickness)
    findings = [_hover_finding(report) for report in (check.start, check.goal) if report.distance > SUPPORT_GAP]
    if not valid:
        key = next(iter(counts))
        reason = (f"no grasp of {len(both)} feasible at both ends passes the planner's first check at both (" +
                  ", ".join(f"{k} {n}" for k, n in counts.items()) + f"; e.g. {examples[key].detail}): every RRT "
                  "would stop at once")
        findings.insert(0, _end_finding(scene, key, examples[key]))
        return ProbeResult(FAIL, 0, len(both), counts, (), tuple(findings), reason, time.perf_counter() - t0)
    known = {(g.index, name): c for g, s, e in check.outcomes for name, c in (("start", s), ("goal", e))}
    candidates = LazyCandidates(scene, grasps=[outcome[0] for outcome in check.outcomes], known=known)
    candidates.log_candidates = False
    arm = candidates.arm
    probes, rank = [], 0
    while len(probes) < grasps and not (probes and probes[-1].passed):  # one passing grasp decides
        try:
            candidate = candidates.get(rank)
        except IndexError:
            break
        if candidate.grasp.index in valid:  # the planner's RRT stops at once for the others
            probes.append(probe_grasp(scene, candidate, rank, arm, thickness, steps))
        rank += 1
    passed = [p for p in probes if p.passed]
    if not passed:
        seen = set()
        for p in probes:
            if p.kind not in seen:
                seen.add(p.kind)
                findings.append(_motion_finding(scene, p))
    verdict = OK if passed and not findings else WARN
    if passed:
        reason = "" if verdict == OK else findings[0]
    elif not probes:  # cannot happen: a grasp valid at both ends is a candidate
        reason = "no candidate to probe"
    else:
        reason = (f"the direct motion fails for the {len(probes)} best grasps valid at both ends (first: grasp "
                  f"#{probes[0].grasp}, {probes[0].kind} at {probes[0].fraction:.0%}): the planner must find another")
    return ProbeResult(verdict, len(valid), len(both), counts, tuple(probes), tuple(findings), reason,
                       time.perf_counter() - t0)


def _hover_finding(report) -> str:
    return (f"at the {report.name} the object is {report.distance * 1000:.1f} mm above {report.nearest}: the executed "
            f"forces count only supports within {SUPPORT_GAP * 1000:.0f} mm; lower it by {report.distance * 1000:.1f} mm")


def _reach_advice(scene: Scene) -> str:
    low, high = scene.robot.base_range
    return (f"bring it within {scene.robot.tcp_reach:.3f} m of the shoulder ({scene.robot.shoulder_offset[2]:.3f} m up, "
            f"the base sliding along x in [{low:g}, {high:g}] m)")


def _end_finding(scene: Scene, key: str, rejection) -> str:
    where, kind = key.split(": ", 1)
    robot = scene.robot
    if kind in (RejectionKind.PAYLOAD, RejectionKind.GRASP_LIMIT, RejectionKind.FORCE):
        return (f"at the {where} no grasp balances the object ({rejection.detail}; payload {robot.max_hand_force:.1f} N, "
                f"the object weighs {scene.object.weight:.1f} N): let its supports carry it there, or lighten it")
    if kind == RejectionKind.REACH:
        return f"at the {where} the grasps' TCP is out of the planner's reach ({rejection.detail}): {_reach_advice(scene)}"
    return (f"at the {where} the object is not in the planner's crust for any grasp ({rejection.detail}; the crust is "
            "the base's compliance at the TCP): put it on its support")


def _motion_finding(scene: Scene, p: GraspProbe) -> str:
    """One line for a grasp's first failure along the direct motion: what and what to change."""
    robot = scene.robot
    at = f"direct motion, grasp #{p.grasp}, at {p.fraction:.0%}"
    if p.kind in FORCE_KINDS and np.isfinite(p.any_grip_force) and p.any_grip_force > robot.max_hand_force:
        return (f"{at}: whatever the grip, with the supports' best share, the hand must carry {p.any_grip_force:.1f} N (payload "
                f"{robot.max_hand_force:.1f} N, the object weighs {scene.object.weight:.1f} N): too heavy to move this "
                "way; lighten it or keep more of it on a support")
    if p.kind in FORCE_KINDS:
        return (f"{at}: {p.detail}: the pads cannot hold the wrench this motion needs; a grasp nearer the object's "
                "centre of mass, or a motion on which the supports carry more, needs less")
    if p.kind == RejectionKind.REACH:
        return f"{at}: {p.detail}: {_reach_advice(scene)}"
    if p.kind == IK_FAILURE and "collision" in p.detail:
        return (f"{at}: {p.detail}: the gripper would pass through the environment there; give its fingers room "
                "(a grasp from another side, or more clearance around the object's path)")
    if p.kind == IK_FAILURE:
        return (f"{at}: the arm does not reach the grasp ({p.detail}): the wrist, not the TCP's reach, is the limit; "
                "keep the motion nearer the robot's side")
    if p.kind == TORQUE:
        return f"{at}: {p.detail}: the arm cannot hold that force there; a grasp nearer the base, or less force"
    return (f"{at}: {p.detail} (the straight screw motion cuts into or leaves the supports, as a pivot's or "
            "a tumble's does): not evidence against other motions")


def format_probe(probe: ProbeResult) -> list:
    """The probe as lines of :func:`~mjcplan.planning.check.format_check`: the ends, each probed grasp, the
    findings."""
    lines = [f"probe ({probe.time:.1f} s; the planner's dynamic crust, kinetic friction): {probe.ends_valid} of "
             f"{probe.ends_checked} grasps feasible at both ends pass its first check at both"
             + ("" if not probe.end_rejections else
                " (rejected: " + ", ".join(f"{k} {n}" for k, n in probe.end_rejections.items()) + ")")]
    for p in probe.grasps:
        head = f"  direct motion, grasp #{p.grasp} (candidate {p.rank + 1}): "
        travel = f"base x {p.base_travel[0]:.2f}..{p.base_travel[1]:.2f} m"
        if p.passed:
            lines.append(head + f"passes (hand force up to {p.peak_hand_force:.1f} N, {travel})")
        else:
            lines.append(head + f"{p.kind} at {p.fraction:.0%}: {p.detail} ({travel})")
    lines += [f"finding: {finding}" for finding in probe.findings]
    return lines
