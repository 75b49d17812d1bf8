"""Does the object stay where it rests when nudged? A goal the object only balances at, or rolls away from,
is met in planning but lost at release: the hand lets go and backs off, and any push sends it on.

:func:`nudge` lets the object settle at a pose alone in the environment (the robot removed, the scene's own
physics, as ``mjcplan check``'s "at rest by itself"), then gives it a small push, ``NUDGE_SPEED`` along each
horizontal world direction and a turn about the vertical through its centre of mass whose fastest point moves
as fast, and watches it for ``WATCH_TIME``. What it measures is geometry, not the object's frame: the speed of
the object's fastest point (a vertex of its convex hull), and how far it ends from where it rested by the scene's own goal measure
(:meth:`mjcplan.goals.GoalTolerance.errors`: at the centre of mass, less any turn about the symmetry axis).

A stable rest stops within a few milliseconds of friction (0.5 g decelerates 3 cm/s in 6 ms). :func:`rest_warning`
calls a rest **neutral** when a nudged object still moves at ``STILL_MOVING`` of the push after ``WATCH_TIME``
and has gone on by more than ``STILL_MOVING`` of the push's distance (a cylinder lying on a table rolls on; an
object that only rocks in a hollow does not go on), and **marginal** when a push this small leaves it beyond the
goal's tolerance (it tips over). Either is a warning (the task may still be planned), one sentence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mjcplan.contact.crust import planning_spec
from mjcplan.scene import Scene

NUDGE_SPEED = 0.03  # m/s, the push: what a finger's back-off or a table's knock gives
SETTLE_TIME = 0.2  # s alone before the push
WATCH_TIME = 1.0  # s after it
STILL_MOVING = 0.25  # of the push's speed (and of its distance over WATCH_TIME)
DIRECTIONS = {"+x": (1.0, 0.0), "-x": (-1.0, 0.0), "+y": (0.0, 1.0), "-y": (0.0, -1.0)}
TURN = "turn"  # the push about the vertical


@dataclass(frozen=True)
class Nudge:
    """One push and what followed (``direction``: "+x", "-x", "+y", "-y" or "turn")."""

    direction: str
    speed_after: float  # m/s, the fastest point of the object at most, WATCH_TIME after the push
    moved: float  # m, the centre of mass from where it rested
    turned: float  # rad, from where it rested (less any turn about the goal's symmetry axis)

    @property
    def keeps_moving(self) -> bool:
        return bool(self.speed_after > STILL_MOVING * NUDGE_SPEED and self.moved > STILL_MOVING * NUDGE_SPEED * WATCH_TIME)


def _fastest_point(model: mujoco.MjModel, data: mujoco.MjData, body: int, hull: np.ndarray) -> float:
    """m/s, the fastest of the object's convex hull vertices (``hull``, object frame): the speed of a rigid
    body's points is convex in the point, so the fastest point of the object is one of them."""
    velocity = np.zeros(6)  # (angular, linear) at the centre of mass (mjOBJ_BODY: the inertial frame), world axes
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, body, velocity, 0)
    arms = hull @ data.xmat[body].reshape(3, 3).T + data.xpos[body] - data.xipos[body]
    return float(np.max(np.linalg.norm(velocity[3:] + np.cross(velocity[:3], arms), axis=1)))


def nudge(scene: Scene, pose: np.ndarray, speed: float = NUDGE_SPEED) -> tuple[Nudge, ...]:
    """The object settled at ``pose`` alone, pushed each way in turn (the module docstring)."""
    model = planning_spec(scene).compile()
    data = mujoco.MjData(model)
    body = model.body("object").id
    adr = int(model.jnt_qposadr[model.body_jntadr[body]])
    dof = int(model.jnt_dofadr[model.body_jntadr[body]])
    com = scene.object.com
    hull = np.asarray(scene.object.mesh.convex_hull.vertices)
    reach = float(np.max(np.linalg.norm(hull - com, axis=1)))
    mujoco.mj_resetData(model, data)
    data.qpos[adr : adr + 7] = pose
    mujoco.mj_forward(model, data)
    for _ in range(int(round(SETTLE_TIME / model.opt.timestep))):
        mujoco.mj_step(model, data)
    rested_qpos, rested_qvel = data.qpos.copy(), data.qvel.copy()
    rested = data.qpos[adr : adr + 7].copy()
    results = []
    for name in (*DIRECTIONS, TURN):
        data.qpos[:], data.qvel[:] = rested_qpos, rested_qvel
        data.time = 0.0
        if name == TURN:  # about the vertical through the centre of mass, in the free joint's local frame
            rot = data.xmat[body].reshape(3, 3)
            omega_world = np.array([0.0, 0.0, speed / max(reach, 1e-6)])
            data.qvel[dof + 3 : dof + 6] = rot.T @ omega_world
            data.qvel[dof : dof + 3] = -np.cross(omega_world, data.xipos[body] - data.xpos[body])
        else:
            dx, dy = DIRECTIONS[name]
            data.qvel[dof : dof + 3] = [speed * dx, speed * dy, 0.0]
        for _ in range(int(round(WATCH_TIME / model.opt.timestep))):
            mujoco.mj_step(model, data)
        end = data.qpos[adr : adr + 7].copy()
        if not np.all(np.isfinite(end)):
            results.append(Nudge(name, math.inf, math.inf, math.inf))
            continue
        moved, turned = scene.goal_tolerance.errors(end, rested, com)
        results.append(Nudge(name, _fastest_point(model, data, body, hull), moved, turned))
    return tuple(results)


def rest_warning(scene: Scene, pose: np.ndarray, name: str = "goal") -> str:
    """"" when the object rests stably at ``pose``, else one sentence: neutral (it goes on) or marginal (it tips)."""
    pushes = nudge(scene, pose)
    speed_cm = NUDGE_SPEED * 100
    rolling = [p for p in pushes if p.keeps_moving]
    if rolling:
        worst = max(rolling, key=lambda p: p.moved)
        return (f"the {name} is a neutral rest: nudged at {speed_cm:.0f} cm/s ({worst.direction}) alone, the object still "
                f"moves at {worst.speed_after * 100:.1f} cm/s after {WATCH_TIME:g} s and has gone {worst.moved * 100:.1f} cm "
                f"(it rolls or slides on): after release it may not stay at the {name}; rest it against a stop or in a hollow")
    tolerance = scene.goal_tolerance
    tipped = [p for p in pushes if not tolerance.within(p.moved, p.turned)]
    if tipped:
        worst = max(tipped, key=lambda p: p.moved / tolerance.position + p.turned / tolerance.rotation)
        return (f"the {name} is a marginal rest: nudged at {speed_cm:.0f} cm/s ({worst.direction}) alone, the object "
                f"ends {worst.moved * 100:.1f} cm / {math.degrees(worst.turned):.1f} deg from where it rested (beyond the "
                f"goal's {tolerance.describe()}): it tips or slides off; give it a wider base or a support")
    return ""
