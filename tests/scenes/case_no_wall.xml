<!-- A regression scene (a new user's task, its wall removed): tip a heavy wooden case (4.5 kg, 44 N > 34.3 N payload) back about its far bottom edge until
  its top leans on the wall behind a console table, e.g. to get at what is under it.
  Case body 30 (x) x 16 (y) x 30 (z) cm, 4.0 kg; lid plate 30 x 21 x 1.5 cm, 0.5 kg, flush with the back,
  overhanging the front by 5 cm: the lip the fingers pinch.
  Console (body "table") centred at y = 0.51: near edge 0.36, far edge 0.66, top z = 0.755.
  Wall (body "wall") from y = 0.665.
  Start: case upright, back bottom edge at y = 0.48432.  Goal: rotated -35 deg about x about that edge: the
  lid's top back corner touches the wall (0.315 sin 35 = 0.18068). CoM 2.8 cm past the edge towards the wall. -->
<mujoco model="case_nowall">
  <include file="../../mjcf/mobile_xarm7.xml"/>
  <include file="../../mjcf/common/environment.xml"/>
  <worldbody>
    <frame pos="0 0.51 0">
      <include file="../../mjcf/common/console_table.xml"/>
    </frame>
    
    <body name="object" pos="0 0.40432 0.755">
      <freejoint name="object"/>
      <geom name="case_body" class="object" type="box" size="0.15 0.08 0.15" pos="0 0 0.15" mass="4.0" rgba="0.6 0.4 0.25 1"/>
      <geom name="case_lid" class="object" type="box" size="0.15 0.105 0.0075" pos="0 -0.025 0.3075" mass="0.5" rgba="0.5 0.3 0.2 1"/>
    </body>
  </worldbody>
  <keyframe>
    <!-- base_x, compliance_x, compliance_y, joint1..7, fingers (2), object x y z qw qx qy qz -->
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042  0 0.40432 0.755 1 0 0 0"/>
    <key name="goal"  qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042  0 0.41879 0.80089 0.953717 -0.300706 0 0"/>
  </keyframe>
</mujoco>
