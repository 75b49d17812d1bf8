<!-- The work table of the paper (Sec. VI): 180 x 74 x 75.5 cm, 12.2 kg. Its frame is at floor level under the
   table's centre, x along its 180 cm length. Place it with a <frame> around the <include>.
   ASSUMPTION: 2.5 cm top, 5 x 5 cm legs inset 5 cm (the paper gives only the outer size and mass). -->
<mujoco>
  <body name="table">
    <geom name="table_top" class="environment" type="box" size="0.9 0.37 0.0125" pos="0 0 0.7425" mass="6.2"/>
    <geom name="table_leg1" class="environment" type="box" size="0.025 0.025 0.365" pos="0.825 0.295 0.365" mass="1.5"/>
    <geom name="table_leg2" class="environment" type="box" size="0.025 0.025 0.365" pos="-0.825 0.295 0.365" mass="1.5"/>
    <geom name="table_leg3" class="environment" type="box" size="0.025 0.025 0.365" pos="0.825 -0.295 0.365" mass="1.5"/>
    <geom name="table_leg4" class="environment" type="box" size="0.025 0.025 0.365" pos="-0.825 -0.295 0.365" mass="1.5"/>
  </body>
</mujoco>
