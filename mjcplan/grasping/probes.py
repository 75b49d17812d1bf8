"""Probe poses along the start-to-goal motion and the least hand force a grasp needs there: the
*lever* term of the grasp score (:mod:`mjcplan.grasping.ranking`)."""

from __future__ import annotations

import numpy as np

from mjcplan.contact.compliance import dynamic_thickness
from mjcplan.contact.contacts import slip_directions
from mjcplan.contact.crust import classify
from mjcplan.contact.statics import min_hand_force
from mjcplan.grasping.grasps import Grasp
from mjcplan.scene import Scene


def least_hand_force(scene: Scene, grasp: Grasp, pose: np.ndarray, next_pose: np.ndarray | None = None,
                     grip_margin: float = 1.0) -> float:
    """The least hand force at ``pose``; with ``next_pose`` the contacts that slide on the way there have
    kinetic friction (what the grip must overcome when the object is pushed along its support); the grip
    at ``grip_margin`` of its force."""
    tcp = grasp.tcp_position(pose)
    thickness = max(dynamic_thickness(scene, tcp), 1e-3)
    state = classify(scene, pose, thickness)
    directions = None if next_pose is None else slip_directions(pose, next_pose, state.contacts)
    result = min_hand_force(scene, pose, state.contacts, grasp_in_object=grasp.tcp_in_object, grasp_width=grasp.width,
                            grasp_depth=grasp.depth, sliding_directions=directions, grip_margin=grip_margin)
    return result.hand_force_norm if result.feasible else np.inf


PROBE_STEP = 0.01  # fraction of the start -> goal motion that gives a probe its direction of motion


def probe_motions(scene: Scene, fractions=(0.1, 0.5, 0.9), thickness: float = 0.01) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each probe pose of :func:`probe_poses` and where it goes next: moved by the step of the screw
    motion from ``f`` to ``f + PROBE_STEP`` (its slip direction for kinetic friction)."""
    here = probe_poses(scene, fractions, thickness)
    ahead = probe_poses(scene, tuple(f + PROBE_STEP for f in fractions), thickness)
    return list(zip(here, ahead))


def _lower_onto_environment(scene: Scene, pose: np.ndarray, thickness: float) -> tuple[np.ndarray, float]:
    """Shift ``pose`` vertically until it rests in the crust; return it and the shift (bisection)."""
    low, high = -0.5, 0.5  # collision below, free above
    for _ in range(40):
        mid = 0.5 * (low + high)
        shifted = pose.copy()
        shifted[2] += mid
        if classify(scene, shifted, thickness).status == "free":
            high = mid
        else:
            low = mid
    shift = high - 0.5 * thickness  # from the free side of the boundary into the middle of the crust
    shifted = pose.copy()
    shifted[2] += shift
    return shifted, shift


def probe_poses(scene: Scene, fractions=(0.1, 0.5, 0.9), thickness: float = 0.01) -> list[np.ndarray]:
    """Poses at ``fractions`` of the screw motion start -> goal, lowered onto the environment. For a turn of more than 150° both senses are tried and the one that needs the
    smaller vertical correction is kept (a tatami flipped the wrong way round would go into the table)."""
    from mjcplan.poses import rotation_angle, screw_interpolate

    senses = (False, True) if rotation_angle(scene.start_pose, scene.goal_pose) > np.radians(150) else (False,)
    probes = []
    for f in fractions:
        options = [_lower_onto_environment(scene, screw_interpolate(scene.start_pose, scene.goal_pose, f, long_way=lw), thickness) for lw in senses]
        probes.append(min(options, key=lambda option: abs(option[1]))[0])
    return probes

