<!-- Shared environment defaults, assets and the floor. Included by every scene after the robot. -->
<mujoco>
  <default>
    <!-- Environment and object geoms collide with each other and with the robot (contype 2, conaffinity 1).
         Friction 0.5: the planner's default friction coefficient (docs/design.md §5), so physics and plan agree. -->
    <default class="environment">
      <geom contype="1" conaffinity="1" friction="0.5 0.005 0.0001" rgba="0.72 0.6 0.45 1"/>
    </default>
    <default class="object">
      <geom contype="1" conaffinity="1" friction="0.5 0.005 0.0001" condim="4"/>
      <!-- The cabinet's plywood panels, see cabinet.xml. -->
      <default class="panel">
        <geom type="box" density="636.42" rgba="0.82 0.66 0.45 1"/>
      </default>
    </default>
  </default>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="-120" elevation="-25" offwidth="1280" offheight="960"/>
  </visual>
  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.4 0.55 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.25 0.28 0.3" rgb2="0.2 0.23 0.26"
             markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
  </asset>
  <worldbody>
    <light pos="0 0 3.5" dir="0 0 -1" directional="true"/>
    <geom name="floor" class="environment" type="plane" size="0 0 0.05" material="groundplane"/>
  </worldbody>
</mujoco>
