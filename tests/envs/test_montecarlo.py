"""Monte Carlo verification: the Wilson interval, a trial the same bit for bit, rows resumed, a fragile
plan reported with the clause that fails."""

import json

import numpy as np
import pytest

from mjcplan.envs.montecarlo import TRIAL_CLAUSES, run_trial, verify, wilson_interval
from mjcplan.envs.uncertainty import Uncertainty
from mjcplan.errors import MjcplanError, ParameterError


def test_wilson_interval_matches_the_formula_s_known_values():
    low, high = wilson_interval(45, 50)
    assert low == pytest.approx(0.7864, abs=1e-4) and high == pytest.approx(0.9565, abs=1e-4)
    assert wilson_interval(50, 50)[1] == pytest.approx(1.0) and wilson_interval(50, 50)[0] == pytest.approx(0.9287, abs=1e-4)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(0, 0) == (0.0, 1.0)


def _same(a, b):
    return {k: v for k, v in a.items() if k != "wall_time"} == {k: v for k, v in b.items() if k != "wall_time"}


def test_the_same_seed_gives_the_same_trial_bit_for_bit(supported_plan):
    scene, plan = supported_plan
    a = run_trial(scene, plan, Uncertainty(), 7, 3)
    b = run_trial(scene, plan, Uncertainty(), 7, 3)
    assert _same(a, b)
    assert a["perturbation"] != run_trial(scene, plan, Uncertainty(), 7, 4)["perturbation"]
    assert set(a["failures"]) <= set(TRIAL_CLAUSES)


def test_verify_writes_one_row_per_trial_and_resumes(supported_plan, tmp_path):
    scene, plan = supported_plan
    jsonl = tmp_path / "trials.jsonl"
    seen = []
    first = verify(scene, plan, trials=2, seed=1, jsonl=jsonl, progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (2, 2) and len(jsonl.read_text().splitlines()) == 2
    more = verify(scene, plan, trials=3, seed=1, jsonl=jsonl, jobs=2)
    assert [r["trial"] for r in more.rows] == [0, 1, 2] and len(jsonl.read_text().splitlines()) == 3
    assert all(_same(a, b) for a, b in zip(first.rows, more.rows))
    assert more.to_dict()["trials"] == 3 and 0 <= more.interval[0] <= more.success_rate <= more.interval[1] <= 1
    with pytest.raises(MjcplanError, match="another verification"):
        verify(scene, plan, trials=3, seed=2, jsonl=jsonl)
    row = json.loads(jsonl.read_text().splitlines()[0])
    assert row["config"]["seed"] == 1 and "perturbation" in row and "measured" in row
    # Trials replayed by other code (another MuJoCo, or mjcplan changed since) are not resumed either.
    lines = jsonl.read_text().splitlines()
    older = [json.loads(line) for line in lines]
    for old in older:
        old["config"]["code"]["mjcplan"] = "0" * 16
    jsonl.write_text("".join(json.dumps(old) + "\n" for old in older))
    with pytest.raises(MjcplanError, match="mjcplan's code"):
        verify(scene, plan, trials=3, seed=1, jsonl=jsonl)


def test_a_fragile_plan_is_reported_with_its_clause(supported_plan):
    scene, plan = supported_plan
    result = verify(scene, plan, Uncertainty(), trials=2, seed=0, grip_force=3.0)
    assert result.successes == 0
    assert set(result.clause_counts()) & {"slip", "payload", "rest"}
    assert all(r["measured"]["in_hand_slip_mm"] > 5 or r["failures"] for r in result.rows)


@pytest.mark.parametrize("kwargs, match", [({"trials": 0}, "trials"), ({"trials": 2.5}, "trials"), ({"jobs": 0}, "jobs"),
                                           ({"seed": -1}, "seed"), ({"uncertainty": {"mass": (1, 2)}}, "Uncertainty"),
                                           ({"grip_force": -1.0}, "grip_force")])
def test_bad_arguments_are_one_line_errors(supported_plan, kwargs, match):
    scene, plan = supported_plan
    with pytest.raises(ParameterError, match=match):
        verify(scene, plan, **kwargs)
    assert np.isfinite(plan.object_path).all()


def test_a_torn_last_row_is_cut_before_rows_are_appended(supported_plan, tmp_path):
    scene, plan = supported_plan
    jsonl = tmp_path / "trials.jsonl"
    verify(scene, plan, trials=1, seed=1, jsonl=jsonl)
    whole = jsonl.read_bytes()
    jsonl.write_bytes(whole + whole[: len(whole) // 2])  # killed while writing trial 1's row
    result = verify(scene, plan, trials=2, seed=1, jsonl=jsonl)
    lines = jsonl.read_text().splitlines()
    assert len(lines) == 2 and [json.loads(line)["trial"] for line in lines] == [0, 1]
    assert [r["trial"] for r in result.rows] == [0, 1]
