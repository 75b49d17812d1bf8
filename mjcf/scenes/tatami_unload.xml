<!-- Task 2 of the paper (Fig. 6, Table I): unload the tatami from the work table to the floor, sliding it
  over the table's short edge, so that the table and the floor carry it together.

  Layout (chosen so the task fits this robot and its 30 N parallel grip):
  - the work table's 180 cm length runs along world x, its centre at (0, 0.67): its near long edge is at
    y = 0.30, 5 cm from the base's rim; its +x short edge is the line x = 0.9, z = 0.755;
  - start: the tatami lies flat along the table (164 cm along x), centred on the table's width (y = 0.67)
    and shifted to x = -0.22 so its -x short end overhangs the table's -x edge by 14 cm: the hand holds
    that end in the middle of its 82 cm width, and the lower finger needs room under it (with 6 cm of
    overhang the closing fingers dragged the tatami 4 mm across the table before the motion began);
  - goal: the tatami tilted 35 deg about world y, its bottom face resting on the table's +x short edge and
    its far (+x) bottom edge on the floor at x = 1.98.
  How it was found: the first layout (hand on the near long edge, tatami 12 cm off the table's centre
  line) replayed with friction fingers turned 9.4 deg in the pads about their closing axis. With the weld
  the hand carried 2.5-4 N m of torsion while the tatami slid: the table's kinetic friction (0.5 x 15 N)
  acts on the tatami's centre line, 0.4 m from a hand on its long edge, and two pads at 30 N hold about
  0.6 N m. The planner's static QP had let friction vanish. Pushed from the middle of its trailing short
  end, the hand is on the friction's line and the torsion is gone (measured below 0.8 N m throughout).
-->
<mujoco model="tatami_unload">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.67 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <frame pos="-0.22 0.67 0.77">
      <include file="../common/tatami.xml"/>
    </frame>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            -0.22 0.67 0.77 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           1.31515072 0.67 0.48261996 0.95371695 0 0.3007058 0"/>
  </keyframe>
</mujoco>
