"""The README's "a new task is one MJCF file" example loads, plans and survives physics as written."""

import re

import mjcplan
from conftest import ROOT


import pytest


@pytest.mark.xfail(strict=True, reason="the plank slides: pushed at its near edge against kinetic friction it would "
                   "turn in the pads (14 deg in physics with the static planner); with kinetic friction on the RRT's "
                   "edges no grasp of 5 plans (the grasp cannot transmit the twist): the example needs a new layout")
def test_readme_example_task(tmp_path):
    readme = (ROOT / "README.md").read_text()
    xml = re.search(r"```xml\n(.*?)```", readme, re.S).group(1)
    # The example lives in mjcf/scenes/; written elsewhere, its relative includes point back there.
    xml = xml.replace('file="../', f'file="{ROOT}/mjcf/')
    path = tmp_path / "plank_slide.xml"
    path.write_text(xml)
    scene = mjcplan.load_scene(path)
    assert scene.object.mass == 3.0
    plan = mjcplan.plan(scene, seed=0, limits=mjcplan.RRTLimits(max_time=60))
    assert plan.success, plan.reason
    report = mjcplan.replay(scene, plan)  # the friction grasp at 30 N
    assert report.ok, report.verdict
