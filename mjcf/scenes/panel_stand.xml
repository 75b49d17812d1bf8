<!-- Example (stood on an edge): stand a plywood panel up from lying on a console table onto its long edge,
  pivoting on its far edge, with nothing to lean on.
  The panel (80 x 35 x 2.5 cm, board_lean's board, 4.45 kg, 43.7 N) is heavier than the payload (34.3 N):
  the pivot edge carries the rest of the weight throughout.

  Layout (board_lean without its wall):
  - the console table (body "table", 120 x 30 cm) centred at (0, 0.41): near edge y = 0.26, far edge
    y = 0.56, top z = 0.755;
  - start: the panel flat on the console, its far edge at y = 0.5049, its near edge 10.5 cm over the
    console's near edge, where the fingers can close on it;
  - goal: turned -90 deg about x about its far bottom edge: it stands on that edge's 2.5 cm face
    (y 0.5049-0.5299), upright.
  Statics at the goal: the centre of mass 17.5 cm above a base 2.5 cm wide: it rests upright, and tips
  only when pushed 4 deg over.
  Status: start and goal at rest and reachable (mjcplan check OK); seeds 0-2 (the same grasp and path)
  pass mjcplan run (peak 0.90 of J4, hand 24.2 N). Before the robot motion kept its links 5 mm from the
  object along the path, the arm passed through the panel; see mjcf/README.md.
-->
<mujoco model="panel_stand">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.41 0">
      <include file="../common/console_table.xml"/>
    </frame>
    <body name="object" pos="0 0.32986479 0.7675">
      <freejoint name="object"/>
      <geom name="panel" class="panel" size="0.4 0.175 0.0125"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            0 0.32986479 0.7675 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           0 0.51736479 0.93 0.70710678 -0.70710678 0 0"/>
  </keyframe>
</mujoco>
