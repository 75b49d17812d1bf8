"""Grasp candidates (paper Sec. IV.B, Fig. 5b): the annotated grasps (:mod:`~mjcplan.grasping.annotation`)
that the robot can reach without collision at both the start and the goal pose
(:mod:`~mjcplan.grasping.feasibility`), best first, checked lazily: the cheap tests and the score's lower
bound for all, IK at start and goal only for the grasps the planner reaches.

**Score** (lower first). Start and goal usually rest on the environment, so their least hand force is
zero for every grasp and does not rank them. Two terms rank them instead:

- *lever*: the least hand force (force QP, as a fraction of the payload) at three probe poses, 10 %,
  50 % and 90 % of the way along the screw motion from start to goal, each lowered onto the environment
  until it rests in the crust, with kinetic friction at the contacts that slide towards the next probe
  1 % further on (a grasp off the line of a sliding object's friction must twist it: the planner's edge
  checks reject it, so it goes to the back); a probe whose TCP is out of reach costs 10. A grasp next to the pivot of the first move needs a huge force
  there (a flip held at its hinge) and goes to the back; a probe beyond the payload costs 10;
- *posture*: the largest joint-torque ratio max_j |g(q) + Jᵀ F|_j / τ_max,j at the start and goal IK
  solutions with F = min(payload, half the weight) upward: how hard the arm works holding such a load.
"""

from __future__ import annotations

import heapq
import logging

import numpy as np

from mjcplan.grasping.annotation import annotate_grasps
from mjcplan.grasping.feasibility import ik_check, precheck_grasps, reach_possible
from mjcplan.grasping.grasps import FEASIBLE, Grasp, GraspCandidate, GraspReport, PoseCheck, check_deadline
from mjcplan.grasping.probes import least_hand_force, probe_motions
from mjcplan.robot.kinematics import ArmModel
from mjcplan.scene import Scene, require_scene

logger = logging.getLogger(__name__)


