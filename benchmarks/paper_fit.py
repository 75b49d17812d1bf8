"""The sweep that chose the paper's planner (``mjcplan.planning.samplers.PAPER_SAMPLER`` and ``PAPER_RRT``).

    python -m benchmarks.paper_fit SETTING [SETTING ...] [--seeds 5] [--tasks ...] [--thicknesses ...]

Each setting is a sampler configuration (``UniformSampler.around``'s margin, orientation mode and spread)
and RRTSettings overrides (steering is straight-line in every one: the paper's is a plain RRT; ``full_*`` extend
every sample all the way, as the authors' WRS does: ``extend="full"`` in :mod:`mjcplan.planning.rrt`). A trial is
Table I's (``benchmarks.thickness_table``: the best grasp's object-motion RRT, the paper's static force QP
and limits), with the setting in place of :data:`~mjcplan.planning.samplers.PAPER_SAMPLER` / ``PAPER_RRT``, and the
rejection counts of the RRT by kind (what the diagnosis reads). Rows go to ``results/paper_fit.jsonl``.
"""

from __future__ import annotations

import argparse
import json
import re
import time
from collections import Counter
from contextlib import contextmanager
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SO3 = {"margin": 0.3, "orientation": "so3", "spread": 0.0}
SINGLE = {"bidirectional": False, "goal_bias": 0.3}  # WRS's RRT: one tree, rand_rate 70 (30 % goal)
FULL = {**SINGLE, "extend": "full"}
# Edge resolutions just over the 3 cm / 6 deg step: an edge's only checked pose is its end (WRS's extension points).
NODES_ONLY = {"edge_translation_resolution": 0.0301, "edge_rotation_resolution": float(np.radians(6.01))}
ONE_STEP_GOAL = {"goal_translation_tolerance": 0.03, "goal_rotation_tolerance": float(np.radians(6.0))}


def _axis(margin, spread_deg):
    return {"margin": margin, "orientation": "axis", "spread": float(np.radians(spread_deg))}


SETTINGS = {
    "so3_m0.3": (SO3, {}),  # before this sweep: uniform SO(3), the 0.3 m box, RRT-Connect
    "so3_m0.6": ({**SO3, "margin": 0.6}, {}),
    "axis_m0.6_s0": (_axis(0.6, 0), {}),
    "axis_m0.6_s10": (_axis(0.6, 10), {}),
    "axis_m0.6_s20": (_axis(0.6, 20), {}),
    "axis_m0.6_s40": (_axis(0.6, 40), {}),
    "axis_m0.6_s70": (_axis(0.6, 70), {}),
    "single_axis_m0.6_s10": (_axis(0.6, 10), SINGLE),
    "single_axis_m0.6_s20": (_axis(0.6, 20), SINGLE),
    "single_axis_m0.6_s40": (_axis(0.6, 40), SINGLE),
    "single_axis_m0.6_s70": (_axis(0.6, 70), SINGLE),
    "single_axis_m0.6_s110": (_axis(0.6, 110), SINGLE),
    "single_axis_m0.6_s140": (_axis(0.6, 140), SINGLE),
    # A plain RRT: one step towards the goal too (connect 1), as towards any sample.
    "rrt_axis_m0.6_s40": (_axis(0.6, 40), {**SINGLE, "connect": 1}),
    "rrt_axis_m0.6_s40_gb0.1": (_axis(0.6, 40), {**SINGLE, "connect": 1, "goal_bias": 0.1}),
    "single_axis_m0.6_s10_big": (_axis(0.6, 10), {**SINGLE, "max_translation_step": 0.06,
                                                  "max_rotation_step": float(np.radians(12.0))}),
    # WRS's extension: every sample followed all the way, each new node trying the goal.
    "full_axis_m0.6_s70": (_axis(0.6, 70), FULL),
    "full_axis_m0.6_s40": (_axis(0.6, 40), FULL),
    "full_so3_m0.6": ({**SO3, "margin": 0.6}, FULL),  # WRS's rand_conf: uniform over the whole space
    "full_so3_m1.0": ({**SO3, "margin": 1.0}, FULL),
    "full_axis_m1.0_s70": (_axis(1.0, 70), FULL),
    "full_axis_m0.6_s110": (_axis(0.6, 110), FULL),
    "full_axis_m0.6_s140": (_axis(0.6, 140), FULL),
    "full_axis_m0.6_s180": (_axis(0.6, 180), FULL),
    "full_axis_m0.6_s110_gb0.1": (_axis(0.6, 110), {**FULL, "goal_bias": 0.1}),  # a 10 % goal sample, not WRS's 30 %
    "full_axis_m0.6_s110_big": (_axis(0.6, 110), {**FULL, "max_translation_step": 0.06,
                                                  "max_rotation_step": float(np.radians(12.0))}),
    # ... with WRS's goal rule: a node within one extension step of the goal (3 cm and 6 deg here).
    "full_axis_m0.6_s70_tol1": (_axis(0.6, 70), {**FULL, **ONE_STEP_GOAL}),
    "full_axis_m0.6_s40_tol1": (_axis(0.6, 40), {**FULL, **ONE_STEP_GOAL}),
    # ... checking only the extension points, as WRS does (an edge of one step has no pose between its ends).
    "full_nodes_axis_m0.6_s70": (_axis(0.6, 70), {**FULL, **NODES_ONLY}),
    "full_nodes_so3_m0.6": ({**SO3, "margin": 0.6}, {**FULL, **NODES_ONLY}),
}


