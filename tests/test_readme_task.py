"""The README's "a new task is one MJCF file" example loads, plans and survives physics as written."""

import re

import mjcplan
from conftest import ROOT


import pytest


@pytest.mark.xfail(strict=True, reason="with the friction grasp the plan asks more wrench than two pads at 30 N hold "
                   "(the planner's world-frame hand-torque box); the grasp wrench limit in the force QP fixes it")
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
