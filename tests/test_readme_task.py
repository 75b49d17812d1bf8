"""The README's "a new task is one MJCF file" example loads, plans and survives physics as written."""

import re

import mjcplan
from conftest import ROOT


def test_readme_example_task(tmp_path):
    readme = (ROOT / "README.md").read_text()
    xml = re.search(r"```xml\n(.*?)```", readme, re.S).group(1)
    # The example lives in mjcf/scenes/; written elsewhere, its relative includes point back there.
    xml = xml.replace('file="../', f'file="{ROOT}/mjcf/')
    path = tmp_path / "plank_pull.xml"
    path.write_text(xml)
    scene = mjcplan.load_scene(path)
    assert scene.object.mass == 3.0
    plan = mjcplan.plan(scene, seed=0, limits=mjcplan.RRTLimits(max_time=60))
    assert plan.success, plan.reason
    assert (plan.contact_counts > 0).all()  # the table carries the plank all the way
    report = mjcplan.replay(scene, plan)  # the friction grasp at 30 N
    assert report.ok, report.verdict