@contextmanager
def paper_configuration(sampler: dict, rrt: dict):
    """``samplers.PAPER_SAMPLER`` / ``PAPER_RRT`` replaced for the duration (restored after)."""
    from mjcplan.planning import samplers

    saved = dict(samplers.PAPER_SAMPLER), dict(samplers.PAPER_RRT)
    samplers.PAPER_SAMPLER.clear()
    samplers.PAPER_SAMPLER.update(sampler)
    samplers.PAPER_RRT.clear()
    samplers.PAPER_RRT.update({"steer": "linear", **rrt})
    try:
        yield
    finally:
        for target, values in zip((samplers.PAPER_SAMPLER, samplers.PAPER_RRT), saved):
            target.clear()
            target.update(values)


def trial(task: str, thickness: str, seed: int) -> dict:
    """Table I's trial for the uniform sampler, with the RRT's rejections by kind."""
    import mjcplan
    from mjcplan.planning.pipeline import plan_object_motion, scene_candidates
    from mjcplan.planning.request import PlanningRequest
    from mjcplan.scene import shared_scene

    scene = shared_scene(task)
    candidate = scene_candidates(scene)[0]
    value = thickness if thickness == "dynamic" else float(thickness)
    limits = mjcplan.RRTLimits()
    start = time.perf_counter()
    request = PlanningRequest(value, "uniform", "static", limits)
    result, _ = plan_object_motion(scene, candidate, request, np.random.default_rng(seed), limits.max_time)
    kinds = Counter()
    for reason, count in result.rejections.items():
        kinds[re.sub(r"\s*\(.*", "", str(reason))] += count
    return {"task": task, "thickness": thickness, "seed": seed, "success": bool(result.success),
            "time": result.time_search + result.time_smoothing, "wall_time": time.perf_counter() - start,
            "iterations": result.iterations, "nodes": result.nodes, "rejections": dict(kinds.most_common())}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("settings", nargs="+", choices=sorted(SETTINGS))
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--tasks", nargs="+", default=["tatami_flip", "tatami_unload"])
    parser.add_argument("--thicknesses", nargs="+", default=["0.005", "0.015", "0.03", "dynamic"])
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "paper_fit.jsonl"))
    args = parser.parse_args(argv)
    with open(args.out, "a") as out:
        for name in args.settings:
            with paper_configuration(*SETTINGS[name]):
                for task in args.tasks:
                    for thickness in args.thicknesses:
                        for seed in range(args.seeds):
                            row = {"setting": name, **trial(task, thickness, seed)}
                            out.write(json.dumps(row) + "\n")
                            out.flush()
                            print(f"{name} {task} {thickness} seed {seed}: {'ok' if row['success'] else 'failed'} "
                                  f"{row['time']:.2f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
