"""Crust thickness from the mobile base's mechanical compliance (paper Sec. IV.A, docs/design.md §4).

The base is modelled as two orthogonal virtual hinges at floor level under its centre, with ranges
δθx, δθy (0.5° and 0.859°, MJCF ``compliance_range_x/y``). Deflecting both to their range moves a TCP at
``p`` by

    δp = δθx (x̂ × r) + δθy (ŷ × r),      r = p − c,

with ``c`` the hinge pivot. The crust thickness is ``|δp|``: the object's contact is believable to within
the distance the robot's own compliance lets the hand drift. The paper sets it to zero when the object is
beyond the arm's reach, which confines planning to the workspace; we do the same with the reach measured
from the shoulder (J2 axis) to the TCP.

Where is the base when only the TCP is known? The base slides along world x only, so we put it where the
TCP lies in the base's y-z plane (``base_x = tcp_x``, clamped to the slide's range): the TCP is then
straight beside the arm, the position that centres it in the arm's workspace along the slide.
"""

from __future__ import annotations

import math

import numpy as np

from mjcplan.errors import check_number, check_vector
from mjcplan.scene import Scene, require_scene

_FLOAT = np.dtype(np.float64)


def base_position_for_tcp(scene: Scene, tcp: np.ndarray) -> float:
    """The base_x at which the TCP is straight beside the arm (see module docstring)."""
    low, high = scene.robot.base_range
    return float(np.clip(tcp[0], low, high))


def shoulder_position(scene: Scene, base_x: float) -> np.ndarray:
    """World position of the shoulder (a point on the J2 axis) with the base at ``base_x``."""
    return np.array([base_x, 0.0, 0.0]) + scene.robot.shoulder_offset


def in_reach(scene: Scene, tcp: np.ndarray, base_x: float | None = None) -> bool:
    """Whether the TCP is within the arm's reach from the shoulder."""
    base_x = base_position_for_tcp(scene, tcp) if base_x is None else base_x
    return bool(np.linalg.norm(tcp - shoulder_position(scene, base_x)) <= scene.robot.tcp_reach)


def tcp_displacement(scene: Scene, tcp: np.ndarray, base_x: float | None = None) -> np.ndarray:
    """δp of the module docstring: the TCP drift with both hinges at their range."""
    base_x = base_position_for_tcp(scene, tcp) if base_x is None else base_x
    rx, ry, rz = float(tcp[0]) - base_x, float(tcp[1]), float(tcp[2])
    dx, dy = scene.robot.compliance_range
    # dx (x̂ × r) + dy (ŷ × r) with x̂ × r = (0, -rz, ry) and ŷ × r = (rz, 0, -rx), written out: this runs
    # in every validity check of a dynamic-thickness plan, where np.cross costs tens of µs.
    return np.array([dy * rz, -dx * rz, dx * ry - dy * rx])


def dynamic_thickness(scene: Scene, tcp: np.ndarray, base_x: float | None = None) -> float:
    """Crust thickness (m) for a TCP position: |δp| in reach, 0 beyond it."""
    if not isinstance(scene, Scene):
        require_scene(scene, "dynamic_thickness()")
    if type(tcp) is np.ndarray and tcp.dtype is _FLOAT and tcp.shape == (3,):  # the planner's calls: a few 100 ns
        x, y, z = tcp.tolist()
        if not math.isfinite(x + y + z):
            check_vector(tcp, "tcp")  # raises, naming it
    else:
        tcp = check_vector(tcp, "tcp")
    if base_x is not None:
        base_x = check_number(base_x, "base_x")
    base_x = base_position_for_tcp(scene, tcp) if base_x is None else base_x
    if not in_reach(scene, tcp, base_x):
        return 0.0
    return float(np.linalg.norm(tcp_displacement(scene, tcp, base_x)))
