<!-- Example (a round object): bring a steel pipe lying on the work table 13 cm towards the robot, the hand
  pinching it across its diameter at its middle.
  The pipe (60 mm across, 3 mm wall, 1 m long: 4.21 kg, 41.3 N; a cylinder geom with the tube's inertia) is
  heavier than the payload (34.3 N): the table carries its weight, the hand overcomes its kinetic friction
  (about 21 N) at its middle, on the friction's line.

  Layout:
  - the work table's 180 cm length along world x, centre (0, 0.77): near long edge at y = 0.40;
  - start: the pipe along x, its axis at (y, z) = (0.58, 0.785); goal: at y = 0.45 (its near side 2 cm
    inside the edge). How far it turns about its own axis does not matter: the scene's goal_symmetry_axis.
    A lying pipe rests neutrally (nudged across, it rolls on): mjcplan check warns.
  Status: start and goal at rest and reachable (mjcplan check OK); the plan of seeds 0-2 (one grasp, the
  same path) holds with the friction grasp (the grasp model measures the pads' line contact on the pipe,
  docs/design.md §6) and passes: 1.3 cm off the goal after hold, 1.2 cm after release. A neutral rest: a
  release that still pushed it (the fingers opened under the hand's 16.7 N) threw it rolling 4.0 cm off;
  the replay lets go of the push first (docs/design.md §9); see mjcf/README.md.
-->
<mujoco model="pipe_roll">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>
  <custom>
    <!-- any roll about the pipe's own axis (its frame's x) is the goal (mjcplan.goals) -->
    <numeric name="goal_symmetry_axis" data="1 0 0"/>
  </custom>

  <worldbody>
    <frame pos="0 0.77 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <body name="object" pos="0 0.58 0.785">
      <freejoint name="object"/>
      <!-- a 60 mm steel tube, 3 mm wall, 1 m long: 4.21 kg; the inertia is the tube's, not a solid rod's -->
      <inertial pos="0 0 0" mass="4.21" diaginertia="0.00343 0.3526 0.3526"/>
      <geom name="pipe" class="object" type="cylinder" size="0.03 0.5" zaxis="1 0 0" rgba="0.6 0.62 0.66 1"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            0 0.58 0.785 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           0 0.45 0.785 1 0 0 0"/>
  </keyframe>
</mujoco>
