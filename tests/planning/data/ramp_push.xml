<!-- Test scene (not a built-in task): push a box up a 12 degree ramp onto a 4 cm platform on the work table.
  The box (12 x 6 x 8 cm, 2.5 kg, 24.5 N) is pinched across its 6 cm width. Up the slope it leans on the ramp,
  at the top it goes over the ramp's upper edge onto the platform and ends flat on it. Pushed up the ramp
  with kinetic friction it needs m g (sin 12 + 0.5 cos 12) = 17.1 N along the slope from the hand.
  Planned in the default (dynamic, about 1.5 cm) crust, the path used to run up to 13 mm above the ramp,
  where nothing touches and the hand carries the whole box (26 N measured in the replay, joint 4 at 0.96
  of its limit); tests/planning/test_supports.py checks that the executed path touches a support at every
  step, and that the same box at 4 kg (more than the grip holds alone) plans at all.

  Layout (world frame, the table's top at z = 0.755):
  - the ramp: a 1 cm slab whose top face rises from the table at x = -0.12 to z = 0.795 at x = 0.068
    (0.04 / tan 12 = 18.8 cm of run), its lower end buried in the table top, its upper end meeting the
    platform's near top edge;
  - the platform: 4 cm high, from x = 0.068 to 0.40, across y = 0.40 to 0.70;
  - start: the box flat on the table at (-0.26, 0.55); goal: flat on the platform at (0.20, 0.55).
-->
<mujoco model="ramp_push">
  <include file="../../../mjcf/mobile_xarm7.xml"/>
  <include file="../../../mjcf/common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.77 0">
      <include file="../../../mjcf/common/work_table.xml"/>
    </frame>
    <body name="ramp">
      <geom name="ramp_slope" class="environment" type="box" size="0.12119 0.15 0.005"
            pos="-0.049322 0.55 0.764911" quat="0.9945219 0 -0.1045285 0"/>
      <geom name="ramp_platform" class="environment" type="box" size="0.165907 0.15 0.02"
            pos="0.234093 0.55 0.775"/>
    </body>
    <body name="object" pos="-0.26 0.55 0.795">
      <freejoint name="object"/>
      <geom name="box" class="object" type="box" size="0.06 0.03 0.04" mass="2.5" rgba="0.3 0.5 0.8 1"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            -0.26 0.55 0.795 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           0.2 0.55 0.835 1 0 0 0"/>
  </keyframe>
</mujoco>
