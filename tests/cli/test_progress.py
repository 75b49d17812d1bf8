"""Progress bars and the library's log on the terminal: a bar only on a terminal and never under -q, the
planning bar naming the stage from the library's records, the log's levels for -q, -v and -vv, one handler
however often it is configured."""

import io
import logging
import sys

import pytest

from mjcplan.cli import progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture
def restore_logging():
    """configure_logging edits the package's logger and the -q flag (a main(["...", "-q"]) run in this process
    before leaves it set): start without -q, and put both back after."""
    logger = logging.getLogger("mjcplan")
    handlers, level, quiet = list(logger.handlers), logger.level, progress._QUIET
    progress._QUIET = False
    yield logger
    logger.handlers[:] = handlers
    logger.setLevel(level)
    progress._QUIET = quiet


def test_a_bar_is_shown_only_on_a_terminal_and_never_under_q(monkeypatch, restore_logging):
    monkeypatch.setattr(sys, "stderr", io.StringIO())  # a pipe or a file: no bar
    assert progress.progress_bar(10, "grasps", enabled=True).disable
    monkeypatch.setattr(sys, "stderr", Terminal())
    bar = progress.progress_bar(10, "grasps", enabled=True)
    assert not bar.disable
    bar.close()
    assert progress.progress_bar(10, "grasps", enabled=False).disable  # --json
    progress.configure_logging(0, quiet=True)
    assert progress.progress_bar(10, "grasps", enabled=True).disable


@pytest.mark.parametrize("verbose, quiet, level", [
    (0, False, logging.WARNING), (1, False, logging.INFO), (2, False, logging.DEBUG), (5, False, logging.DEBUG),
    (2, True, logging.ERROR),
], ids=["default", "-v", "-vv", "-vvvvv", "-q"])
def test_the_log_level_follows_v_and_q_with_one_handler(restore_logging, verbose, quiet, level):
    logger = restore_logging
    progress.configure_logging(0, False)
    progress.configure_logging(verbose, quiet)
    lines = [h for h in logger.handlers if isinstance(h, progress._LogLines)]
    assert len(lines) == 1 and lines[0].level == level
    assert logger.level == logging.DEBUG  # the planning bar follows the debug-level stage records


def test_a_log_line_names_its_logger_and_its_level_from_warnings_on():
    formatter = progress._Format()

    def line(level, message):
        return formatter.format(logging.LogRecord("mjcplan.scene", level, __file__, 1, message, (), None))

    assert line(logging.INFO, "loaded") == "mjcplan.scene: loaded"
    assert line(logging.WARNING, "goal ignored") == "mjcplan.scene: warning: goal ignored"


def test_the_planning_bar_names_the_stage_and_leaves_no_handler(monkeypatch, restore_logging):
    logger = restore_logging
    progress.configure_logging(0, quiet=False)  # as main() does: the logger passes the stage records on
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    off = progress.PlanningProgress(100.0, enabled=True)  # not a terminal: no bar, nothing listens
    assert off.bar is None and off not in logger.handlers
    off.show(stage="grasp 1/3")  # a no-op
    off.close()
    monkeypatch.setattr(sys, "stderr", Terminal())
    bar = progress.PlanningProgress(100.0, enabled=True)
    assert bar in logger.handlers
    logger.debug("grasp 2/7: object motion (3.2 s of 100 s)", extra={"mjcplan_stage": True})
    assert bar.bar.desc == "grasp 2/7: object motion"
    logger.debug("an ordinary record")  # not a stage: the bar keeps its text
    bar.rrt(120, 45)
    assert bar.bar.desc == "grasp 2/7: object motion" and bar.bar.postfix == "iteration 120, 45 nodes"
    bar.close()
    assert bar not in logger.handlers
