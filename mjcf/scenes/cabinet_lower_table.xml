<!-- Cabinet task 1 of the paper (Fig. 10a): move the cabinet from the work table down onto a lower table
  beside it. The cabinet (54 N) is heavier than the payload (34.3 N): it can never be lifted free.

  Layout (the paper gives no dimensions for the lower table; chosen so the task fits this robot):
  - the work table's 180 cm length along world x, centre (0, 0.77): near long edge at y = 0.40;
  - the lower table, 60 x 74 x 55.5 cm, flush against the work table's +x short edge (x = 0.9): a 20 cm
    step, less than the cabinet's 29 cm, so the cabinet can bridge the two tables while it goes down;
  - start: the cabinet stands on the work table, open face towards the robot, centre x = 0.55;
  - goal: it stands on the lower table, centre x = 1.20, same orientation.
-->
<mujoco model="cabinet_lower_table">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.77 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <body name="lower_table" pos="1.2 0.77 0">
      <geom name="lower_table_top" class="environment" type="box" size="0.3 0.37 0.0125" pos="0 0 0.5425"/>
      <geom name="lower_table_leg1" class="environment" type="box" size="0.025 0.025 0.265" pos="0.225 0.295 0.265"/>
      <geom name="lower_table_leg2" class="environment" type="box" size="0.025 0.025 0.265" pos="-0.225 0.295 0.265"/>
      <geom name="lower_table_leg3" class="environment" type="box" size="0.025 0.025 0.265" pos="0.225 -0.295 0.265"/>
      <geom name="lower_table_leg4" class="environment" type="box" size="0.025 0.025 0.265" pos="-0.225 -0.295 0.265"/>
    </body>
    <frame pos="0.55 0.565 0.9">
      <include file="../common/cabinet.xml"/>
    </frame>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            0.55 0.565 0.9 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           1.2 0.565 0.7 1 0 0 0"/>
  </keyframe>
</mujoco>
