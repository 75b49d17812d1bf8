<!-- A plywood crate for the example tasks: 40 x 30 x 25 cm outside, open at the top, five 15 mm panels of the
   cabinet's plywood (class "panel", density 636.42 kg/m^3): 0.006524 m^3, 4.15 kg (40.7 N, more than the
   34.3 N payload). Local frame at the centre of its bottom face: x along its 40 cm length, y across its
   30 cm width, z up. The walls' 15 mm top rims are what the gripper (0-84 mm) can pinch. -->
<mujoco>
  <body name="object">
    <freejoint name="object"/>
    <geom name="crate_bottom" class="panel" size="0.2 0.15 0.0075" pos="0 0 0.0075"/>
    <geom name="crate_end_minus_x" class="panel" size="0.0075 0.15 0.1175" pos="-0.1925 0 0.1325"/>
    <geom name="crate_end_plus_x" class="panel" size="0.0075 0.15 0.1175" pos="0.1925 0 0.1325"/>
    <geom name="crate_side_minus_y" class="panel" size="0.185 0.0075 0.1175" pos="0 -0.1425 0.1325"/>
    <geom name="crate_side_plus_y" class="panel" size="0.185 0.0075 0.1175" pos="0 0.1425 0.1325"/>
  </body>
</mujoco>
