"""Where the pads touch the object (mjcplan.contact.pad_patch): a pad on a cylinder touches along a line, so
its tilt limit about the cylinder's axis is the shear couple μ F w alone; on a box face the whole pad, the
model unchanged; a pad tilted to a face or a cylinder seats on it."""

import mujoco
import numpy as np
import pytest
from conftest import SCENES, TEST_SCENES
from scipy.spatial.transform import Rotation

import mjcplan
from mjcplan.contact.contacts import ContactSet
from mjcplan.contact.grasp_wrench import GraspWrenchModel
from mjcplan.contact.pad_patch import _box_rays, patch_of, surface_gaps
from mjcplan.contact.statics import GRASP_LIMIT, solve_hand_force
from mjcplan.scene import GRAVITY

# world <- TCP with the TCP's x along the world's y, the pivot's hinge (as tests/contact/test_grasp_wrench.py).
TILT_X = np.column_stack([[0, 1, 0], [0, 0, 1], [1, 0, 0]]).astype(float)


@pytest.fixture(scope="module")
def pipe():
    return mjcplan.load_scene(SCENES / "pipe_roll.xml")  # a cylinder of radius 30 mm along the object's x


def _pose(matrix, position=(0.0, 0.0, 0.0)):
    w, x, y, z = np.roll(Rotation.from_matrix(matrix).as_quat(), 1)
    return np.array([*position, w, x, y, z])


# TCP in the object frame: x along the pipe's axis, closing across it (y), approach from above (z down).
ACROSS = np.column_stack([[1, 0, 0], [0, 1, 0], [0, 0, 1]]).astype(float) @ np.diag([1.0, -1.0, -1.0])


def _pivot_tilt(torque, grasp):
    """The hand must twist by ``torque`` about its x (see tests/contact/test_grasp_wrench.py's _pivot)."""
    mass = 2 * torque / GRAVITY
    contacts = ContactSet.from_points([[0, -0.2, 0], [0, 0.2, 0]], [[0, 0, 1], [0, 0, 1]])
    return solve_hand_force(mass, np.array([0.5, 0, 0]), contacts, np.zeros(3), 1e6, mu=0.0, grasp=grasp,
                            tcp_rotation=TILT_X)


def test_pad_on_a_cylinder_touches_along_a_line(pipe):
    grasp = GraspWrenchModel.from_scene(pipe, 0.06, 0.03, grasp_in_object=_pose(ACROSS))
    a = grasp.pad_half_size[0]
    for pad in grasp.patch:  # the line z = 0 across the whole pad, its ends each twice
        np.testing.assert_allclose(np.array(pad), [[a, 0], [a, 0], [-a, 0], [-a, 0]], atol=2e-4)
    capacity = grasp.pad_friction * grasp.grip_force * grasp.width  # μ F w: the shear couple alone
    held = _pivot_tilt(0.99 * capacity, grasp)
    assert held.feasible and held.hand_torque[1] == pytest.approx(-0.99 * capacity, rel=1e-6)
    dropped = _pivot_tilt(1.01 * capacity, grasp)
    assert not dropped.feasible and dropped.reason == GRASP_LIMIT
    whole = GraspWrenchModel.from_scene(pipe, 0.06, 0.03)  # as the model had it: 2bF more, 1.53 times
    assert _pivot_tilt(1.5 * capacity, whole).feasible


@pytest.mark.parametrize("offset", [0.0, 3e-4, 5e-4, -7e-4])
def test_the_line_lies_where_the_cylinder_touches(pipe, offset):
    """The TCP moved ``offset`` along the object's z: the line at TCP z = +offset (the approach is −z), to
    0.05 mm, although the grid's rows are 0.95 mm apart."""
    grasp = GraspWrenchModel.from_scene(pipe, 0.06, 0.03, grasp_in_object=_pose(ACROSS, (0, 0, offset)))
    np.testing.assert_allclose(np.array(grasp.patch)[:, :, 1], offset, atol=5e-5)


