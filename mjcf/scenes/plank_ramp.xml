<!-- Example (up a ramp): pull a plywood plank 20 cm up an 8 deg ramp built on the work table, along the
  plank's own axis, the hand pinching its upper end where it overhangs the ramp's top.
  The plank (100 x 25 x 2.5 cm plywood, 3.98 kg, 39.0 N) is heavier than the payload (34.3 N): the ramp carries
  it throughout; held alone at its end, its weight's moment about the hand (about 19 N m) is far beyond what
  two pads at 30 N transmit.

  Layout:
  - the work table's 180 cm length along world x, centre (0, 0.77); on its top a 3 cm ramp board 40 cm wide
    (y 0.40-0.80, flush with the near edge), its top face rising at 8 deg towards -x from the table's top at
    x = 0.2 to 15.5 cm above it at the table's -x short edge (x = -0.9), where a block carries it. Ramp and
    block are geoms of the body "table", so the comparison without the table removes them too;
  - the plank along the slope at y = 0.6, its lower face on the ramp: start with its upper (-x) end 7.7 cm
    past the ramp's top (room for a finger below it), goal 20 cm further up the slope (its end 28 cm past the
    top, its centre of mass 22 cm inside it).
  Statics: at rest on 8 deg (tan 8 = 0.14 under mu 0.5) at both ends; pulled up the slope with kinetic
  friction the hand gives W (sin 8 + 0.5 cos 8) = 24.7 N along the plank's axis, on the line of the
  friction, so the pads need no twist.
  How it was found: the first layout planned and held (mjcplan run, seeds 0-2).
-->
<mujoco model="plank_ramp">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <!-- the work table of common/work_table.xml, with a ramp on its top: one body "table", so the comparison
         without the table removes the ramp too -->
    <body name="table" pos="0 0.77 0">
      <geom name="table_top" class="environment" type="box" size="0.9 0.37 0.0125" pos="0 0 0.7425" mass="6.2"/>
      <geom name="table_leg1" class="environment" type="box" size="0.025 0.025 0.365" pos="0.825 0.295 0.365" mass="1.5"/>
      <geom name="table_leg2" class="environment" type="box" size="0.025 0.025 0.365" pos="-0.825 0.295 0.365" mass="1.5"/>
      <geom name="table_leg3" class="environment" type="box" size="0.025 0.025 0.365" pos="0.825 -0.295 0.365" mass="1.5"/>
      <geom name="table_leg4" class="environment" type="box" size="0.025 0.025 0.365" pos="-0.825 -0.295 0.365" mass="1.5"/>
      <geom name="ramp" class="environment" type="box" size="0.55540516 0.2 0.015" pos="-0.3520876 -0.17 0.81744344"
            quat="0.99756405 0 0.069756474 0" mass="3"/>
      <geom name="ramp_block" class="environment" type="box" size="0.03 0.2 0.062" pos="-0.87 -0.17 0.817" mass="1"/>
    </body>
    <body name="object" pos="-0.48234775 0.6 0.86352057" quat="0.99756405 0 0.069756474 0">
      <freejoint name="object"/>
      <geom name="plank" class="panel" size="0.5 0.125 0.0125"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            -0.48234775 0.6 0.86352057 0.99756405 0 0.069756474 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           -0.68040136 0.6 0.89135519 0.99756405 0 0.069756474 0"/>
  </keyframe>
</mujoco>
