<!-- Task 2 of the paper (Fig. 6, Table I): unload the tatami from the work table to the floor, sliding it
  over the table's short edge, so that the table and the floor carry it together.

  Layout (chosen so the task fits this robot):
  - the work table's 180 cm length runs along world x, its centre at (0, 0.89): its near long edge is at
    y = 0.52, 27 cm from the base's rim; its +x short edge is the line x = 0.9, z = 0.755;
  - start: the tatami lies flat along the table (164 cm along x, centred at x = 0), shifted 12 cm towards
    the robot so its near long edge overhangs the table (y = 0.40): the gripper's lower finger needs room
    under the tatami, and the 4 cm overhang a centred 82 cm tatami has on a 74 cm table leaves too little;
  - goal: the tatami tilted 35 deg about world y, its bottom face resting on the table's +x short edge and
    its far (+x) bottom edge on the floor at x = 1.98.
-->
<mujoco model="tatami_unload">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.89 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <frame pos="0 0.81 0.77">
      <include file="../common/tatami.xml"/>
    </frame>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            0 0.81 0.77 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           1.31515072 0.81 0.48261996 0.95371695 0 0.3007058 0"/>
  </keyframe>
</mujoco>
