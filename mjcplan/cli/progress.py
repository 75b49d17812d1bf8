"""Progress bars and the library's log on the terminal: bars only on a terminal and never under
``-q`` or ``--json``; the planning bar runs over the time budget and names the stage."""

from __future__ import annotations

import logging
import sys
import time

logger = logging.getLogger("mjcplan")


_QUIET = False  # -q: no progress bars


def progress_bar(total, desc, enabled, **options):
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=desc, file=sys.stderr, disable=not (enabled and not _QUIET and sys.stderr.isatty()),
                leave=False, **options)


class _LogLines(logging.Handler):
    """The library's log on stderr, written around any progress bar (tqdm.write) so neither breaks the other."""

    def emit(self, record):
        try:
            text = self.format(record)
            try:
                from tqdm import tqdm

                tqdm.write(text, file=sys.stderr)
            except ImportError:
                print(text, file=sys.stderr)
        except Exception:  # a log line must never end the run
            self.handleError(record)


class _Format(logging.Formatter):
    def format(self, record):
        level = "" if record.levelno < logging.WARNING else f"{record.levelname.lower()}: "
        return f"{record.name}: {level}{record.getMessage()}"


def configure_logging(verbose: int, quiet: bool) -> None:
    """-q: errors only; default: warnings; -v: info (grasp loop, stages); -vv: debug (every grasp checked)."""
    global _QUIET
    _QUIET = quiet
    level = logging.ERROR if quiet else {0: logging.WARNING, 1: logging.INFO}.get(verbose, logging.DEBUG)
    for handler in [h for h in logger.handlers if isinstance(h, _LogLines)]:
        logger.removeHandler(handler)
    handler = _LogLines(level)
    handler.setFormatter(_Format())
    logger.addHandler(handler)
    logger.setLevel(logging.DEBUG)  # the planning bar follows the debug-level stage records too


class PlanningProgress(logging.Handler):
    """The planning bar: the time budget used (s of --max-time), the stage in its text (grasp filtering k/n,
    grasp i/n object motion or robot motion, from the library's records marked ``mjcplan_stage``) and the
    RRT's iterations and nodes."""

    def __init__(self, budget: float, enabled: bool):
        super().__init__(logging.DEBUG)
        self.start = time.perf_counter()
        self.bar = progress_bar(budget, "planning", enabled, bar_format="{desc}: {bar} {n:.1f}/{total:.0f} s{postfix}")
        if self.bar is not None and not self.bar.disable:
            logger.addHandler(self)
        else:
            self.bar = None

    def emit(self, record):
        if getattr(record, "mjcplan_stage", False):
            self.show(stage=record.getMessage().rsplit(" (", 1)[0])  # the bar shows the time itself

    def rrt(self, iteration, nodes):
        self.show(postfix=f"iteration {iteration}, {nodes} nodes")

    def show(self, stage=None, postfix=None):
        if self.bar is None:
            return
        if stage is not None:
            self.bar.set_description_str(stage, refresh=False)
            self.bar.set_postfix_str("", refresh=False)
        if postfix is not None:
            self.bar.set_postfix_str(postfix, refresh=False)
        self.bar.n = min(time.perf_counter() - self.start, self.bar.total)
        self.bar.refresh()

    def close(self):
        logger.removeHandler(self)
        if self.bar is not None:
            self.bar.close()
        super().close()