def test_pad_tilted_to_a_cylinder_seats_along_its_axis(pipe):
    """The pad turned 0.01 rad about its z (the pipe's axis 0.15 mm off the pad's plane over the pad): the
    grip turns the pipe to lie on it, still the line; the pipe turned 30 deg in the pad's plane: a line at 30 deg."""
    tilted = Rotation.from_rotvec([0, 0, 0.01]).as_matrix() @ ACROSS
    grasp = GraspWrenchModel.from_scene(pipe, 0.06, 0.03, grasp_in_object=_pose(tilted))
    ends = np.array(grasp.patch[0])[[0, 2]]
    assert np.ptp(ends[:, 1]) < 2e-4 and np.ptp(ends[:, 0]) > 0.029
    turned = ACROSS @ Rotation.from_rotvec([0, np.radians(30), 0]).as_matrix()
    patch = np.array(GraspWrenchModel.from_scene(pipe, 0.06, 0.03, grasp_in_object=_pose(turned)).patch[0])
    line = (patch[2] - patch[0]) / np.linalg.norm(patch[2] - patch[0])
    axis = (turned.T @ [1.0, 0.0, 0.0])[[0, 2]]  # the pipe's axis in the pad's (x, z), 30 deg from x
    assert abs(line[0] * axis[1] - line[1] * axis[0]) < np.sin(np.radians(1)) and abs(axis[0]) < 0.9


def test_pad_on_a_box_face_is_the_whole_pad(scenes):
    """tatami_flip's mat (30 mm thick), pinched across its thickness 15 mm in from its end, and again tilted
    1e-3 rad (the face seats): the model is the one without the pose, the very object (flat faces plan
    exactly as before)."""
    scene = scenes["tatami_flip"]
    end = scene.object.mesh.bounds[1][0]
    pinch = np.column_stack([[0, -1, 0], [0, 0, 1], [-1, 0, 0]]).astype(float)
    for matrix in (pinch, Rotation.from_rotvec([0, 1e-3, 0]).as_matrix() @ pinch):
        grasp = GraspWrenchModel.from_scene(scene, 0.03, 0.015, grasp_in_object=_pose(matrix, (end - 0.015, 0, 0)))
        assert grasp.patch is None and grasp is GraspWrenchModel.from_scene(scene, 0.03, 0.015)


def test_patch_of_a_broken_surface_is_the_touching_rectangle():
    """A step under the pad (half of it 1 mm deeper, the material's edge): the rectangle over the near half."""
    xs, zs = np.linspace(-0.0145, 0.0145, 30), np.linspace(-0.009, 0.009, 19)
    cells = np.array([(x, z) for x in xs for z in zs])
    gaps = np.where(cells[:, 0] < 0, 0.0, 1e-3)
    patch = np.array(patch_of(cells, gaps, (-0.015, 0.015), (-0.0095, 0.0095), (0.001, 0.001)))
    np.testing.assert_allclose([patch[:, 0].min(), patch[:, 0].max()], [-0.015, 0.0], atol=1e-9)
    np.testing.assert_allclose([patch[:, 1].min(), patch[:, 1].max()], [-0.0095, 0.0095])


def test_surface_gaps_on_the_cylinder(pipe):
    points = np.array([[0.0, 0.05, 0.0], [0.0, 0.05, 0.01], [0.7, 0.05, 0.0]])
    gaps = surface_gaps(pipe, points, np.array([0.0, -1.0, 0.0]))
    np.testing.assert_allclose(gaps[:2], [0.02, 0.05 - np.sqrt(0.03**2 - 0.01**2)], atol=1e-12)
    assert gaps[2] == np.inf  # past the pipe's end



def test_box_rays_are_mujocos():
    """The vectorised slab test gives MuJoCo's distances (hits from outside and from inside, and misses)."""
    rng = np.random.default_rng(0)
    mat, size = Rotation.random(random_state=1).as_matrix(), np.array([0.1, 0.05, 0.02])
    pos = np.array([0.01, -0.02, 0.03])
    points, direction = rng.uniform(-0.2, 0.2, (400, 3)), Rotation.random(random_state=2).apply([1.0, 0, 0])
    ours = _box_rays(pos, mat, size, points, direction)
    box = mujoco.mjtGeom.mjGEOM_BOX
    theirs = np.array([mujoco.mju_rayGeom(pos, mat.ravel(), size, p, direction, box) for p in points])
    assert np.isfinite(ours).sum() > 20
    np.testing.assert_allclose(ours, np.where(theirs >= 0, theirs, np.inf), rtol=1e-9, atol=1e-12)


