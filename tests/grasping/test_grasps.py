"""The grasping stage's records: a grasp's TCP in the world for an object pose, its closing and approach
axes (the TCP's y and z), and the filter's deadline."""

import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mjcplan.grasping.grasps import GraspFilteringTimeout, Grasp, check_deadline
from mjcplan.poses import compose, make_pose, rotation


def test_the_tcp_pose_is_the_object_pose_composed_with_the_grasp():
    """The object 90 deg about z at (1, 2, 3), the TCP 10 cm along the object's x: in the world it is 10 cm
    along y from the object, turned with it."""
    grasp = Grasp(make_pose([0.1, 0.0, 0.0], Rotation.identity()), 0.03, 0.01, 0)
    pose = make_pose([1.0, 2.0, 3.0], Rotation.from_euler("z", 90, degrees=True))
    tcp = grasp.tcp_pose(pose)
    np.testing.assert_allclose(tcp[:3], [1.0, 2.1, 3.0], atol=1e-12)
    np.testing.assert_allclose(rotation(tcp).as_matrix(), Rotation.from_euler("z", 90, degrees=True).as_matrix(), atol=1e-12)


def test_the_tcp_position_is_the_tcp_poses_without_building_it():
    rng = np.random.default_rng(4)
    for _ in range(20):
        grasp = Grasp(make_pose(rng.normal(size=3), Rotation.random(random_state=rng)), 0.02, 0.01, 1)
        pose = make_pose(rng.normal(size=3), Rotation.random(random_state=rng))
        np.testing.assert_allclose(grasp.tcp_position(pose), compose(pose, grasp.tcp_in_object)[:3], atol=1e-12)
        np.testing.assert_allclose(grasp.tcp_position(pose), grasp.tcp_pose(pose)[:3], atol=1e-12)


def test_the_closing_axis_is_the_tcps_y_and_the_approach_its_z():
    """The TCP turned 90 deg about the object's x: its y (the fingers' closing) is the object's z, its z
    (the approach) the object's −y."""
    grasp = Grasp(make_pose([0.2, 0.0, 0.0], Rotation.from_euler("x", 90, degrees=True)), 0.03, 0.01, 0)
    np.testing.assert_allclose(grasp.closing_axis, [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(grasp.approach, [0.0, -1.0, 0.0], atol=1e-12)
    tilted = Grasp(make_pose([0, 0, 0], Rotation.from_rotvec([0.3, -0.5, 0.8])), 0.03, 0.01, 0)
    frame = Rotation.from_rotvec([0.3, -0.5, 0.8]).as_matrix()
    np.testing.assert_allclose(np.column_stack([tilted.closing_axis, tilted.approach]), frame[:, 1:], atol=1e-12)


def test_the_deadline_stops_the_filter_once_past_and_names_the_stage():
    check_deadline(None, "annotation")  # no deadline: never
    check_deadline(time.perf_counter() + 60.0, "annotation")
    with pytest.raises(GraspFilteringTimeout, match="time limit reached during grasp annotation: raise max_time"):
        check_deadline(time.perf_counter() - 1e-3, "annotation")
