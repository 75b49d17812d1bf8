<!-- Example (a yaw about one end): turn an oak beam 90 deg in the table's plane about the vertical through a
  bottom corner of its far end, the hand on its top near the swinging end.
  The beam (55 x 7.5 x 13 cm, oak 700 kg/m^3: 3.75 kg, 36.8 N) is heavier than the payload (34.3 N): the
  table carries it; held alone near an end its moment about the hand (about 7 N m) is far beyond the pads.

  Layout:
  - the work table's 180 cm length along world x, centre (0, 0.77): near long edge at y = 0.40;
  - the pivot: the corner (-0.05, 0.93) on the table's top, which stays put; start: the beam pointing from it
    towards the robot and -x (yaw -135 deg), goal: towards the robot and +x (yaw -45 deg), a +90 deg turn.
    Half-way it points straight at the robot, its near end 1 cm past the table's edge.
  Why one end, not the middle: turned about one end on a table, a beam's free end slides with kinetic
  friction 0.5 W/2 (MuJoCo puts a box's weight on its bottom's corners) while the pivot end's corners hold by
  static friction; with the hand 0.45 m from the pivot on a 0.55 m beam it pushes about 11 N across the beam
  and the pivot takes the rest, within its 9 N of static friction. The hand stays within y 0.48-0.61, where
  the arm reaches a grasp from above at this height (the wrist at most 649 mm from the shoulder).
  How it was found: by hand first: with the pivot at y = 1.0 and a 60 cm beam the hand's end of the swing
  would be 0.68 m out, beyond the reach from above; this layout, 7 cm nearer and 5 cm shorter, is the first
  one run, and it planned and held (mjcplan run, seeds 0-2).
-->
<mujoco model="beam_turn">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.77 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <body name="object" pos="-0.21793786 0.70902913 0.82" quat="0.38268343 0 0 -0.92387953">
      <freejoint name="object"/>
      <geom name="beam" class="object" type="box" size="0.275 0.0375 0.065" density="700" rgba="0.62 0.45 0.28 1"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            -0.21793786 0.70902913 0.82 0.38268343 0 0 -0.92387953"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           0.17097087 0.76206214 0.82 0.92387953 0 0 -0.38268343"/>
  </keyframe>
</mujoco>
