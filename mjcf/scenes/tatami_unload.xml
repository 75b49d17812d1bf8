<!-- Task 2 of the paper (Fig. 6, Table I): unload the tatami from the work table to the floor, sliding it
  over the table's short edge, so that the table and the floor carry it together.

  Layout (chosen so the task fits this robot and its 30 N parallel grip):
  - the work table's 180 cm length runs along world x, its centre at (0, 0.67): its near long edge is at
    y = 0.30, 5 cm from the base's rim; its +x short edge is the line x = 0.9, z = 0.755;
  - start: the tatami lies flat along the table (164 cm along x), centred on the table's width (y = 0.67)
    and shifted to x = -0.22 so its -x short end overhangs the table's -x edge by 14 cm: the hand holds
    that end in the middle of its 82 cm width, and the lower finger needs room under it (with 6 cm of
    overhang the closing fingers dragged the tatami 4 mm across the table before the motion began);
  - goal: the tatami tilted 38 deg about world y, its bottom face resting on the table's +x short edge and
    its far (+x) bottom edge on the floor at x = 1.866 (1.226 m of its underside between the two).
  How it was found: the first layout (hand on the near long edge, tatami 12 cm off the table's centre
  line) replayed with friction fingers turned 9.4 deg in the pads about their closing axis. With the weld
  the hand carried 2.5-4 N m of torsion while the tatami slid: the table's kinetic friction (0.5 x 15 N)
  acts on the tatami's centre line, 0.4 m from a hand on its long edge, and two pads at 30 N hold about
  0.6 N m. The planner's static QP had let friction vanish. Pushed from the middle of its trailing short
  end, the hand is on the friction's line and the torsion is gone (measured below 0.8 N m throughout).
  Why 38 deg and not the first 35 deg: the far end meets the floor only at the goal, so the last part of
  the slide is a cantilever: the tatami pivots on the table's edge with its centre of mass beyond it, and
  the hand must press its trailing end down by about W cos(tilt) (s - 0.82) / (L_hand - s), with s = 0.755 /
  sin(tilt) the underside from the far end to the edge and L_hand (about 1.6 m) from the far end to the hand. At 35 deg (s = 1.316 m) the executed kinetic check one step
  before touchdown needed 30.8-34.2 N for five of the six best grasps (the sixth more), against the
  payload's 34.3 N: the goal sat at the margin. Plans failed by 0.1 N (34.4 N > 34.3 N), or passed with the
  best grasp at 34.2 N, which then turned 1.8 deg in the pads while pressing down (one table corner
  carried 2-5 N more than the other; their unequal kinetic friction twists the tatami about its normal
  by more than the pads' torsion holds) and ended 2.5 cm off the goal. At 38 deg (s = 1.226 m) the same
  check needs 17.0-19.0 N; at rest the goal still stands by itself with friction down to 0.4 (35 deg:
  0.35); at 40 deg 4 of 10 seeds fail, most grasps on the robot motion (TCP 5.0-5.2 mm off, limit 5). Measured end
  to end (project sampler, seeds 0-9, 1.5 cm crust): 4/10 passed at 35 deg, 10/10 at 38 deg.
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
                           1.22942204 0.67 0.51666257 0.94551858 0 0.32556815 0"/>
  </keyframe>
</mujoco>
