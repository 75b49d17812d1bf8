<!-- Task 1 of the paper (Fig. 6, Table I): flip the tatami on the work table, keeping a long edge on it.

  Layout (chosen so the task fits this robot; the paper's figure shows the same arrangement):
  - the work table's 180 cm length runs along world x, its centre at (0, 1.25); the robot stands at the
    origin beside it and slides along x;
  - the tatami lies flat across the table (its 164 cm length along world y), overhanging both long sides
    of the 74 cm table by 45 cm; its near short edge is at y = 0.43, 18 cm from the base's rim;
  - goal: the same tatami upside down, turned 180 deg about its +x long edge (the line x = 0, z = 0.755),
    which moves it 82 cm along the table: start x in [-0.82, 0], goal x in [0, 0.82], both on the table.
-->
<mujoco model="tatami_flip">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 1.25 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <frame pos="-0.41 1.25 0.77" quat="0.70710678 0 0 0.70710678">
      <include file="../common/tatami.xml"/>
    </frame>
  </worldbody>

  <keyframe>
    <!-- qpos: base_x, compliance_x, compliance_y, joint1..7, left/right finger, object (x y z qw qx qy qz). -->
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            -0.41 1.25 0.77 0.70710678 0 0 0.70710678"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           0.41 1.25 0.77 0 0.70710678 0.70710678 0"/>
  </keyframe>
</mujoco>