class LazyCandidates:
    """The candidates of :func:`filter_grasps`, in its order (best first), each checked only as far as
    it must be: what the planner's loop walks, which rarely goes past the first few.

    A grasp's score is ``posture + lever (+ 10 without a balance at start or goal)``, with ``posture >=
    0`` and ``lever = max over the probes of min(force / payload, 10) + 10 per probe out of reach``. Every
    grasp first gets the probes' reach terms, a lower bound of its score. Then, best bound first, a grasp
    gets its next stage: the cheap tests at start and goal (:func:`precheck_grasp`, which may reject it),
    the force at the probe that most often set a lever (the bound becomes that term plus the reach terms),
    IK at the start (the bound adds the start's posture), the other probes' forces (the largest term so
    far), IK at the goal (the whole posture), then the hand forces at start and goal (its score). Every
    bound is a sum of lower bounds of the score's terms, so the stages' order changes what is computed
    before a candidate is known, never the candidates. ``self[k]`` is handed out once no grasp's
    bound can beat it (ties broken by grasp index, as the full sort): the order is exactly the full
    filter's, a grasp whose bound is already high (a probe beyond the payload or out of reach) never
    costs an IK solve, and one whose posture already puts it behind never costs the start's and goal's
    force QPs. Work done is kept, so a second plan of the scene repeats none. Past ``deadline``,
    :class:`GraspFilteringTimeout`; a later call may pass a later deadline and go on."""

    def __init__(self, scene: Scene, grasps: list | None = None, deadline: float | None = None, grip_margin: float = 1.0,
                 known: dict | None = None):
        """``known``: (grasp index, "start" | "goal") -> the :class:`PoseCheck` of :func:`ik_check` there, when
        already computed (:func:`mjcplan.planning.check.check_scene`'s): used instead of solving it again."""
        self.scene = scene
        self.grip_margin = grip_margin  # the forces with the grip at this share of its force (docs/design.md §12)
        self.known = known or {}
        self.grasp_set = None
        self.arm = ArmModel(scene)
        if grasps is None:
            self.grasp_set = annotate_grasps(scene, deadline=deadline, arm=self.arm)
            grasps = self.grasp_set.grasps
        self.grasps = list(grasps)
        self.probes = probe_motions(scene)
        self.rejected: list = []  # (Grasp, "start"|"goal", PoseCheck), in the order they were found
        self.checked: list = []  # GraspCandidate, best first: self[k] for k < len(self.checked)
        self._bounds: list = []  # heap of (bound, index, next stage (-1 or in _plan), grasp, ((probe, term), ...), reach terms)
        self._reach: list = []  # per grasp ranked, its reach terms
        self._prechecks: dict = {}  # grasp index -> the cheap tests' rejection (where, check) or None
        self._probe_wins = [0] * len(self.probes)  # per probe: how many grasps' lever it set (see _next_probe)
        # A grasp's stages after the cheap tests: the probe most likely to set its lever, IK at the start,
        # the other probes, IK at the goal, the score. IK at the start before the other probes: on the
        # tasks the first probe asked is nearly always the largest term, and a solve that succeeds costs
        # about one force QP; the posture it adds then often puts the grasp behind without two more QPs.
        self._plan = ("probe", "start") + ("probe",) * (len(self.probes) - 1) + ("goal", "score")
        self._final: dict = {}  # grasp index -> (start PoseCheck, start posture) then (start, goal PoseCheck, posture)
        self._scored: list = []  # heap of (score, index, candidate) checked, not yet handed out
        self._ranked = 0  # grasps with their reach terms
        self._prechecked = 0  # grasps through the cheap tests (the progress log counts them)
        self._passed_start: set = set()  # grasps rejected at the goal's cheap tests that passed the start's
        self.log_candidates = True  # an INFO line per candidate handed out (the planner's loop); filter_grasps: one line

    def rank(self, deadline: float | None = None) -> None:
        """The probes' reach for every grasp not yet ranked (resumes where a deadline stopped it)."""
        scene = self.scene
        while self._ranked < len(self.grasps):
            grasp = self.grasps[self._ranked]
            check_deadline(deadline, f"filtering ({self._ranked} of {len(self.grasps)} grasps ranked)")
            self._ranked += 1
            reach = sum(10.0 for probe, _ in self.probes if not reach_possible(scene, grasp.tcp_position(probe)))
            self._reach.append(reach)
            heapq.heappush(self._bounds, (reach, grasp.index, -1, grasp, (), reach))

    def _refine(self) -> None:
        """The next stage of the grasp with the lowest bound: the cheap tests at start and goal, then the
        stages of :attr:`_plan` (a probe's force, IK at start or goal, the score)."""
        bound, index, stage, grasp, terms, reach = heapq.heappop(self._bounds)
        if stage < 0:
            self._prechecked += 1
            logger.debug("grasp filtering %d/%d (#%d)", self._prechecked, len(self.grasps), grasp.index,
                         extra={"mjcplan_stage": True})
            rejection = self._precheck(grasp, reach)
            if rejection is None:
                heapq.heappush(self._bounds, (bound, index, 0, grasp, terms, reach))
                return
            self.rejected.append((grasp, *rejection))
            if rejection[0] == "goal":
                self._passed_start.add(grasp.index)
            return
        step = self._plan[stage]
        if step == "probe":
            # Until some grasp has all its terms, the first to get one gets them all: which probe sets the
            # levers is known after one grasp rather than after every grasp's first term.
            for _ in range(1 if any(self._probe_wins) else len(self.probes) - len(terms)):
                k = self._next_probe(terms)
                probe, ahead = self.probes[k]
                terms = terms + ((k, min(least_hand_force(self.scene, grasp, probe, ahead, self.grip_margin) / self.scene.robot.max_hand_force, 10.0)),)
            lever = max(term for _, term in terms)
            if len(terms) == len(self.probes):  # the probe that set this grasp's lever is asked first from now on
                self._probe_wins[max(terms, key=lambda t: t[1])[0]] += 1
            heapq.heappush(self._bounds, (self._posture_so_far(index) + (lever + reach), index, self._after(stage, terms),
                                          grasp, terms, reach))
            return
        bound = self._check(step, max(term for _, term in terms) + reach, grasp)
        if step != "score" and bound is not None:
            heapq.heappush(self._bounds, (bound, index, self._after(stage, terms), grasp, terms, reach))

    def _after(self, stage: int, terms: tuple) -> int:
        """The stage after ``stage`` in :attr:`_plan`, past probe stages once every probe has its term."""
        stage += 1
        while self._plan[stage] == "probe" and len(terms) == len(self.probes):
            stage += 1
        return stage

    def _posture_so_far(self, index: int) -> float:
        """The posture term known for grasp ``index``: 0 before IK at the start, then the start's, then
        the larger of start's and goal's."""
        known = self._final.get(index)
        return 0.0 if known is None else known[-1]

    def _precheck(self, grasp: Grasp, reach: float):
        """(where, PoseCheck) of the cheap tests' rejection of ``grasp`` at start, else goal, or None. The
        first asked for a reach term checks every grasp of that term at once (:func:`precheck_grasps`):
        a grasp's bound before its cheap tests is its reach term, so all of a term come up before a
        candidate whose score is above it (the zero term, always)."""
        if grasp.index not in self._prechecks:
            scene = self.scene
            batch = [g for g, r in zip(self.grasps, self._reach) if r == reach and g.index not in self._prechecks]
            starts = precheck_grasps(scene, batch, scene.start_pose, self.arm)
            passed = [g for g, check in zip(batch, starts) if check is None]
            goals = dict(zip((g.index for g in passed), precheck_grasps(scene, passed, scene.goal_pose, self.arm)))
            for g, start in zip(batch, starts):
                self._prechecks[g.index] = ("start", start) if start is not None else (
                    ("goal", goals[g.index]) if goals[g.index] is not None else None)
        return self._prechecks[grasp.index]

    def _next_probe(self, terms: tuple) -> int:
        """The probe a grasp with ``terms`` ((probe, term), ...) is asked next: of those it has not been
        asked, the one that most often set a grasp's lever so far (then the first). The bound is the
        largest term in any order, so the order only decides how soon a grasp's bound passes the best
        score: on the upright cabinet the last probe sets every lever, and asking it first saves a third of
        the force QPs before the first candidate."""
        asked = {k for k, _ in terms}
        return max((k for k in range(len(self.probes)) if k not in asked), key=lambda k: (self._probe_wins[k], -k))

    def _posture(self, check: PoseCheck) -> float:
        """The posture term at one IK solution: the largest torque ratio holding the design load."""
        scene = self.scene
        design = np.array([0.0, 0.0, min(scene.robot.max_hand_force, scene.object.weight / 2)])
        return np.max(np.abs(self.arm.joint_torques(check.q, design)) / scene.robot.torque_limits)

    def _check(self, step: str, lever: float, grasp: Grasp) -> float | None:
        """The stages of :attr:`_plan` past the probes, each a lower bound of the score (the full filter's
        sum, in its order of terms): ``"start"``, IK at the start (``lever`` + its posture); ``"goal"``, IK
        at the goal (``lever`` + the posture); ``"score"``, the hand forces at start and goal, and the
        candidate is scored. Returns the new bound, or None (rejected, or scored)."""
        scene = self.scene
        if step != "score":
            check = self.known.get((grasp.index, step)) or ik_check(scene, grasp, scene.start_pose if step == "start"
                                                                   else scene.goal_pose, self.arm)
            if check.status != FEASIBLE:
                self.rejected.append((grasp, step, check))
                self._final.pop(grasp.index, None)
                return None
            if step == "start":
                self._final[grasp.index] = (check, self._posture(check))
                return self._final[grasp.index][1] + lever
            start, posture_start = self._final[grasp.index]
            posture = max(posture_start, self._posture(check))  # max over (start, goal): the first on a tie
            self._final[grasp.index] = (start, check, posture)
            return posture + lever
        start, goal, posture = self._final.pop(grasp.index)
        f_start = least_hand_force(scene, grasp, scene.start_pose, grip_margin=self.grip_margin)
        f_goal = least_hand_force(scene, grasp, scene.goal_pose, grip_margin=self.grip_margin)
        score = posture + lever + (10.0 if not np.isfinite(max(f_start, f_goal)) else 0.0)
        heapq.heappush(self._scored, (score, grasp.index, GraspCandidate(grasp, start, goal, f_start, f_goal, score)))
        return None

    def __getitem__(self, k):
        """The k-th best candidate (``IndexError`` past the last), or a list for a slice ``[:n]``;
        ``get`` passes a deadline."""
        if isinstance(k, slice):
            stop = k.stop if k.stop is not None and k.stop >= 0 and (k.start or 0) >= 0 else None
            return list(self)[k] if stop is None else [c for i, c in zip(range(stop), self)][k]
        return self.get(k)

    def __len__(self) -> int:
        """How many candidates there are: checks every grasp (the full filter's work, kept)."""
        while not self.exhausted(len(self.checked)):
            pass
        return len(self.checked)

    def __iter__(self):
        k = 0
        while True:
            try:
                yield self.get(k)
            except IndexError:
                return
            k += 1

    @property
    def remaining_bound(self) -> int:
        """How many candidates there can be at most (the checked ones and those not yet ruled out)."""
        return len(self.checked) + len(self._scored) + len(self._bounds) + len(self.grasps) - self._ranked

    def get(self, k: int, deadline: float | None = None) -> GraspCandidate:
        self.rank(deadline)
        while len(self.checked) <= k:
            best = self._scored[0][:2] if self._scored else None
            if self._bounds and (best is None or self._bounds[0][:2] < best):
                check_deadline(deadline, f"filtering ({len(self.checked) + len(self._scored)} candidates, "
                                f"{len(self._bounds)} grasps still to check)")
                self._refine()
            elif best is not None:
                self.checked.append(heapq.heappop(self._scored)[2])
                if self.log_candidates:
                    logger.info("%s: candidate %d is grasp #%d, feasible at start and goal (%d of %d grasps checked)",
                                self.scene.name, len(self.checked), self.checked[-1].grasp.index,
                                self._prechecked, len(self.grasps))
            else:
                raise IndexError(k)
        return self.checked[k]

    def exhausted(self, k: int) -> bool:
        """Whether there is no k-th candidate (checking as far as needed to know)."""
        try:
            self.get(k)
        except IndexError:
            return True
        return False


