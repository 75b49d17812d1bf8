<!-- Example (leaning on a wall): swing a plywood board up from lying on a console table to leaning on the low
  wall behind it, pivoting on the board's far edge. The board (80 x 35 x 2.5 cm, 4.45 kg, 43.7 N) is
  heavier than the payload (34.3 N): the table carries the edge it pivots on, and at the goal the wall
  carries the board's top.

  Layout (no work table: a shallow console table stands in front of a low wall):
  - the console table (body "table", 120 x 30 cm) centred at (0, 0.41): near edge y = 0.26, far edge
    y = 0.56, top z = 0.755; the wall (body "wall") from y = 0.565 to 0.665, 2 m long, its top at z = 1.005;
  - start: the board flat on the console, 80 cm along x, its far edge at y = 0.5049 and its near edge
    10.5 cm over the console's near edge, where the fingers can close on it;
  - goal: turned 98 deg about x, 8 deg past vertical: it has pivoted on its far bottom edge up to vertical
    and tipped on over its far top edge, which rests on the console at y = 0.5299 (2.5 cm on, the
    thickness), its upper face on the wall's top edge: that face passes through the edge (g, h) =
    (0.0351, 0.25) from its support when g = h tan 8.
  How it was found: the first layout (a 45 cm board on a 40 cm deep console, leaning 15 deg) had no grasp
  reachable at the goal: a hand on the board's top edge points down and towards the robot there, so the
  flange is above and behind the edge, 0.92 m from the shoulder (the flange reaches 0.772 m). A shorter
  board on a shallower console, leaning 8 deg, keeps the flange within about 0.72 m.
  Statics at the goal: the centre of mass is 1.2 cm past the edge it stands on, towards the wall, so the
  board falls onto the wall, not back, when the hand lets go; the wall's push (about 2 N) is far less
  than the friction the console can give the bottom edge. At the start the hand lifts about half the weight (the
  pivot carries the rest): about 23 N.
-->
<mujoco model="board_lean">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.41 0">
      <include file="../common/console_table.xml"/>
    </frame>
    <body name="wall">
      <geom name="wall" class="environment" type="box" size="1.0 0.05 0.5025" pos="0 0.615 0.5025" rgba="0.8 0.8 0.76 1"/>
    </body>
    <body name="object" pos="0 0.32986479 0.7675">
      <freejoint name="object"/>
      <geom name="board" class="panel" size="0.4 0.175 0.0125"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            0 0.32986479 0.7675 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           0 0.54184173 0.93003658 0.65605903 -0.75470958 0 0"/>
  </keyframe>
</mujoco>
