<!-- Task 1 of the paper (Fig. 6, Table I): flip the tatami on the work table, keeping a long edge on it.
  DRAFT layout, being measured. -->
<mujoco model="tatami_flip">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="-0.12 1.34 0" quat="0.70710678 0 0 0.70710678">
      <include file="../common/work_table_pair.xml"/>
    </frame>
    <frame pos="-0.425 1.20 0.77" quat="0.70710678 0 0 0.70710678">
      <include file="../common/tatami.xml"/>
    </frame>
  </worldbody>

  <keyframe>
    <key name="start" qpos="-0.8 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            -0.425 1.20 0.77 0.70710678 0 0 0.70710678"/>
    <key name="goal" qpos="-0.8 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           0.425 1.20 0.77 0 0.70710678 0.70710678 0"/>
  </keyframe>
</mujoco>
