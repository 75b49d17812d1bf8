"""Grasp annotation on the real scenes: the antipodal pairs the gripper fits, through the tatami's 3 cm
thickness and the cabinet's panels, the same for a seed."""

import numpy as np
import pytest

from mjcplan.grasping.annotation import CACHE_ARRAYS, _cache_problem, annotate_grasps, cache_dir


@pytest.mark.parametrize("name", ["tatami_flip", "tatami_unload"])
def test_tatami_grasps_hold_a_3cm_edge(scenes, name):
    scene = scenes[name]
    grasp_set = annotate_grasps(scene)
    assert len(grasp_set.grasps) > 50
    assert grasp_set.infeasible_width > 0  # the 82 cm and 164 cm spans were seen and refused
    for grasp in grasp_set.grasps:
        assert grasp.width == pytest.approx(0.03, abs=1e-3)
        assert abs(grasp.closing_axis @ [0, 0, 1]) > 0.99  # closing through the thickness
        assert 0.008 <= grasp.depth <= 0.06


@pytest.mark.parametrize("name", ["cabinet_lower_table", "cabinet_upright"])
def test_cabinet_grasps_hold_a_panel_edge(scenes, name):
    grasp_set = annotate_grasps(scenes[name])
    assert len(grasp_set.grasps) > 20
    for grasp in grasp_set.grasps:
        assert grasp.width == pytest.approx(0.018, abs=1e-3)


def test_annotation_is_deterministic_for_a_seed(scenes):
    a = annotate_grasps(scenes["cabinet_upright"], seed=3, use_cache=False)
    b = annotate_grasps(scenes["cabinet_upright"], seed=3, use_cache=False)
    assert len(a.grasps) == len(b.grasps)
    np.testing.assert_array_equal([g.tcp_in_object for g in a.grasps], [g.tcp_in_object for g in b.grasps])


def test_a_cache_entry_reads_back_the_same_grasps_and_a_bad_one_is_rebuilt(scenes, tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("MJCPLAN_CACHE", str(tmp_path))
    scene = scenes["cabinet_upright"]
    fresh = annotate_grasps(scene, seed=5)
    (entry,) = tmp_path.glob("grasps-*.npz")
    again = annotate_grasps(scene, seed=5)  # from the entry
    np.testing.assert_array_equal([g.tcp_in_object for g in again.grasps], [g.tcp_in_object for g in fresh.grasps])
    assert [g.width for g in again.grasps] == [g.width for g in fresh.grasps] and not caplog.records
    entry.write_bytes(entry.read_bytes()[:200])
    rebuilt = annotate_grasps(scene, seed=5)
    assert len(rebuilt.grasps) == len(fresh.grasps) and "discarded (BadZipFile" in caplog.text
    assert _cache_problem(_arrays(entry), 1, scene.robot.gripper_max_opening) is None  # whole again


def _arrays(path):
    with np.load(path) as data:
        return {k: data[k] for k in CACHE_ARRAYS}


@pytest.mark.parametrize("edit, problem", [
    (lambda a: a.update(poses=a["poses"][:, :6]), "shapes"),
    (lambda a: a.update(widths=a["widths"][:-1]), "shapes"),
    (lambda a: a.update(depths=np.full_like(a["depths"], np.nan)), "NaN"),
    (lambda a: a.update(poses=a["poses"] * 2), "unit norm"),
    (lambda a: a.update(widths=a["widths"] + 1.0), "out of range"),
    (lambda a: a.update(infeasible_width=np.array([1, 2])), "shapes"),
    (lambda a: a.update(poses=a["poses"].astype(str)), "not numbers"),
])
def test_a_malformed_cache_entry_is_named(scenes, tmp_path, monkeypatch, edit, problem):
    monkeypatch.setenv("MJCPLAN_CACHE", str(tmp_path))
    scene = scenes["cabinet_upright"]
    annotate_grasps(scene, seed=6)
    arrays = _arrays(next(tmp_path.glob("grasps-*.npz")))
    edit(arrays)
    assert problem in _cache_problem(arrays, 1, scene.robot.gripper_max_opening)
    assert "version 2" in _cache_problem(_arrays(next(tmp_path.glob("grasps-*.npz"))), 2, 0.084)


def test_the_cache_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setenv("MJCPLAN_CACHE", "")
    assert cache_dir() == tmp_path / ".cache" / "mjcplan"  # empty: the default, never the working folder
    monkeypatch.setenv("MJCPLAN_CACHE", "~/c")
    assert cache_dir() == tmp_path / "c"
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MJCPLAN_CACHE", "rel")
    assert cache_dir() == tmp_path / "rel"
    (tmp_path / "file").write_text("")
    monkeypatch.setenv("MJCPLAN_CACHE", str(tmp_path / "file" / "below"))
    assert cache_dir() is None
