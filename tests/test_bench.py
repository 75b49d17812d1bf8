"""The thickness benchmark's quick mode: rows complete, table and figure written, resume works."""

import json
import sys


from conftest import ROOT

sys.path.insert(0, str(ROOT))

from benchmarks import thickness_table  # noqa: E402

FIELDS = {"task", "thickness", "sampler", "seed", "max_iterations", "smoothing_iterations", "max_time", "run_end_to_end", "end_to_end", "success",
          "time", "wall_time", "iterations", "nodes", "path_length", "path_steps", "thickness_min", "thickness_max",
          "thickness_mean", "reason", "end_to_end_verdict", "end_to_end_time"}


def test_quick_run_rows_table_and_figure(tmp_path, capsys):
    assert thickness_table.main(["--quick", "--jobs", "1", "--out", str(tmp_path)]) == 0
    rows = [json.loads(line) for line in (tmp_path / "thickness_quick.jsonl").read_text().splitlines()]
    assert len(rows) == 4  # 2 tasks x 2 thicknesses x project x 1 trial
    for row in rows:
        assert set(row) == FIELDS
        assert row["success"] is True and row["time"] > 0 and row["path_steps"] > 1
        assert row["thickness_min"] - 1e-12 <= row["thickness_mean"] <= row["thickness_max"] + 1e-12
    table = (tmp_path / "thickness_quick.md").read_text()
    assert "| tatami_flip | paper |" in table and "| tatami_flip | project |" in table
    assert (tmp_path / "thickness_quick.png").read_bytes()[:4] == b"\x89PNG"
    # A rerun finds every trial done and runs none again.
    before = (tmp_path / "thickness_quick.jsonl").read_text()
    assert thickness_table.main(["--quick", "--jobs", "1", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "thickness_quick.jsonl").read_text() == before


def test_trial_is_a_pure_function_of_its_spec():
    spec = thickness_table.TrialSpec("tatami_unload", "0.03", "project", 3, 2000, 20, 10.0, run_end_to_end=False)
    a, b = thickness_table.run_trial(spec), thickness_table.run_trial(spec)
    for key in FIELDS - {"time", "wall_time"}:
        assert a[key] == b[key], key
    assert a["end_to_end"] is None and a["end_to_end_verdict"] is None  # not asked for


def test_end_to_end_runs_the_whole_pipeline_after_a_successful_rrt():
    """The row's end_to_end is the replay verdict of mjcplan.plan (its default kinetic friction) + replay
    (friction grasp) for the trial's thickness, sampler and seed."""
    spec = thickness_table.TrialSpec("tatami_unload", "0.03", "project", 3, 2000, 20, 60.0, run_end_to_end=True)
    row = thickness_table.run_trial(spec)
    assert row["success"] is True
    assert isinstance(row["end_to_end"], bool) and row["end_to_end_time"] > 0
    assert row["end_to_end_verdict"].startswith("OK" if row["end_to_end"] else "FAIL")


def test_table_counts_end_to_end_over_all_trials():
    rows = [{"task": "tatami_flip", "thickness": "0.015", "sampler": "uniform", "seed": s, "success": ok, "time": 1.0,
             "reason": "" if ok else "no path", "thickness_min": 0.015, "thickness_max": 0.015, "thickness_mean": 0.015,
             "end_to_end": e2e, "end_to_end_verdict": None if e2e is None else ("OK" if e2e else "FAIL: slip")}
            for s, (ok, e2e) in enumerate([(True, True), (True, False), (False, None), (True, True)])]
    text = thickness_table.table(rows, "test machine", None)
    assert "| tatami_flip | uniform | 50% (2/4; 3 tried) |" in text
    assert "tatami_flip, uniform (1): FAIL: slip" in text
