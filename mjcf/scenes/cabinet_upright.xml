<!-- Cabinet task 2 of the paper (Fig. 10b): stand the cabinet up from lying on its side on the work table.
  The cabinet (54 N) is heavier than the payload (34.3 N): it must pivot on the table.

  Layout (chosen so the task fits this robot):
  - the work table's 180 cm length along world x, centre (0, 0.77): near long edge at y = 0.40;
  - start: the cabinet lies on its left panel (turned -90 deg about world y), open face towards the robot,
    centre (-0.2, 0.565, 0.96);
  - goal: upright, turned +90 deg about the edge it lies on (left panel / bottom panel, x = -0.055): centre
    (0.15, 0.565, 0.9), identity orientation.
-->
<mujoco model="cabinet_upright">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.77 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <frame pos="-0.2 0.565 0.96" quat="0.70710678 0 -0.70710678 0">
      <include file="../common/cabinet.xml"/>
    </frame>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            -0.2 0.565 0.96 0.70710678 0 -0.70710678 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           0.15 0.565 0.9 1 0 0 0"/>
  </keyframe>
</mujoco>