def test_patch_of_a_point_and_the_planner_measures_it(pipe):
    """A sphere's pole: the pad seats on the lowest facet of the gaps' hull (3 cells), within two cells: a
    point. The planner's force check builds the model for its grasp, so a pad on the pipe is the line there too."""
    xs, zs = np.linspace(-0.0145, 0.0145, 30), np.linspace(-0.009, 0.009, 19)
    cells = np.array([(x, z) for x in xs for z in zs])
    gaps = 5.0 * ((cells[:, 0] - xs[3]) ** 2 + (cells[:, 1] - zs[4]) ** 2)  # a sphere of radius 0.1 m
    point = np.array(patch_of(cells, gaps, (-0.015, 0.015), (-0.0095, 0.0095), (0.001, 0.001)))
    assert np.ptp(point, axis=0).max() == 0 and np.abs(point[0] - (xs[3], zs[4])).max() <= 1e-3
    from mjcplan.planning.constraints import ForceConstraint

    force = ForceConstraint(pipe, grasp_in_object=_pose(ACROSS), grasp_width=0.06, grasp_depth=0.03)
    assert force.grasp.patch == GraspWrenchModel.from_scene(pipe, 0.06, 0.03, grasp_in_object=_pose(ACROSS)).patch
    assert np.ptp(np.array(force.grasp.patch)[:, :, 1]) < 1e-9


# Two of the robot's pads (mjcf/mobile_xarm7.xml's class "pad": 30 x 4 x 19 mm, friction 0.6, condim 3, solref
# 0.004 1, solimp 0.95 0.99 0.001) squeezing a free 60 mm cylinder at 30 N each, gravity off.
SQUEEZE = """<mujoco><option timestep="0.001" gravity="0 0 0"/>
<default><geom friction="0.6 0.005 0.0001" condim="3" solref="0.004 1" solimp="0.95 0.99 0.001"/></default>
<worldbody>
<body pos="0 0.03 0"><joint name="l" type="slide" axis="0 1 0" damping="5"/>
<geom type="box" size="0.015 0.002 0.0095" pos="0 0.002 0" priority="1" mass="0.05"/></body>
<body pos="0 -0.03 0"><joint name="r" type="slide" axis="0 1 0" damping="5"/>
<geom type="box" size="0.015 0.002 0.0095" pos="0 -0.002 0" priority="1" mass="0.05"/></body>
<body name="pipe"><freejoint/><geom type="cylinder" size="0.03 0.5" zaxis="1 0 0" mass="4.21"/></body>
</worldbody>
<actuator><motor joint="l" gear="-1"/><motor joint="r" gear="1"/></actuator></mujoco>"""


def test_mujoco_turns_the_cylinder_at_the_line_models_limit(pipe):
    """Physics agrees with the line: a torque about the cylinder's axis held 1 s creeps it a few degrees
    (MuJoCo's soft friction) at 0.97 of the model's μ F w = 1.08 N m and spins it at 1.03 (measured: 32 deg
    at 1.05 N m, 434 deg at 1.1); the face model claimed F (2b + μ w) = 1.65 N m."""
    grasp = GraspWrenchModel.from_scene(pipe, 0.06, 0.03, grasp_in_object=_pose(ACROSS))
    capacity = grasp.pad_friction * grasp.grip_force * grasp.width
    model = mujoco.MjModel.from_xml_string(SQUEEZE)
    turned = []
    for share in (0.97, 1.03):
        data = mujoco.MjData(model)
        data.ctrl[:] = grasp.grip_force
        mujoco.mj_step(model, data, 500)
        data.xfrc_applied[model.body("pipe").id, 3] = share * capacity
        angle = 0.0
        for _ in range(1000):  # the turn about the axis, integrated (a spin wraps a quaternion's angle)
            mujoco.mj_step(model, data)
            angle += data.qvel[-3] * model.opt.timestep  # the free joint's angular velocity about x
        turned.append(np.degrees(angle))
    assert turned[0] < 45 and turned[1] > 90, turned


def test_surface_gaps_on_a_mesh_hit_its_faces_and_miss_past_it():
    """A mesh geom's rays (trimesh's, where MuJoCo's ray test is for primitives): a hit at its face's
    distance, and rays that meet no triangle give inf (trimesh returns a flat empty array of hits then)."""
    wedge = mjcplan.load_scene(TEST_SCENES / "wedge_slide.xml")
    toward = np.array([0.0, 1.0, 0.0])  # from the robot's side into the vertical near face at y = -0.15
    gaps = surface_gaps(wedge, np.array([[0.0, -0.2, 0.1], [0.1, -0.25, 0.05]]), toward)
    np.testing.assert_allclose(gaps, [0.05, 0.10], atol=1e-9)
    assert np.all(surface_gaps(wedge, np.array([[0.5, -0.2, 0.1], [0.0, -0.2, 0.5]]), toward) == np.inf)
    assert np.all(surface_gaps(wedge, np.array([[0.5, -0.2, 0.1]]), -toward) == np.inf)  # pointing away: nothing
