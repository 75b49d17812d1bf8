<!-- Test scene: a 1 kg bar (40 x 3 x 3 cm) on a pedestal beside the robot, for the grasp tests of
  tests/envs/test_grasp_physics.py: the hand lifts it 3 cm off the pedestal and holds it in the air, so only
  the fingers carry it. -->
<mujoco model="held_bar">
  <include file="../../mjcf/mobile_xarm7.xml"/>
  <include file="../../mjcf/common/environment.xml"/>

  <worldbody>
    <body name="pedestal" pos="0 0.55 0.3">
      <geom name="pedestal" class="environment" type="box" size="0.04 0.04 0.3"/>
    </body>
    <body name="object" pos="0 0.55 0.615">
      <freejoint name="object"/>
      <geom name="bar" class="object" type="box" size="0.2 0.015 0.015" mass="1"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 0 -0.3 0 1.2 0 1.5 0 0.042 0.042  0 0.55 0.615 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 0 -0.3 0 1.2 0 1.5 0 0.042 0.042  0 0.55 0.645 1 0 0 0"/>
  </keyframe>
</mujoco>
