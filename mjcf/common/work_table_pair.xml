<!-- Two of the paper's work tables (Sec. VI: 180 x 74 x 75.5 cm, 12.2 kg each) standing side by side, long
   sides touching: a 180 x 148 cm top. One body named "table", so removing "table" (the replay's comparison)
   removes both. Its frame is at floor level under the middle of the seam, x along the 180 cm lengths; the
   first table covers y in [-0.74, 0], the second y in [0, 0.74]. Same construction as work_table.xml
   (ASSUMPTION there: 2.5 cm top, 5 x 5 cm legs inset 5 cm). Used by tatami_flip: a 180 deg flip about a
   long edge moves the 82 cm tatami 85 cm, more than one 74 cm table holds (see that scene's header). -->
<mujoco>
  <body name="table">
    <geom name="table_top" class="environment" type="box" size="0.9 0.37 0.0125" pos="0 -0.37 0.7425" mass="6.2"/>
    <geom name="table_leg1" class="environment" type="box" size="0.025 0.025 0.365" pos="0.825 -0.075 0.365" mass="1.5"/>
    <geom name="table_leg2" class="environment" type="box" size="0.025 0.025 0.365" pos="-0.825 -0.075 0.365" mass="1.5"/>
    <geom name="table_leg3" class="environment" type="box" size="0.025 0.025 0.365" pos="0.825 -0.665 0.365" mass="1.5"/>
    <geom name="table_leg4" class="environment" type="box" size="0.025 0.025 0.365" pos="-0.825 -0.665 0.365" mass="1.5"/>
    <geom name="table2_top" class="environment" type="box" size="0.9 0.37 0.0125" pos="0 0.37 0.7425" mass="6.2"/>
    <geom name="table2_leg1" class="environment" type="box" size="0.025 0.025 0.365" pos="0.825 0.665 0.365" mass="1.5"/>
    <geom name="table2_leg2" class="environment" type="box" size="0.025 0.025 0.365" pos="-0.825 0.665 0.365" mass="1.5"/>
    <geom name="table2_leg3" class="environment" type="box" size="0.025 0.025 0.365" pos="0.825 0.075 0.365" mass="1.5"/>
    <geom name="table2_leg4" class="environment" type="box" size="0.025 0.025 0.365" pos="-0.825 0.075 0.365" mass="1.5"/>
  </body>
</mujoco>
