<!--
  Mobile xArm7: compliant mobile base + UFACTORY xArm7 + simplified xArm Gripper.

  Every number cites its original source in brackets ([MEN], [ROS], [DOC-...], [paper]; the sources, with
  repository, commit and file, are listed in mjcf/README.md) or is marked ASSUMPTION with the reason;
  mjcf/README.md lists them all. Angles are radians. The robot stands at the world origin with the
  base's x along world x. Scenes <include> this file at the top of their <mujoco>.

  Kinematic chain (world -> tool):
    base_slide (slide base_x along world x, actuated: the wheeled base)
      compliance_frame_x (hinge compliance_x about x, at floor level: passive spring, paper's virtual joint)
        compliance_frame_y (hinge compliance_y about y, at floor level)
          base (chassis) -> link_base at z = 0.6 -> link1 .. link7 -> gripper (flange F/T site) -> tcp
-->
<mujoco model="mobile_xarm7">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast" timestep="0.002"/>

  <custom>
    <!-- Rated payload of the xArm7, [DOC-DIFF] "Payload 3.5 kg" (DOC-DIFF). The force QP caps |F_h| at payload*g. -->
    <numeric name="payload" data="3.5"/>
    <!-- Virtual-joint ranges from the paper (0.5 deg and 0.859 deg), [paper Sec. VI.A], in rad. -->
    <numeric name="compliance_range_x" data="0.0087266463"/>
    <numeric name="compliance_range_y" data="0.0149923783"/>
    <!-- Largest base_x motion per path step d_x (paper eq. 3). ASSUMPTION: 1 cm matches the 1 cm path resampling. -->
    <numeric name="base_step" data="0.01"/>
    <!-- TCP reach from the shoulder (J2 axis): [DOC-DIFF] CALC "J2 centre -> flange max 772 mm" + 172 mm TCP offset. -->
    <numeric name="tcp_reach" data="0.944"/>
    <!-- Gripper: stroke 0-84 mm and 30 N clamping force, [DOC-GRIP, DOC-UM] (DOC-GRIP). -->
    <numeric name="gripper_max_opening" data="0.084"/>
    <numeric name="gripper_grip_force" data="30"/>
  </custom>

  <default>
    <default class="robot">
      <!-- Robot geoms: contype 2 / conaffinity 1 collide with the environment and the object (contype 1,
           conaffinity 1) but never with each other (self-collision is not part of the method). -->
      <geom contype="2" conaffinity="1" group="0" rgba="0.85 0.85 0.88 1" density="0"/>
      <default class="visual_only">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
      <!-- [ROS xarm7.urdf.xacro, MEN]: URDF damping / friction, menagerie armature 0.1. -->
      <default class="size1">
        <joint damping="10" frictionloss="1" armature="0.1"/>
        <motor ctrlrange="-50 50" forcerange="-50 50"/>
      </default>
      <default class="size2">
        <joint damping="5" frictionloss="1" armature="0.1"/>
        <motor ctrlrange="-30 30" forcerange="-30 30"/>
      </default>
      <default class="size3">
        <joint damping="2" frictionloss="1" armature="0.1"/>
        <motor ctrlrange="-20 20" forcerange="-20 20"/>
      </default>
      <default class="finger">
        <joint type="slide" axis="0 1 0" range="0 0.042" damping="5" armature="0.01"/>
        <geom rgba="0.2 0.2 0.2 1"/>
        <!-- The pads: what holds the object. MuJoCo Menagerie's xArm pad boxes ([MEN hand.xml; ROS gripper meshes]: 30 x 4 x 19 mm) and
             their contact parameters ([MEN hand.xml; ROS gripper meshes] "Pad contact params (MEN)"): friction 0.6, the lower of
             Menagerie's two pads (0.7 / 0.6), so the grasp is not credited more than the worse pad holds;
             priority 1 so a pad-object contact takes the pad's friction, not the larger of the two; the
             stiff solref 0.004 1 / solimp 0.95 0.99 0.001, so 30 N presses the pad about 0.1 mm in.
             condim 3 on purpose: a pad face on an object face gives MuJoCo's box-box contact up to four
             points at the pad's corners, whose normal forces shift towards an edge under a tilting moment
             and whose tangential forces resist torsion at the corners' lever arms -- the pad's own limit
             surface, which the planner's grasp model (statics.py) uses too. Torsional or rolling
             friction per point (condim 4/6) would count that resistance twice. -->
        <default class="pad">
          <geom type="box" size="0.015 0.002 0.0095" friction="0.6 0.005 0.0001" condim="3" priority="1"
                solref="0.004 1" solimp="0.95 0.99 0.001" rgba="0.1 0.1 0.1 1"/>
        </default>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base_slide" childclass="robot">
      <!-- ASSUMPTION: +-1.6 m of travel covers every task's base motion; the real base is unconstrained. -->
      <joint name="base_x" type="slide" axis="1 0 0" range="-1.6 1.6" damping="200" armature="1"/>
      <!-- The slide carrier itself: a light, collision-free body (mass 1 kg so the tree is well posed). -->
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <body name="compliance_frame_x">
        <!-- Virtual compliance hinges at floor level under the base centre (paper Sec. IV.A, docs/design.md §4).
             Stiffness: the paper applied an unstated force to the TCP of the vertically posed arm and saw
             15 mm (x) / 25 mm (y). ASSUMPTION: that force was the rated payload weight, 3.5 kg * 9.80665 =
             34.32 N, applied horizontally at the TCP, so the hinge reaches its range under the largest load
             the arm is rated for. Levers L = d / theta ([paper Sec. VI.A] CALC): 1.719 m (x), 1.667 m (y).
               k_x = 34.32 * 1.719 / 0.0087266 = 6761 N m/rad
               k_y = 34.32 * 1.667 / 0.0149924 = 3816 N m/rad
             Damping: critical, c = 2 sqrt(k I), with I ~ 10.7 kg m^2 the whole robot's inertia about the
             floor pivot (30 kg chassis at 0.22 m + 13.7 kg arm at 0.8 m): c_x = 538, c_y = 404 N m s/rad. -->
        <joint name="compliance_x" type="hinge" axis="1 0 0" range="-0.0087266463 0.0087266463"
               stiffness="6761" damping="538" armature="0.1"/>
        <inertial pos="0 0 0" mass="0.1" diaginertia="0.001 0.001 0.001"/>
        <body name="compliance_frame_y">
          <joint name="compliance_y" type="hinge" axis="0 1 0" range="-0.0149923783 0.0149923783"
                 stiffness="3816" damping="404" armature="0.1"/>
          <body name="base">
            <!-- ASSUMPTION: Water2 chassis data are unpublished ([paper Sec. VI.A] "Not found"); a 0.25 m radius,
                 0.436 m tall cylinder of 30 kg, 1 cm above the floor (the wheels are not modelled). -->
            <geom name="base_chassis" type="cylinder" size="0.25 0.218" pos="0 0 0.228" mass="30"
                  rgba="0.3 0.3 0.32 1"/>
            <!-- ASSUMPTION: arm mounted at 0.6 m (the Water2's top-plate height is unpublished, [ROS, MEN] "make it a
                 model parameter"). Chosen from the paper's own numbers: its compliance measurement (15 mm at
                 0.5 deg, 25 mm at 0.859 deg, [paper Sec. VI.A]) puts the TCP of the vertically posed arm 1.67-1.72 m above
                 the floor, and at 0.6 m ours is there. The first choice, 0.446 m (the authors' WRS model),
                 leaves the arm about 15 cm short of that and cannot reach the top of the tatami flip: the
                 flip's grasped edge rises 82 cm above the 75.5 cm table, and IK missed it by 0.37-0.43 m at
                 0.446 m, by 0-0.07 m at 0.6 m. -->
            <body name="link_base" pos="0 0 0.6">
              <!-- [ROS link_inertial/xarm7_type7_HT_BR2.yaml = MEN] link_base inertial (URDF set xarm7_type7_HT_BR2). -->
              <inertial pos="-0.021131 -0.0016302 0.056488" mass="0.88556"
                        fullinertia="0.0030595 0.0037783 0.0020125 0.00012259 -0.00062705 0.00027023"/>
              <!-- [mesh extents of ROS meshes/xarm7/visual/*.stl] link_base extents: z 0..154.8 mm, radius 63 mm. -->
              <geom name="link_base_col" type="cylinder" size="0.063 0.0774" pos="0 0 0.0774"/>
              <body name="link1" pos="0 0 0.267">
                <inertial pos="-0.0002 0.02905 -0.01233" mass="2.382"
                          fullinertia="0.0056905 0.0049566 0.003316654 -1.579e-5 5.125e-6 -0.000873378"/>
                <joint name="joint1" class="size1" axis="0 0 1" range="-6.28319 6.28319"/>
                <!-- [mesh extents of ROS meshes/xarm7/visual/*.stl] link1: z -112..48 mm, y -57..75 mm. -->
                <geom name="link1_col" type="cylinder" size="0.048 0.06" pos="0 0 -0.052"/>
                <geom name="link1_motor" type="cylinder" size="0.048 0.065" pos="0 0.01 0" quat="0.70710678 0.70710678 0 0"/>
                <body name="link2" quat="0.70710678 -0.70710678 0 0">
                  <inertial pos="0.00022 -0.12856 0.01735" mass="1.869"
                            fullinertia="0.0095989 0.00382472 0.007565669 1.541e-6 5.56e-6 -0.00317156"/>
                  <joint name="joint2" class="size1" axis="0 0 1" range="-2.059 2.0944"/>
                  <!-- [mesh extents of ROS meshes/xarm7/visual/*.stl] link2: y -192..47 mm, z -42..119 mm: the upper arm towards J3 at y = -0.293. -->
                  <geom name="link2_col" type="capsule" fromto="0 -0.02 0.04 0 -0.2 0.04" size="0.045"/>
                  <body name="link3" pos="0 -0.293 0" quat="0.70710678 0.70710678 0 0">
                    <inertial pos="0.0466 -0.02463 -0.00768" mass="1.6383"
                              fullinertia="0.00310955 0.00264483 0.0026624 0.00030837 -0.00058453 0.000338893"/>
                    <joint name="joint3" class="size2" axis="0 0 1" range="-6.28319 6.28319"/>
                    <!-- [mesh extents of ROS meshes/xarm7/visual/*.stl] link3: x -42..95, y -67..69, z -101..43 mm. -->
                    <geom name="link3_col" type="capsule" fromto="0 0 -0.06 0 0 0" size="0.042"/>
                    <geom name="link3_elbow" type="capsule" fromto="0.0525 -0.03 0 0.0525 0.03 0" size="0.042"/>
                    <body name="link4" pos="0.0525 0 0" quat="0.70710678 0.70710678 0 0">
                      <inertial pos="0.07047 -0.11575 0.012" mass="1.7269"
                                fullinertia="0.005889 0.00359703 0.00543244 0.00137112 0.00088143 -0.001762155"/>
                      <joint name="joint4" class="size2" axis="0 0 1" range="-0.19198 3.927"/>
                      <!-- [mesh extents of ROS meshes/xarm7/visual/*.stl] link4: x -43..120, y -169..43 mm: the forearm towards J5. -->
                      <geom name="link4_col" type="capsule" fromto="0.0775 -0.06 0 0.0775 -0.17 0" size="0.042"/>
                      <geom name="link4_elbow" type="capsule" fromto="0 0 -0.01 0.06 -0.04 0" size="0.042"/>
                      <body name="link5" pos="0.0775 -0.3425 0" quat="0.70710678 0.70710678 0 0">
                        <inertial pos="-0.00032 0.01604 -0.026" mass="1.3203"
                                  fullinertia="0.00534665 0.0049779 0.0013624 1.5117e-5 -3.69e-7 -0.00022132"/>
                        <joint name="joint5" class="size2" axis="0 0 1" range="-6.28319 6.28319"/>
                        <!-- [mesh extents of ROS meshes/xarm7/visual/*.stl] link5: z -173..37.5 mm. -->
                        <geom name="link5_col" type="capsule" fromto="0 0 -0.13 0 0 0" size="0.042"/>
                        <body name="link6" quat="0.70710678 0.70710678 0 0">
                          <inertial pos="0.06469 0.03278 0.02141" mass="1.325"
                                    fullinertia="0.0014745 0.0019037 0.0023652 -0.000488 0.0002953 0.00014749"/>
                          <joint name="joint6" class="size3" axis="0 0 1" range="-1.69297 3.14159"/>
                          <!-- [mesh extents of ROS meshes/xarm7/visual/*.stl] link6: x -37.5..113.5, y -37.5..68.5 mm. -->
                          <geom name="link6_col" type="capsule" fromto="0 0 0 0.076 0 0" size="0.0375"/>
                          <body name="link7" pos="0.076 0.097 0" quat="0.70710678 -0.70710678 0 0">
                            <inertial pos="0 -0.00677 -0.01098" mass="0.17"
                                      fullinertia="9.3e-5 5.87e-5 0.000132 0 0 -3.6e-6"/>
                            <joint name="joint7" class="size3" axis="0 0 1" range="-6.28319 6.28319"/>
                            <!-- [mesh extents of ROS meshes/xarm7/visual/*.stl] link7: z -28..0 mm, radius 52 mm; the flange face is z = 0. -->
                            <geom name="link7_col" type="cylinder" size="0.0375 0.035" pos="0 0 -0.035"/>
                            <body name="gripper_base">
                              <!-- The F/T sensor sits on the flange face: it measures what link7 exerts on
                                   the gripper subtree (and, through it, on a held object). -->
                              <site name="ft_sensor" size="0.01" rgba="1 0.5 0 1"/>
                              <!-- [MEN hand.xml] gripper base 0.54156 kg + knuckles (2 x 0.033618 + 2 x 0.0230126),
                                   lumped, + 0.0506 kg so that the gripper weighs the spec's 0.802 kg ([DOC-GRIP, DOC-UM]);
                                   CoM from [MEN hand.xml]. -->
                              <inertial pos="-0.00065489 -0.0018497 0.048028" mass="0.7054"
                                        diaginertia="0.000471093 0.000332307 0.000254799"/>
                              <!-- [MEN hand.xml; ROS gripper meshes] gripper base mesh extent x +-37.5, y +-51.1, z -9..103.1 mm. -->
                              <geom name="gripper_palm" type="box" size="0.0375 0.0511 0.052" pos="0 0 0.051"/>
                              <!-- Simplified parallel gripper: the real linkage is a parallelogram, so the
                                   fingers translate ([ROS xarm_gripper.urdf.xacro, MEN hand.xml]). Each finger slides along the gripper's y; its
                                   joint value is the half-opening, 0..42 mm (stroke 0-84 mm, [DOC-GRIP, DOC-UM]). -->
                              <body name="left_finger" pos="0 0 0">
                                <joint name="left_finger" class="finger" axis="0 1 0"/>
                                <inertial pos="0 0.016 0.14" mass="0.048304" diaginertia="1.88e-5 1.75e-5 3.57e-6"/>
                                <!-- [MEN hand.xml; ROS gripper meshes]: finger 32 mm wide; MEN pad boxes 30 x 4 x 19 mm; fingertip ~174 mm. -->
                                <geom name="left_finger_link" class="finger" type="box" size="0.016 0.006 0.035" pos="0 0.012 0.138"/>
                                <geom name="left_pad" class="pad" pos="0 0.002 0.172"/>
                              </body>
                              <body name="right_finger" pos="0 0 0">
                                <joint name="right_finger" class="finger" axis="0 -1 0"/>
                                <inertial pos="0 -0.016 0.14" mass="0.048304" diaginertia="1.88e-5 1.75e-5 3.57e-6"/>
                                <geom name="right_finger_link" class="finger" type="box" size="0.016 0.006 0.035" pos="0 -0.012 0.138"/>
                                <geom name="right_pad" class="pad" pos="0 -0.002 0.172"/>
                              </body>
                              <!-- TCP: 172 mm from the flange along its z ([DOC-GRIP, DOC-UM] Studio default TCP offset). Its
                                   z is the approach direction, its y the finger-closing axis. -->
                              <site name="tcp" pos="0 0 0.172" size="0.006" rgba="0 1 0 1"/>
                            </body>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- The wheeled base holds its x like a stiff position servo. ASSUMPTION: 2e5 N/m, 2e4 N s/m. -->
    <position name="base_x" joint="base_x" kp="200000" kv="20000" ctrlrange="-1.6 1.6" forcerange="-2000 2000"/>
    <!-- Joint torque motors: force range = the joint torque limit, [ROS xarm7.urdf.xacro, MEN] (50, 50, 30, 30, 30, 20, 20 N m). -->
    <motor name="joint1" joint="joint1" class="size1"/>
    <motor name="joint2" joint="joint2" class="size1"/>
    <motor name="joint3" joint="joint3" class="size2"/>
    <motor name="joint4" joint="joint4" class="size2"/>
    <motor name="joint5" joint="joint5" class="size2"/>
    <motor name="joint6" joint="joint6" class="size3"/>
    <motor name="joint7" joint="joint7" class="size3"/>
    <!-- The gripper: one motor drives both fingers (the real one has one motor and a linkage, [MEN hand.xml]), a
         position servo on the opening (tendon "opening", m between the pads) whose force is limited to the
         30 N clamping force ([DOC-GRIP, DOC-UM]). The tendon's force acts on each finger joint with coefficient 1, so at
         the limit each pad presses with 30 N; commanding an opening smaller than the object keeps it at
         the limit, the way the real gripper squeezes what it holds. kp: 30 N at 3 mm of closing error. kv: 20 N s/m,
         with the finger joints' damping 0.66 of critical for the fingers' 29 g along the opening (2 x 58 g with
         armature, coupled). ASSUMPTION, sized for the 2 ms step: kv 100 (and anything over 25) made the free
         fingers chatter, the force flipping between -30 and +30 N every step at 0.47 m/s, stuck wherever they
         were; it hammered a released pipe into rolling (docs/design.md §9). -->
    <position name="gripper" tendon="opening" kp="10000" kv="20" ctrlrange="0 0.084" forcerange="-30 30"/>
  </actuator>

  <tendon>
    <fixed name="opening">
      <joint joint="left_finger" coef="1"/>
      <joint joint="right_finger" coef="1"/>
    </fixed>
  </tendon>

  <equality>
    <!-- The linkage couples the fingers: they open and close together ([MEN hand.xml], Menagerie's joint equality). -->
    <joint name="finger_coupling" joint1="left_finger" joint2="right_finger" solref="0.005 1"/>
  </equality>

  <sensor>
    <force name="hand_force" site="ft_sensor"/>
    <torque name="hand_torque" site="ft_sensor"/>
  </sensor>
</mujoco>
