"""A grasp checked at an object pose: the gripper in the table is collided, a TCP 3 m away unreachable."""

import numpy as np

from mjcplan.grasping.grasps import COLLIDED, UNREACHABLE, Grasp
from mjcplan.grasping.feasibility import check_grasp
from mjcplan.poses import make_pose


def test_grasp_under_the_table_is_collided(scenes):
    scene = scenes["tatami_flip"]
    # TCP inside the work table's top (x > -0.12), approaching upwards, under the tatami.
    frame = np.column_stack([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]])
    from scipy.spatial.transform import Rotation

    tcp_world = make_pose([-0.06, 1.1, 0.74], Rotation.from_matrix(frame))
    from mjcplan.poses import compose, inverse

    grasp = Grasp(compose(inverse(scene.start_pose), tcp_world), 0.03, 0.015, -1)
    check = check_grasp(scene, grasp, scene.start_pose)
    assert check.status == COLLIDED and "table_top" in check.detail


def test_grasp_3m_away_is_unreachable(scenes):
    scene = scenes["tatami_flip"]
    from scipy.spatial.transform import Rotation

    from mjcplan.poses import compose, inverse

    tcp_world = make_pose([0.0, 3.0, 0.8], Rotation.identity())
    grasp = Grasp(compose(inverse(scene.start_pose), tcp_world), 0.03, 0.015, -1)
    assert check_grasp(scene, grasp, scene.start_pose).status == UNREACHABLE
