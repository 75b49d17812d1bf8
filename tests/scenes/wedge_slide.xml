<!-- A mesh object: a 3 kg triangular prism (its vertical face towards the robot), slid 25 cm along -x on the
  table by a plate standing on the top of its near face. The tests use it for the mesh paths of the pads'
  patch (rays that miss a mesh) and of `mjcplan check`.

  Measured (mjcplan run tests/scenes/wedge_slide.xml --seed 0..2): it plans (one grasp, 16 ms of RRT), and
  the plan asks the pads for 0.68 N m about the TCP's x and 1.01 N m about its approach (81 % and 86 % of the
  rectangle's bounds). In the replay at MuJoCo's default impratio of 1 the pads crept 0.1 deg per path step:
  4.1 deg in the hand, the hand at 46.5 N, FAIL; with the replay's impratio of 10 (mjcplan/envs/model.py) it
  passes, 2.9 deg in the hand and 18.2 N: near the 3 deg clause, as crate_push's full-grip plan is.
  With the pads' centre-of-pressure margin (mjcplan/contact/grasp_wrench.py) that grasp's direct motion has no
  balance (`mjcplan check` warns), and the planner finds another: seeds 0-2 plan grasps #16, #25, #16 in 5.0,
  13.4 and 3.9 s and pass, 2.1, 1.3 and 2.3 deg in the hand. -->
<mujoco model="wedge_slide">
  <include file="../../mjcf/mobile_xarm7.xml"/>
  <include file="../../mjcf/common/environment.xml"/>
  <asset>
    <!-- 40 cm long (x), 30 cm deep (y), 20 cm tall; the right angle at the near bottom edge -->
    <mesh name="wedge" vertex="-0.2 -0.15 0  0.2 -0.15 0  -0.2 0.15 0  0.2 0.15 0  -0.2 -0.15 0.2  0.2 -0.15 0.2"/>
  </asset>
  <worldbody>
    <frame pos="0 0.8 0"><include file="../../mjcf/common/work_table.xml"/></frame>
    <body name="object" pos="0.1 0.65 0.755">
      <freejoint/>
      <geom class="object" type="mesh" mesh="wedge" mass="3.0"/>
      <geom class="object" type="box" pos="0 -0.1425 0.225" size="0.08 0.0075 0.03" mass="0.1"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042  0.1 0.65 0.755 1 0 0 0"/>
    <key name="goal"  qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042  -0.15 0.65 0.755 1 0 0 0"/>
  </keyframe>
</mujoco>
