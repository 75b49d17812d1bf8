<!-- Example (pushing): slide the crate 40 cm along the work table by the rim of one of its end walls.
  The crate (4.15 kg, 40.7 N) is heavier than the payload (34.3 N): the table carries its weight and the
  hand only overcomes the table's kinetic friction (0.5 x 40.7 N = 20 N).

  Layout:
  - the work table's 180 cm length along world x, centre (0, 0.77): near long edge at y = 0.40;
  - start: the crate upright, its centre line at y = 0.60, x = -0.30; goal: the same crate at x = 0.10.
  How it was found: held on an end wall's rim near the crate's centre line, the hand pulls (or pushes)
  along the line of the friction's resultant, so the pads need little twist about the vertical (the
  README's first plank, pushed at its side, needed more twist than two pads at 30 N hold). The planner
  picks the leading (+x) end's rim, 5 cm off the centre line: it pulls. With 18 mm walls (4.9 kg) the
  replay passed with 4.7 mm of the 5 mm slip allowance; with 15 mm walls (common/crate.xml) 4.3 mm, most
  of it already there when the fingers close (the compliant base sags under the arm reaching 0.6 m out).
-->
<mujoco model="crate_push">
  <include file="../mobile_xarm7.xml"/>
  <include file="../common/environment.xml"/>

  <worldbody>
    <frame pos="0 0.77 0">
      <include file="../common/work_table.xml"/>
    </frame>
    <frame pos="-0.3 0.6 0.755">
      <include file="../common/crate.xml"/>
    </frame>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                            -0.3 0.6 0.755 1 0 0 0"/>
    <key name="goal" qpos="0 0 0 1.5708 -0.5 0 0.8 0 1.3 0 0.042 0.042
                           0.1 0.6 0.755 1 0 0 0"/>
  </keyframe>
</mujoco>
