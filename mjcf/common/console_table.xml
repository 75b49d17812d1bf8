<!-- A console table for the example tasks: 120 x 30 x 75.5 cm (the work table's height, a shallow top that
   stands against a wall), 6.3 kg (top 3.3 kg, legs 0.75 kg each). Its frame is at floor level under the top's centre, x along its 120 cm
   length. ASSUMPTION: built like work_table.xml (2.5 cm top, 5 x 5 cm legs inset 5 cm). The body is named
   "table", so the replay's comparison without the table removes it. -->
<mujoco>
  <body name="table">
    <geom name="console_top" class="environment" type="box" size="0.6 0.15 0.0125" pos="0 0 0.7425" mass="3.3"/>
    <geom name="console_leg1" class="environment" type="box" size="0.025 0.025 0.365" pos="0.525 0.075 0.365" mass="0.75"/>
    <geom name="console_leg2" class="environment" type="box" size="0.025 0.025 0.365" pos="-0.525 0.075 0.365" mass="0.75"/>
    <geom name="console_leg3" class="environment" type="box" size="0.025 0.025 0.365" pos="0.525 -0.075 0.365" mass="0.75"/>
    <geom name="console_leg4" class="environment" type="box" size="0.025 0.025 0.365" pos="-0.525 -0.075 0.365" mass="0.75"/>
  </body>
</mujoco>
