<!-- Example (pivoting): pivot a plank that leans from the floor on the work table's short edge, from 54 deg
  to 46 deg, about that edge: the plank slides down over the edge and its foot slides out on the floor.
  The plank (120 x 20 x 2 cm plywood, 3.05 kg, 30 N) is lighter than the payload (34.3 N) but needs its
  supports: held at one point, its weight's moment about the hand (tens of N m) is far beyond the 1.1-1.4
  N m two pads at 30 N can hold. The floor and the table's edge carry it throughout; the fingers pinch its
  near long edge (2 cm) about 9 cm above its middle.

  Layout:
  - the work table's 180 cm length along world x, centre (0, 0.77): its -x short edge is the line
    x = -0.9, z = 0.755;
  - the plank along world x in the plane y = 0.55, its lower face on the table's edge and its foot (the
    lower face's -x edge) on the floor; tilted phi about world y: start phi = 54 deg (foot at x = -1.449,
    the upper end 26.7 cm past the edge), goal phi = 46 deg (foot at x = -1.629, 15.0 cm past the edge).
    The centre is the foot + 0.6 m along the plank + 1 cm along its lower face's normal.
  Statics: resting at phi, the edge pushes N = 0.6 W cos(phi) / d (d = 0.755 / sin(phi), the edge's
  distance from the foot) and the floor must hold N sin(phi) by friction over its normal load W - N cos(phi):
  mu 0.39 at both angles, under the floor's 0.5, so both ends rest when the hand lets go.
  How it was found: the first layout (4.6 kg, 3 cm thick, 60 to 48 deg) had no plan: along the paths the
  RRT found, the settled poses lost the edge or the foot (a support beyond 2 mm carries nothing) and the
  grip could not hold the rest; from 60 to 54 deg it planned, but the pads started 5.9 mm off the planned
  grasp with the hand at the upper end 1.03 m up (the replay's slip limit is 5 mm). Thinner (lighter) and
  flatter, the plan holds the plank lower down.
-->
<mujoco model="plank_pivot">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.77 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <body name="object" pos="-1.10395863 0.55 0.49128805" quat="0.89100652 0 -0.4539905 0">
      <freejoint name="object"/>
      <geom name="plank" class="panel" size="0.6 0.1 0.01"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            -1.10395863 0.55 0.49128805 0.89100652 0 -0.4539905 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           -1.2194934 0.55 0.43855046 0.92050485 0 -0.39073113 0"/>
  </keyframe>
</mujoco>
