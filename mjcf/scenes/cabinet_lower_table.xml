<!-- Cabinet task 1 of the paper (Fig. 10a): move the cabinet from the work table down onto a lower table
  beside it. The cabinet (54 N) is heavier than the payload (34.3 N): it can never be lifted free.

  Layout (the paper gives no dimensions for the lower table; chosen so the task fits this robot with the
  real grasp, two pads squeezed at 30 N):
  - the work table's 180 cm length along world x, centre (0, 0.77): near long edge at y = 0.40, +x short
    edge at x = 0.9;
  - the lower table, 60 x 74 x 72.5 cm, flush against the work table's +x short edge: a 3 cm step;
  - start: the cabinet lies on its back (open face up, bottom panel towards +x) on the work table,
    overhanging its edge by 9 cm (its centre of mass 5.5 cm inside), centre (0.845, 0.615, 0.9);
  - goal: it stands on the lower table, open face towards +x, its back 8.5 cm beyond the edge, centre
    (1.1299, 0.615, 0.87): where tipping it over the work table's edge until its back/bottom edge lands on
    the lower table (19.5 deg), then rolling it over that edge (the other 70.5 deg), puts it. Neither
    support slides: the tables carry the weight and the hand only guides the roll.

  How it was found (seed 0, the default planner: kinetic friction on the RRT's edges; replay with the
  friction grasp):
  - the first layout (standing, open face to the robot, slid 65 cm along the work table and down a 20 cm
    step) has no kinetic plan: sliding 54 N at mu 0.5 takes ~27 N through the pads, and the only edges the
    pads can pinch (the open face's rims) are 14.5 cm off the friction's line, a yaw of ~3.9 N m against
    the pads' ~0.62 N m of torsion. Standing with the open face trailing, pinched at the top panel's rim on
    the friction's line, a push at the top of the 29 cm depth tips it (27 N x 0.29 m = the restoring
    54 N x 0.145 m): no plan in 60 s (4 grasps tried).
  - so no sliding: the cabinet is tipped across the step. The tip over the work table's corner must end
    (the back/bottom edge on the lower table) before the corner's contact, on the tilting back panel,
    leaves its friction cone (about 26 deg at mu 0.5): a single pivot (overhang = step) cannot work.
  - lying on its side (open face to the robot, as cabinet_upright): the RRT's path hovers up to 2 cm in the
    crust and no settled pose touches a support: no plan for step / overhang 5/12 cm (seeds 0, 1) or 3/8 cm
    (seeds 0-2).
  - lying on its back: step / overhang 10/14 cm (tip 45 deg), 5/14, 4/13, 6/12, 4/12, 5/11, 3.5/10.5 cm:
    no plan for seeds 0-2 (settled steps without a balance where the back/bottom edge lands and after);
    6/13: 2 of 3 seeds; 5/12: 3 of 3, but the grasp chosen pinches the near side panel (pad normal along
    the roll axis), the roll loads the pads' torsion and the cabinet turned 3.0 deg in the hand (limit 3;
    seeds 0 and 1 over it); 3/9 cm: 3 of 3 seeds, grasps on the trailing rim (pads across the roll axis),
    1.0 deg and 3.7-3.9 mm in the hand, 16.7-23.0 N.
-->
<mujoco model="cabinet_lower_table">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.77 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <body name="lower_table" pos="1.2 0.77 0">
      <geom name="lower_table_top" class="environment" type="box" size="0.3 0.37 0.0125" pos="0 0 0.7125"/>
      <geom name="lower_table_leg1" class="environment" type="box" size="0.025 0.025 0.35" pos="0.225 0.295 0.35"/>
      <geom name="lower_table_leg2" class="environment" type="box" size="0.025 0.025 0.35" pos="-0.225 0.295 0.35"/>
      <geom name="lower_table_leg3" class="environment" type="box" size="0.025 0.025 0.35" pos="0.225 -0.295 0.35"/>
      <geom name="lower_table_leg4" class="environment" type="box" size="0.025 0.025 0.35" pos="-0.225 -0.295 0.35"/>
    </body>
    <!-- on its back: turned +90 deg about world z (open face to +x), then -90 deg about world y -->
    <frame pos="0.845 0.615 0.9" quat="0.5 -0.5 -0.5 0.5">
      <include file="../common/cabinet.xml"/>
    </frame>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            0.845 0.615 0.9 0.5 -0.5 -0.5 0.5"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           1.1299 0.615 0.87 0.70710678 0 0 0.70710678"/>
  </keyframe>
</mujoco>
