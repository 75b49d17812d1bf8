<!-- The tatami block of the paper (Sec. VI): 164 x 82 x 3 cm, 2.5 kg, uniform. Local x along its length,
   z through its thickness; origin at its centre. -->
<mujoco>
  <body name="object">
    <freejoint name="object"/>
    <geom name="tatami" class="object" type="box" size="0.82 0.41 0.015" mass="2.5" rgba="0.75 0.78 0.45 1"/>
  </body>
</mujoco>
