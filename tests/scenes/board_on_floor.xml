<!-- Test scene: a 2 cm board (60 x 40 x 2 cm, 2 kg) lying flat on the floor beside the robot, to be slid
  30 cm along x. No grasp can be attempted: the only features the 84 mm gripper can pinch are the board's
  2 cm edges, and a finger under an edge would be in the floor (tests/planning/test_check.py: `mjcplan check` must
  say so and name the floor). -->
<mujoco model="board_on_floor">
  <include file="../../mjcf/mobile_xarm7.xml"/>
  <include file="../../mjcf/common/environment.xml"/>

  <worldbody>
    <body name="object" pos="0 0.6 0.01">
      <freejoint name="object"/>
      <geom name="board" class="object" type="box" size="0.3 0.2 0.01" mass="2"/>
    </body>
  </worldbody>

  <keyframe>
    <!-- base_x, compliance_x, compliance_y, joint1..7, fingers (2), object x y z qw qx qy qz -->
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042  0 0.6 0.01 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042  0.3 0.6 0.01 1 0 0 0"/>
  </keyframe>
</mujoco>
