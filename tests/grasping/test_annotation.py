"""Grasp annotation on the real scenes: the antipodal pairs the gripper fits, through the tatami's 3 cm
thickness and the cabinet's panels, the same for a seed."""

import numpy as np
import pytest

from mjcplan.grasping.annotation import annotate_grasps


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
