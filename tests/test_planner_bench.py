"""The planner benchmark (benchmarks/planner_table.py, `mjcplan bench planners`): a one-trial-per-configuration
run writes complete rows, the table and OMPL benchmark logs that OMPL's own reader (readBenchmarkLog of
ompl_benchmark_statistics.py, where OMPL is installed) turns into its database; a rerun runs nothing again;
the table calls a run reduced and says who is ahead; a bad configuration is one line."""

import json
import sqlite3
import sys

import pytest
from conftest import ROOT, assert_one_line_error, run_cli

sys.path.insert(0, str(ROOT))

from benchmarks import ompl_log, planner_table  # noqa: E402

FIELDS = {"task", "thickness", "config", "seed", "time_limit", "friction", "smoothing", "success", "solved", "status",
          "time", "time_search", "time_smoothing", "iterations", "nodes", "path_poses", "path_length", "rejections",
          "reason"}


def test_a_small_run_writes_rows_table_and_logs_and_resumes(tmp_path):
    args = ["--planners", "rrt-direct", "rrt", "--tasks", "cabinet_upright", "--thicknesses", "0.015", "--seeds", "1",
            "--time-limit", "10", "--out", str(tmp_path)]
    assert planner_table.main(args) == 0
    rows = [json.loads(line) for line in (tmp_path / "planners.jsonl").read_text().splitlines()]
    assert [r["config"] for r in rows] == ["rrt-direct", "rrt"]
    for row in rows:
        assert set(row) == FIELDS
        assert row["success"] and row["solved"] and row["time"] > 0 and row["path_poses"] > 1
    # The cabinet's direct screw holds: ours tries it first and it is the path, without a tree.
    assert rows[1]["iterations"] == 0 and rows[1]["nodes"] == 2 and rows[0]["iterations"] > 0
    table = (tmp_path / "planners.md").read_text()
    assert "(REDUCED RUN)" in table and "| cabinet_upright | kinetic | rrt |" in table
    log = tmp_path / "planners" / "cabinet_upright_0.015_kinetic.log"
    text = log.read_text()
    assert text.startswith("OMPL version ") and text.endswith(".\n")
    assert "\nmjcplan_RRTConnect_nodirect\n" in text and "\nmjcplan_RRTConnect\n" in text
    before = (tmp_path / "planners.jsonl").read_text()
    assert planner_table.main(args) == 0  # every trial is there: none runs again
    assert (tmp_path / "planners.jsonl").read_text() == before
    tools = pytest.importorskip("ompl.tools")
    database = tmp_path / "planners.db"
    tools.readBenchmarkLog(str(database), [str(log)], False)  # OMPL's own reader (ompl_benchmark_statistics.py's)
    with sqlite3.connect(database) as db:
        assert db.execute("SELECT name, timelimit, runcount FROM experiments").fetchall() == [("cabinet_upright_0.015_kinetic", 10.0, 1)]
        runs = db.execute("SELECT plannerConfigs.name, runs.solved, runs.time, runs.status FROM runs JOIN plannerConfigs "
                          "ON runs.plannerid = plannerConfigs.id ORDER BY plannerConfigs.name").fetchall()
    assert [(name, solved, status) for name, solved, _, status in runs] == [("mjcplan_RRTConnect", 1, 6),
                                                                          ("mjcplan_RRTConnect_nodirect", 1, 6)]
    assert runs[1][2] == pytest.approx(rows[0]["time_search"])  # by name: rrt-direct is the second


def test_trials_side_by_side_give_the_rows_of_one_process(tmp_path):
    """``--jobs 2``: the same trials, each row as one process writes it but its times; the table says so."""
    common = ["--planners", "rrt", "rrt-direct", "--tasks", "cabinet_upright", "--thicknesses", "0.015", "--seeds", "2",
              "--time-limit", "10"]
    rows = {}
    for jobs in (1, 2):
        out = tmp_path / str(jobs)
        assert planner_table.main([*common, "--jobs", str(jobs), "--out", str(out)]) == 0
        found = [json.loads(line) for line in (out / "planners.jsonl").read_text().splitlines()]
        rows[jobs] = {planner_table._key(r): {k: v for k, v in r.items() if not k.startswith("time")} for r in found}
    assert len(rows[2]) == 4 and rows[2] == rows[1]
    assert "4 trials, 2 processes side by side" in (tmp_path / "2" / "planners.md").read_text()


def test_the_log_writer_follows_the_reader(tmp_path):
    runs = [{"time REAL": 0.5, "solved BOOLEAN": True, "status ENUM": 6}, {"time REAL": 10.0, "solved BOOLEAN": False}]
    path = tmp_path / "x.log"
    ompl_log.write_log(path, "toy", {"geometric_RRTConnect": ({"range": 0.03}, runs)}, version="2.0.1", host="h",
                       started="2026-01-01 00:00:00", setup="", cpu="cpu", seed=0, time_limit=10, total_time=10.5,
                       properties={"task TEXT": "toy"})
    lines = path.read_text().splitlines()
    assert lines[:3] == ["OMPL version 2.0.1", "Experiment toy", "1 experiment properties"]
    i = lines.index("geometric_RRTConnect")
    assert lines[i + 1:i + 9] == ["1 common properties", "range = 0.03", "3 properties for each run", "solved BOOLEAN",
                                  "status ENUM", "time REAL", "2 runs", "1; 6; 0.5; "]
    assert lines[i + 9:] == ["0; ; 10.0; ", "."]  # a missing value is empty, as OMPL writes it
    with pytest.raises(ValueError, match="without spaces"):
        ompl_log.write_log(path, "two words", {"p": ({}, runs)}, version="1", host="h", started="s", setup="", cpu="",
                           seed=0, time_limit=1, total_time=1)


def test_the_table_names_the_best_ompl_configuration_and_says_who_is_ahead():
    def row(config, seed, success, time):
        return {"task": "tatami_flip", "thickness": "0.005", "config": config, "seed": seed, "friction": "kinetic",
                "success": success, "solved": success, "time": time, "time_search": time / 2, "time_smoothing": time / 2,
                "rejections": {} if success else {"kinetic friction": 7}}

    rows = [row("rrt", 0, True, 0.3), row("rrt", 1, True, 0.5), row("ompl:KPIECE1+project", 0, True, 0.2),
            row("ompl:KPIECE1+project", 1, False, 10.0), row("ompl:PRM+project", 0, True, 0.9), row("ompl:PRM+project", 1, True, 1.1)]
    selection = {"planners": ["rrt", "ompl:KPIECE1+project", "ompl:PRM+project"], "tasks": ["tatami_flip"],
                 "thicknesses": ["0.005"], "frictions": ["kinetic"], "time_limit": 10.0, "smoothing": "ours",
                 "command": "--seeds 2"}
    text = planner_table.table(rows, selection, "test machine", 12.0, reduced=False)
    assert "| tatami_flip | kinetic | rrt | 0.40 / 100% (2/2) |" in text
    assert "| tatami_flip | kinetic | ompl:KPIECE1+project | 0.20 / 50% (1/2) |" in text
    assert "best OMPL ompl:PRM+project 1.00 / 100% (2/2); rrt 0.40 / 100% (2/2) ahead" in text  # success first, then time
    assert "ompl:KPIECE1+project, kinetic (1 failed: found no path): kinetic friction x7" in text
    assert "REDUCED" not in text


def test_a_bad_configuration_is_one_line(tmp_path):
    assert_one_line_error(run_cli("bench", "planners", "--planners", "ompl:Dijkstra", "--out", str(tmp_path)))
    assert not (tmp_path / "planners.jsonl").exists()
