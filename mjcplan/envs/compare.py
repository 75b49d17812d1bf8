"""The paper's comparison (Sec. VI.C, the torque plot): the same robot motion replayed with the supporting
body and without it. With the support the object is held as the user asked (the friction grip by default);
without it the motion is the same and the object is welded to the hand (docs/design.md §9: the weld is the
rigid-attachment idealisation, so only the torques differ). :func:`compare_supports` runs both replays and
its :class:`SupportComparison` gives the verdict ``mjcplan run`` prints.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Callable

from mjcplan.envs.measurements import ReplayReport
from mjcplan.envs.replaying import replay as physics_replay
from mjcplan.outcomes import times_limit


@dataclass(frozen=True)
class SupportComparison:
    """The replay with everything (``supported``) and, unless nothing was removed, without ``removed``."""

    supported: ReplayReport
    unsupported: ReplayReport | None
    removed: str | None

    @property
    def ok(self) -> bool:
        """What the run is judged by: the supported replay's verdict."""
        return self.supported.ok

    @property
    def reports(self) -> tuple[ReplayReport, ...]:
        return (self.supported,) if self.unsupported is None else (self.supported, self.unsupported)

    @property
    def verdict(self) -> str:
        """``PASS: ...`` or ``FAIL: ...``: the supported verdict, and the torques without the support."""
        head = f"{'PASS' if self.ok else 'FAIL'}: "
        supported = self.supported
        if self.unsupported is None:
            return head + f"({supported.grasp_model} grasp) {supported.verdict}; no comparison (--remove none)"
        # "not r <= 1": a NaN peak (physics that blew up) counts as over, never as within the limits
        unsupported = self.unsupported
        over = [f"joint{j + 1} {times_limit(r)}" for j, r in enumerate(unsupported.peak_torque_ratio) if not r <= 1.0]
        torques = "over the torque limits: " + ", ".join(over) if over else "torques within limits"
        return head + (f"with the {self.removed} ({supported.grasp_model} grasp) {supported.verdict}; without it (same "
                       f"motion, weld grasp) {torques}; its own verdict {_headline(unsupported)}")

    def to_dict(self) -> dict:
        return {"verdict": self.verdict, "removed": self.removed, "replays": [r.to_dict() for r in self.reports]}


def _headline(report: ReplayReport) -> str:
    """``OK`` or ``FAIL`` with what failed, in a few words (the torques are said before it)."""
    if report.ok:
        return "OK"
    words = {"torque": "torques", "grasp": "took hold off the planned grasp", "slip": "slipped in the hand",
             "payload": f"hand {report.peak_hand_force:.1f} N over the payload's {report.payload_force:.1f} N",
             "hold": f"{report.goal_position_error * 100:.1f} cm / {math.degrees(report.goal_rotation_error):.0f} deg off the goal",
             "rest": "not at rest at the goal after release"}
    return "FAIL: " + ", ".join(words[c] for c in report.failures)


def compare_supports(scene, plan, removed: str | None = "table", *, grasp: str = "friction", grip_force: float | None = None,
                     torque_limits: str = "reported", logs=(None, None), metadata: dict | None = None,
                     replay: Callable[..., ReplayReport] = physics_replay, jobs: int = 1) -> SupportComparison:
    """Replay ``plan`` with everything, then (``removed`` not None) without the body ``removed`` with the
    weld grasp; ``logs``: the two MCAP paths (or None). ``replay``: the replay function to call, with
    :func:`~mjcplan.envs.replaying.replay`'s keywords (the CLI passes one that shows a progress bar).
    ``jobs`` 2 (where the system can fork: Linux) runs the replay without the support in a second process
    meanwhile, through :func:`~mjcplan.envs.replaying.replay` itself: the same reports, in the time of one."""
    common = {"torque_limits": torque_limits, "metadata": metadata}
    unsupported = None
    if removed is not None and jobs >= 2 and sys.platform.startswith("linux"):
        background = _forked(lambda: physics_replay(scene, plan, remove=(removed,), log_path=logs[1], grasp="weld", **common))
        try:
            supported = replay(scene, plan, remove=(), log_path=logs[0], grasp=grasp, grip_force=grip_force, **common)
        except BaseException:
            background.stop()
            raise
        return SupportComparison(supported, background.result(), removed)
    supported = replay(scene, plan, remove=(), log_path=logs[0], grasp=grasp, grip_force=grip_force, **common)
    if removed is not None:
        unsupported = replay(scene, plan, remove=(removed,), log_path=logs[1], grasp="weld", **common)
    return SupportComparison(supported, unsupported, removed)


class _forked:
    """``fn()`` run in a forked process (it inherits everything, so nothing is pickled on the way in);
    :meth:`result` waits for its value (or raises its exception), :meth:`stop` ends it (SIGTERM: a replay
    removes its partial log, as on any interruption)."""

    def __init__(self, fn):
        import multiprocessing

        context = multiprocessing.get_context("fork")
        for stream in (sys.stdout, sys.stderr):  # else the child's exit writes the parent's pending output again
            stream.flush()
        self._receive, send = context.Pipe(duplex=False)

        def run():
            try:
                outcome = (True, fn())
            except BaseException as error:  # noqa: BLE001 - handed to the parent, which raises it
                outcome = (False, error)
            send.send(outcome)

        self._process = context.Process(target=run, daemon=True)
        self._process.start()
        send.close()

    def result(self):
        try:
            ok, value = self._receive.recv()
        except EOFError:  # it died without a word (killed)
            raise RuntimeError("the background replay ended without a report") from None
        finally:
            self._process.join()
        if not ok:
            raise value
        return value

    def stop(self) -> None:
        if self._process.is_alive():
            self._process.terminate()
        self._process.join()
