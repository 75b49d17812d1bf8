<!-- Task 1 of the paper (Fig. 6, Table I): flip the tatami on the work table, keeping a long edge on it.

  Layout: two of the paper's work tables side by side (../common/work_table_pair.xml), both with their 180 cm
  length along world y: a 180 x 148 cm top covering x in [-0.86, 0.62], y in [0.44, 2.24], the seam at
  x = -0.12 (table_top, the work table, is x > -0.12; table2_top x < -0.12). The robot stands at the
  tables' near short end (chassis rim at y = 0.25, tables from y = 0.44). The tatami lies along y, its near
  short edge at y = 0.38 (6 cm beyond the tables, so the lower finger gets under it) and its far one at
  y = 2.02 (22 cm short of the far end):
  - start: face up, x in [-0.835, -0.015] (centre -0.425), across the seam;
  - goal: upside down, x in [0.015, 0.835] (centre 0.425), all of its support on the work table: the start
    turned 180 deg about the world-y line x = 0, z = 0.77, i.e. rolled over its +x long edge, which lies
    on the work table over its whole 164 cm at x = -0.015..0.015, 10 cm from the seam.

  How it was found, and why:
  - Statics. With a point-like hand the CoM's projection must lie between the hand and the support. The
    first layout (tatami across one table, pivot edge supported over only 74 cm, hand at a short end)
    put the hand outside the supported span: ~6.6 N m of roll, 0 of 109 grasps held. With the whole pivot
    edge on the table any grasp on the free long edge works with a pure force (the support concentrates at
    the pivot point mirror-opposite the hand). So the pivot edge and the tables run the same way.
  - Reach. The base slides along x only. A pivot edge along x would sweep the hand 1.64 m along y; along
    y, the hand's semicircle lies in the x-z plane, the base follows it, and its distance from the robot in
    y stays fixed. The grasped edge rises to 0.755 + 0.82 = 1.575 m when the tatami stands vertical, and the
    arm reaches that with a horizontal approach along +y for TCP y ~ 0.35-0.45 m, not with the approach
    pointing down. So the grasp is at the near end of the free long edge, approaching along +y into the
    near short edge; the planned TCP stays at y = 0.42-0.49 and rises to z = 1.60.
  - Why two tables. Rolling over a long edge moves the tatami 82 + 3 = 85 cm across, but one table is
    74 cm wide that way: start and goal cannot both rest with their CoM over it. Sliding the pivot edge
    the missing 11 cm (plus margins) is infeasible with this grasp, because it would need a twist the hand
    cannot give. Kinetic friction along x at the edge, with the normal forces balancing the weight's
    moment about the hand, twists the tatami about the vertical by mu W (y_CoM - y_hand) =
    0.5 x 24.5 N x 0.8 m = 9.8 N m, whatever the hand lifts. The pads give about 1.1 N m. The force QP (tatami
    standing on its edge at 20-90 deg, kinetic friction along +-x) is infeasible at every tilt, with the
    grasp model and even with the paper's point force. Pushing it flat is no better (same lever). A second
    table of the same kind beside the first holds the start; the flip itself pivots on the work table.
  - Measured (commit of this header; python -m benchmarks.grasp_feasibility --scenes tatami_flip):
    355 grasps annotated, 74 candidates feasible at start and goal; 74 with point force / 21 with the grasp
    limit feasible at start, goal and all three probes. plan(thickness="dynamic", seed=s) succeeds for
    s = 0-4 with the first grasp (#80: near-corner, approach 30 deg off +y, depth 47 mm), 0.6-1.1 s once
    the grasps are filtered (3.0 s for seed 0 including the ~2 s filtering). Friction replay OK for all five
    (peak joint2 0.94-0.96, in-hand slip 1.1-1.3 mm / 1.0-2.8 deg, 0.6-0.9 cm from the goal after release).
    Seed 0, mjcplan run: with the table OK (peak 0.95 of joint2's, hand 18.3 N, slip 1.3 mm / 1.8 deg);
    without it (weld) joint2 1.09x, joint3 1.17x, joint4 1.24x, joint6 1.28x, joint7 1.15x.
  - Dynamic thickness along the path: 1.39-2.80 cm (seed 0; 2.63-2.80 cm at the top for seeds 0-4). The paper's
    2.60-3.35 cm cannot be met here. With our compliance model the thickness is about 1.7 cm per metre of
    TCP height plus a little per metre of lateral offset, and the tatami starts flat at table height (TCP at
    0.77 m), so the path starts at 1.39 cm and only the raised part, with the TCP near 1.6 m, reaches the
    paper's range.

  The robot part of `start` is the shared default arm posture, with the base at x = -0.8 beside the start's
  grasp. The start IK solution of grasp #80 as the keyframe (it seeds IK) was tried: the plan then needed
  four grasps and 7.7 s.
-->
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
    <!-- qpos: base_x, compliance_x, compliance_y, joint1..7, left/right finger, object (x y z qw qx qy qz). -->
    <key name="start" qpos="-0.8 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            -0.425 1.20 0.77 0.70710678 0 0 0.70710678"/>
    <key name="goal" qpos="-0.8 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           0.425 1.20 0.77 0 0.70710678 0.70710678 0"/>
  </keyframe>
</mujoco>