def filter_grasps(scene: Scene, grasps: list | None = None, progress=None, deadline: float | None = None) -> GraspReport:
    """Check every grasp at start and goal; return the candidates (best first) and the rejections (in
    grasp order). Past ``deadline`` (``time.perf_counter()`` seconds), :class:`GraspFilteringTimeout`."""
    lazy = LazyCandidates(scene, grasps, deadline)
    lazy.log_candidates = False
    candidates = []
    while True:
        try:
            candidates.append(lazy.get(len(candidates), deadline))
        except IndexError:
            break
        if progress:
            progress(len(candidates))
    rejected = []
    for grasp, where, check in sorted(lazy.rejected, key=lambda r: r[0].index):
        check_deadline(deadline, "filtering (the rejections' breakdown)")
        if grasp.index in lazy._passed_start:  # the full check does IK at the start before any test at the goal
            start = ik_check(scene, grasp, scene.start_pose, lazy.arm)
            if start.status != FEASIBLE:
                where, check = "start", start
        rejected.append((grasp, where, check))
    logger.info("%s: %d of %d grasps feasible at start and goal", scene.name, len(candidates), len(lazy.grasps))
    return GraspReport(candidates, rejected, lazy.grasp_set.infeasible_width if lazy.grasp_set else 0)


def candidate_grasps(scene: Scene) -> list:
    """Grasps feasible at both start and goal, best first (the list the planner walks)."""
    return filter_grasps(require_scene(scene, "candidate_grasps()")).candidates
