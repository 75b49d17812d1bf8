<!-- Example (a cylinder): pull a round plywood tabletop 12 cm towards the robot over the work table's near
  edge, the hand pinching its rim where it overhangs.
  The disc (a cylinder geom, 60 cm across, 2.5 cm thick, plywood 636.42 kg/m^3: 4.50 kg, 44.1 N) is heavier
  than the payload (34.3 N): the table carries its weight; the hand only overcomes its kinetic friction
  (about 22 N), pulling at the rim point nearest the robot, on the line through the centre (the friction's
  line: no twist in the pads).

  Layout:
  - the work table's 180 cm length along world x, centre (0, 0.77): near long edge at y = 0.40;
  - start: the disc flat, centre (0, 0.62): it overhangs the near edge by 8 cm (room for a finger below it);
  - goal: centre (0, 0.50): it overhangs by 20 cm, its centre of mass 10 cm inside the edge.
  Any turn about its axis is the goal (the scene's goal_symmetry_axis).
  How it was found: the first layout planned and held (mjcplan run, seeds 0-2).
-->
<mujoco model="disc_pull">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>
  <custom>
    <!-- a round top: any turn about its axis (its frame's z) is the goal (mjcplan.goals) -->
    <numeric name="goal_symmetry_axis" data="0 0 1"/>
  </custom>

  <worldbody>
    <frame pos="0 0.77 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <body name="object" pos="0 0.62 0.7675">
      <freejoint name="object"/>
      <geom name="disc" class="panel" type="cylinder" size="0.3 0.0125"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            0 0.62 0.7675 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           0 0.50 0.7675 1 0 0 0"/>
  </keyframe>
</mujoco>
