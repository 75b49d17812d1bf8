<!-- Example (turning): turn the crate 90 deg about the vertical on the work table, the hand on a rim.
  The crate (4.15 kg, 40.7 N) is heavier than the payload (34.3 N): the table carries its weight and the
  hand only overcomes the friction moment of the table's kinetic friction about the turn.

  Layout:
  - the work table's 180 cm length along world x, centre (0, 0.77): near long edge at y = 0.40;
  - start: the crate upright, centre (0.1, 0.72), its 40 cm length along x;
  - goal: turned -90 deg about the vertical line through its far -x bottom corner (-0.1, 0.87), which stays
    put: centre (-0.25, 0.67), its length along y. Half-way the near +x corner swings 3 cm past the table's
    edge (0.5 m from the pivot): the crate still stands on the table with three corners.
  How it was found: turned about its own centre (the first try), the table's kinetic friction at the four
  bottom corners (0.5 x 40.7 N at 0.25 m) makes a moment of about 5 N m, which a hand on a rim 0.15-0.2 m
  from the centre can only balance with 25-34 N; no path of two grasps in 60 s. Turned about one corner,
  the hand on the rim near the opposite corner (0.5 m away) balances the three sliding corners' moment
  with about 12 N, and the screw motion from start to goal is exactly that turn. With the crate 8 cm further
  from the robot (centre y = 0.8) few grasps were reachable and the pads, closed where the arm reaches far,
  started 5.9 mm off the planned grasp (the slip limit is 5 mm); at y = 0.72 the largest slip is 2.7 mm.
-->
<mujoco model="crate_turn">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.77 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <frame pos="0.1 0.72 0.755">
      <include file="../common/crate.xml"/>
    </frame>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            0.1 0.72 0.755 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           -0.25 0.67 0.755 0.70710678 0 0 -0.70710678"/>
  </keyframe>
</mujoco>
