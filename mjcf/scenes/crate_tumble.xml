<!-- Example (tumbling): tumble the crate 90 deg about its +x bottom edge on the work table, from standing on
  its bottom to lying on its +x end, the open top then facing +x. The crate (4.15 kg, 40.7 N) is heavier
  than the payload (34.3 N): the edge it tumbles on stays on the table and carries most of the weight.

  Layout:
  - the work table's 180 cm length along world x, centre (0, 0.77): near long edge at y = 0.40;
  - start: the crate upright, the centre of its bottom at (-0.2, 0.6, 0.755): its +x bottom edge is the
    line x = 0, z = 0.755;
  - goal: turned +90 deg about world y about that edge: the bottom's centre at (0, 0.6, 0.955).
-->
<mujoco model="crate_tumble">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.77 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <frame pos="-0.2 0.6 0.755">
      <include file="../common/crate.xml"/>
    </frame>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            -0.2 0.6 0.755 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           0 0.6 0.955 0.70710678 0 0.70710678 0"/>
  </keyframe>
</mujoco>
