"""The annotation's gripper-object test: the vectorised box-box test against FCL near contact, and an object
with a geom that is not a box (FCL for that one)."""

import numpy as np

from conftest import ROOT
from mjcplan.poses import rotation
from mjcplan.robot.kinematics import ArmModel


def test_the_vectorised_box_test_answers_as_fcl_near_contact():
    """The annotation's gripper-object test (:func:`mjcplan.grasping.overlap.boxes_overlap`) against FCL's box-box
    collide, on pairs placed near contact (a third of them with parallel axes, where the edge axes are
    degenerate): the same answer for every pair."""
    import fcl
    from scipy.spatial.transform import Rotation

    from mjcplan.grasping.overlap import boxes_overlap

    rng = np.random.default_rng(7)
    n = 3000
    a, b = rng.uniform(0.005, 0.05, (n, 3)), rng.uniform(0.005, 0.3, (n, 3))
    RA, RB = Rotation.random(n, random_state=1).as_matrix(), Rotation.random(n, random_state=2).as_matrix()
    RB[: n // 3] = RA[: n // 3]
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    cb = direction * rng.uniform(0.0, 1.0, (n, 1)) * (np.linalg.norm(a, axis=1) + np.linalg.norm(b, axis=1))[:, None]
    got = boxes_overlap(np.zeros((n, 3)), RA, a, cb, RB, b)
    request = fcl.CollisionRequest()
    expected = [fcl.collide(fcl.CollisionObject(fcl.Box(*(2 * a[k])), fcl.Transform(RA[k], np.zeros(3))),
                            fcl.CollisionObject(fcl.Box(*(2 * b[k])), fcl.Transform(RB[k], cb[k])), request,
                            fcl.CollisionResult()) > 0 for k in range(n)]
    assert 0.3 < np.mean(expected) < 0.8  # near contact: both answers are common
    np.testing.assert_array_equal(got, expected)


def test_the_gripper_object_test_with_a_geom_that_is_not_a_box(tmp_path):
    """An object of a box and a cylinder: the box by the vectorised test, the cylinder by FCL; every answer
    the one of FCL asked for each gripper box against each of the object's geoms (poses near the object,
    half of them cutting it)."""
    import fcl
    from scipy.spatial.transform import Rotation

    import mjcplan
    from mjcplan.contact.crust import FclCrustModel
    from mjcplan.grasping.overlap import GripperObjectTest
    from mjcplan.grasping.annotation import gripper_boxes

    mjcf = ROOT / "mjcf"
    robot = "0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042"
    path = tmp_path / "mixed.xml"
    path.write_text(f"""<mujoco model="mixed">
      <include file="{mjcf}/mobile_xarm7.xml"/>
      <include file="{mjcf}/common/environment.xml"/>
      <worldbody>
        <frame pos="0 0.77 0"><include file="{mjcf}/common/work_table.xml"/></frame>
        <body name="object" pos="0 0.7 0.9"><freejoint/>
          <geom type="box" size="0.15 0.1 0.02" mass="1"/>
          <geom type="cylinder" size="0.03 0.08" pos="0.1 0 0.1" mass="0.5"/>
        </body>
      </worldbody>
      <keyframe>
        <key name="start" qpos="{robot} 0 0.7 0.9 1 0 0 0"/>
        <key name="goal" qpos="{robot} 0.1 0.7 0.9 1 0 0 0"/>
      </keyframe>
    </mujoco>""")
    scene = mjcplan.load_scene(path)
    boxes = gripper_boxes(ArmModel(scene))
    test = GripperObjectTest(scene, boxes)
    assert len(test.part_half) == 1 and len(test.parts) == 1
    rng = np.random.default_rng(3)
    rots = Rotation.random(400, random_state=4).as_matrix()
    tcps = np.concatenate([rng.uniform([-0.25, -0.2, -0.1], [0.25, 0.2, 0.25], (400, 3)),
                           Rotation.from_matrix(rots).as_quat()[:, [3, 0, 1, 2]]], axis=1)
    parts = [fcl.CollisionObject(*FclCrustModel._fcl_geometry(scene.model, int(g), world=False)) for g in scene.object.geom_ids]
    request = fcl.CollisionRequest()
    expected = []
    for tcp, rot in zip(tcps, rots):
        cut = False
        for size, pose in boxes:
            local = rotation(pose).as_matrix()
            gripper = fcl.CollisionObject(fcl.Box(*(2 * size)), fcl.Transform(rot @ local, rot @ pose[:3] + tcp[:3]))
            cut |= any(fcl.collide(gripper, part, request, fcl.CollisionResult()) > 0 for part in parts)
        expected.append(cut)
    assert 0.2 < np.mean(expected) < 0.8
    np.testing.assert_array_equal(test.cuts(tcps, rots), expected)
