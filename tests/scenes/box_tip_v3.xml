<mujoco model="box_tip_v3">
  <!-- Test scene: a 7 kg box (25 x 25 x 35 cm) standing on the table 56 cm to the side of the base's line, a 2 cm
  handle fin on top in the plane of the tip, to be tipped 90 deg about its +x bottom edge (tests/robot/test_motion.py).
  The tip takes every grasp out of the arm's reach: the wrist reaches its 649 mm from the shoulder part-way,
  the base (along x only) cannot help, and no finer cut of the path reaches the hand pose. -->
  <include file="../../mjcf/mobile_xarm7.xml"/>
  <include file="../../mjcf/common/environment.xml"/>
  <worldbody>
    <frame pos="0 0.8 0"><include file="../../mjcf/common/work_table.xml"/></frame>
    <body name="object" pos="-0.45 0.56 0.93" quat="1 0 0 0">
      <freejoint/>
      <geom class="object" type="box" size="0.125 0.125 0.175" mass="6.7"/>
      <geom name="handle" class="object" type="box" size="0.08 0.01 0.03" pos="0 0 0.205" mass="0.3"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042  -0.45 0.56 0.93 1 0 0 0"/>
    <key name="goal"  qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042  -0.15 0.56 0.88 0.707107 0 0.707107 0"/>
  </keyframe>
</mujoco>
