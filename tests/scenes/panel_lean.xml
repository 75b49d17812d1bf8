<mujoco model="panel_lean">
  <!-- Test scene: a 5 kg panel (30 x 4 x 50 cm) standing on the table, to be tilted 20 deg about its far bottom
  edge until it leans on the wall (tests/envs/test_backoff.py). Its grasp pinches the panel's side edge from
  below at 60 deg: a back-off along the approach axis puts link 6 into the table, and the joint-space back-off
  of earlier versions swung a pad onto the panel's face, where it pressed with 11 N through the rest. -->
  <include file="../../mjcf/mobile_xarm7.xml"/>
  <include file="../../mjcf/common/environment.xml"/>
  <worldbody>
    <frame pos="0 0.8 0"><include file="../../mjcf/common/work_table.xml"/></frame>
    <geom name="wall" class="environment" type="box" size="0.5 0.02 0.35" pos="-0.4 0.9110 1.1050"/>
    <body name="object" pos="-0.4 0.7 1.005" quat="1 0 0 0">
      <freejoint/>
      <geom class="object" type="box" size="0.15 0.02 0.25" mass="5.0"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042  -0.4 0.7 1.005 1 0 0 0"/>
    <key name="goal"  qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042  -0.4 0.786711 0.996764 0.984808 -0.173648 -0 -0"/>
  </keyframe>
</mujoco>
