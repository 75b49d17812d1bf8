"""Table I's trials on other executors give the same rows as local processes (times aside): a dask
LocalCluster, a dask Client given to ``run``, a scheduler address, Ray where it is installed; a worker
needs only the package; bad executor choices are one line."""

import importlib.util
import json
import pickle
import subprocess
import sys
from dataclasses import asdict

import pytest

from conftest import ROOT

sys.path.insert(0, str(ROOT))

from benchmarks import thickness_table  # noqa: E402

TIMES = {"time", "wall_time"}
QUICK = ["--quick", "--jobs", "2"]
ONE = thickness_table.TrialSpec("cabinet_upright", "0.015", "project", 1, 2000, 20, 10.0)  # the quickest task


def _rows(folder) -> dict:
    rows = [json.loads(line) for line in (folder / "thickness_quick.jsonl").read_text().splitlines()]
    return {(r["task"], r["thickness"], r["sampler"], r["seed"]): r for r in rows}


def _same(rows, reference):
    assert rows.keys() == reference.keys()
    for key, row in rows.items():
        assert set(row) == set(reference[key])
        assert {k: v for k, v in row.items() if k not in TIMES} == {k: v for k, v in reference[key].items() if k not in TIMES}, key


@pytest.fixture(scope="module")
def local_rows(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    assert thickness_table.main(["--quick", "--jobs", "1", "--out", str(out)]) == 0
    return _rows(out)


def test_dask_local_cluster_gives_the_local_rows(local_rows, tmp_path):
    pytest.importorskip("distributed")
    assert thickness_table.main(QUICK + ["--executor", "dask", "--out", str(tmp_path)]) == 0
    rows = _rows(tmp_path)
    assert len(rows) == 4 and all(r["success"] for r in rows.values())
    _same(rows, local_rows)


def test_a_dask_client_or_address_plugs_into_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    reference = thickness_table.run_trial(ONE)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        by_client = thickness_table.run([ONE], tmp_path / "client.jsonl", executor=client, progress=False)
        by_address = thickness_table.run([ONE], tmp_path / "address.jsonl", executor=f"dask://{cluster.scheduler_address}",
                                         progress=False)
        assert client.status == "running"  # a client given to run stays the caller's
    for rows in (by_client, by_address):
        _same({ONE.key: rows[0]}, {ONE.key: reference})


def test_ray_gives_the_local_rows(local_rows, tmp_path):
    ray = pytest.importorskip("ray")
    try:
        assert thickness_table.main(QUICK + ["--executor", "ray", "--out", str(tmp_path)]) == 0
        assert not ray.is_initialized()  # shut down by the benchmark
    finally:
        if ray.is_initialized():
            ray.shutdown()
    _same(_rows(tmp_path), local_rows)


def test_a_worker_needs_only_the_package(tmp_path):
    """What a dask scheduler and worker receive (the trial function and a spec's fields, pickled as
    distributed does: plain pickle first) runs in a Python that cannot import this checkout's benchmarks/:
    isolated mode, an empty working folder."""
    pytest.importorskip("cloudpickle")
    payload = pickle.dumps((thickness_table.ByValue(thickness_table.trial_row), asdict(ONE)))
    code = ("import importlib.util, json, pickle, sys\n"
            "assert importlib.util.find_spec('benchmarks') is None\n"
            "trial, fields = pickle.loads(sys.stdin.buffer.read())\n"
            "print(json.dumps(trial(fields)))\n")
    worker = subprocess.run([sys.executable, "-I", "-c", code], input=payload, capture_output=True, cwd=tmp_path, timeout=300)
    assert worker.returncode == 0, worker.stderr.decode()[-2000:]
    _same({ONE.key: json.loads(worker.stdout)}, {ONE.key: thickness_table.run_trial(ONE)})


def test_bad_executor_choices_are_one_line(tmp_path, capsys, monkeypatch):
    assert thickness_table.main(["--quick", "--executor", "spark", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "mjcplan: error: unknown executor 'spark': use one of local, dask, dask://ADDRESS, ray, ray://ADDRESS"]
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name in ("ray", "distributed") else real(name, *a))
    for engine in ("dask", "ray://head:10001"):
        assert thickness_table.main(["--quick", "--executor", engine, "--out", str(tmp_path)]) == 2
        extra = engine.split(":")[0]
        assert capsys.readouterr().err.splitlines() == [
            f"mjcplan: error: --executor {extra} needs {'dask.distributed' if extra == 'dask' else 'Ray'}: pip install mjcplan[{extra}]"]
    assert not (tmp_path / "thickness_quick.jsonl").exists()


def test_bench_cli_reports_an_unknown_executor_in_one_line():
    result = subprocess.run([sys.executable, "-m", "mjcplan", "bench", "thickness", "--quick", "--executor", "dask:/x"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines() == [
        "mjcplan: error: unknown executor 'dask:/x': use one of local, dask, dask://ADDRESS, ray, ray://ADDRESS"]


def test_an_executor_lost_is_told_from_a_trial_that_failed():
    from concurrent.futures import CancelledError
    from concurrent.futures.process import BrokenProcessPool

    lost = (CancelledError("scheduler-connection-lost"), BrokenProcessPool("terminated abruptly"),
            ConnectionResetError(104, "reset"), TimeoutError("no answer"))
    assert all(thickness_table.executor_lost(err) for err in lost)
    failed = (ValueError("a bug in a trial"), KeyError("x"), FileNotFoundError(2, "gone"), ZeroDivisionError())
    assert not any(thickness_table.executor_lost(err) for err in failed)
    if importlib.util.find_spec("distributed"):
        from distributed.comm.core import CommClosedError
        from distributed.scheduler import KilledWorker

        assert thickness_table.executor_lost(CommClosedError("in <TCP>: closed"))
        assert not thickness_table.executor_lost(KilledWorker("trial_row-1", "tcp://w", []))
