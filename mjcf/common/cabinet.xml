<!-- The plywood cabinet of the paper (Sec. VI): 29 x 41 x 29 cm, 5.5 kg. An open box of five 18 mm panels.
   Local frame at the box centre: x across its 41 cm width, y through its 29 cm depth with the OPEN face at
   -y, z up its 29 cm height. ASSUMPTION: 18 mm plywood (the paper says only "plywood"); density
   636.4 kg/m^3 makes the five panels (0.008642 m^3) weigh the paper's 5.5 kg, a typical plywood density. -->
<mujoco>
  <body name="object">
    <freejoint name="object"/>
    <geom name="panel_bottom" class="panel" size="0.205 0.145 0.009" pos="0 0 -0.136"/>
    <geom name="panel_top" class="panel" size="0.205 0.145 0.009" pos="0 0 0.136"/>
    <geom name="panel_left" class="panel" size="0.009 0.145 0.127" pos="-0.196 0 0"/>
    <geom name="panel_right" class="panel" size="0.009 0.145 0.127" pos="0.196 0 0"/>
    <geom name="panel_back" class="panel" size="0.187 0.009 0.127" pos="0 0.136 0"/>
  </body>
</mujoco>
