"""What a parallel grip can transmit (docs/design.md §6): the hand is two pads squeezed at the gripper's
grip force, never a clamp of any strength, so the force QP (:mod:`mjcplan.contact.statics`) limits the
hand's wrench to what the pads' friction holds.

In the TCP frame x and z
span the pads' faces and y is the closing axis; for a grasp of width w the pad faces lie at y = ±w/2, the
left pad (+y, its finger opens along +y) pushing the object along −y, the right pad along +y. A pad's
face is a rectangle of half-sizes a (along x) and b (along z). The wrenches a rectangular contact of
friction μ can transmit are exactly those of four point contacts at its corners, each with its friction
cone (Caron, Pham, Nakamura, "Stability of surface contacts for humanoid robots: closed-form formulae of
the contact wrench cone for rectangular support areas", ICRA 2015), and MuJoCo's box-box collision, which
holds the object in the replay, puts its (up to four) contacts of a pad at those corners too. So each pad
is its 4 corners p_c, and corner c carries ``f_c = N_c n_c + s_c`` with s_c in the x-z plane and::

    N_c ≥ 0,     u_jᵀ s_c ≤ μ_pad cos(π/k) N_c     (j = 1..k, u_j at angles 2πj/k + π/k from x towards z)
    Σ_c N_c = 2 F                                   (both pads, F the grip force of one finger)
    F_h = R Σ_c f_c,    τ_h = R Σ_c p_c × f_c       (τ_h about the TCP; R = world ← TCP)

The k facets u_j bound the same inscribed k-pyramid (edges at 2πj/k in the x-z plane) as the supports'.
The normal sum is an equality because the replay's fingers are coupled by an equality and driven by one
force-limited actuator: quasi-statically the pads press with 2F together, and one may take more than F
when the hand pushes along the closing axis. The grasp's wrench in the TCP frame, (Σ f_c, Σ p_c × f_c),
is returned as ``grasp_wrench``. Where the grasp holds material of depth d < b in from its edge (the edge
at z = −d), the pad rectangle is clipped to the material, z ≥ −d.

What the grip holds, for pads centred on the TCP (the tests check each against the QP, 1 % either side):

- force along the closing axis: 2F (all of the squeeze on one pad);
- shear along an in-plane direction u: 2μF times the k-gon's radial function, cos(π/k)/cos(ψ_u − ψ_facet)
  (ψ_facet the nearest facet normal's angle): 2μF along a pyramid edge (x and z when 4 divides k);
- torsion about y: 2μF r cos δ, r = √(a² + b²) the corner's lever and δ the angle between a corner's
  swirl direction (z_c, −x_c)/r and the nearest pyramid edge (2μF r for the elliptic cone);
- tilt about x: F (2b + μ w h_z), the normals moved to opposite edges (left pad at z = +b, right at −b:
  a couple 2F·b) plus the shear couple across the width (μF on each pad, opposite, w apart); h_z =
  max_j sin φ_j is 1 when 4 divides k. About z: F (2a + μ w h_x), h_x = 1.

For the xArm's pads (a = 15 mm, b = 9.5 mm, menagerie's μ = 0.6, F = 30 N) and a 30 mm plate: 60 N closing, 36 N
shear, 0.62 N m torsion, 1.11 N m tilt about x, 1.44 N m about z. (A ±5 N m world-frame hand torque, as
an earlier planner allowed, let plans ask 2-16 times that; replayed with friction fingers, three of four
tasks slipped or dropped the object.)

**The centre-of-pressure margin** (``cop_margin`` β; why and how it was chosen: docs/design.md §6): each
pad's centre of pressure along x, Σ N_c x_c / Σ N_c, stays within (1 − β) of the pad's half-length a from
its centre (two rows per pad, ±Σ N_c (x_c − x̄) − (1 − β) a Σ N_c ≤ 0, with the facets' rows). The tilt about
z (the approach axis) becomes F (2a(1 − β) + μ w h_x); the closing force, shear, torsion and the tilt about
x do not change. The rectangle's bounds hold for rigid pads; a soft pad (rubber, and the replay's soft
contacts) turns on its edge as its centre of pressure nears it. ``from_scene`` uses :data:`COP_MARGIN`; the
class's own default, 0, is the rectangle's exact model.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from mjcplan.contact.pad_patch import pad_patches
from mjcplan.errors import ParameterError, check_int, check_number
from mjcplan.poses import as_pose
from mjcplan.scene import Scene, require_scene

DEFAULT_FACETS = 8
PAD_VARIABLES = 3  # per corner: the normal force N and the shear (s_x, s_z)
# The planner's centre-of-pressure margin β (module docstring), chosen by measurement (docs/design.md §6).
COP_MARGIN = 0.4


def check_grip_margin(value, name: str = "grip_margin") -> float:
    """A share of the grip force in (0, 1], else a one-line :class:`~mjcplan.errors.ParameterError`."""
    margin = check_number(value, name, 0.0, inclusive=False, what="a share of the grip force in (0, 1]")
    if margin > 1.0:
        raise ParameterError(f"{name} is a share of the grip force in (0, 1], got {margin:g}")
    return margin


def check_cop_margin(value, name: str = "cop_margin") -> float:
    """A share of the pad's half-length in [0, 1), else a one-line :class:`~mjcplan.errors.ParameterError`."""
    margin = check_number(value, name, 0.0, what="a share in [0, 1) of the pad's half-length")
    if margin >= 1.0:
        raise ParameterError(f"{name} is a share in [0, 1) of the pad's half-length, got {margin:g}")
    return margin


@dataclass(frozen=True, eq=False)
class GraspWrenchModel:
    """Two pads squeezed at ``grip_force`` (each finger) on material of ``width``: what they can transmit.

    See the module docstring for the model. Frame: the TCP's; pads centred at (x, z) = ``pad_centre``
    with half-sizes ``pad_half_size`` (a, b), faces at y = ±width/2. ``depth``, when given, is how far the
    material reaches behind the TCP (its edge at z = −depth): the pads touch only where it is.
    """

    grip_force: float  # N, one finger's push
    pad_friction: float  # μ_pad
    pad_half_size: tuple  # (a, b) m along the TCP's x and z
    width: float  # m
    pad_centre: tuple = (0.0, 0.0)  # m, along the TCP's x and z
    depth: float | None = None  # m
    facets: int = DEFAULT_FACETS
    patch: tuple | None = None  # ((4 (x, z)) left pad, (4 (x, z)) right pad): where each touches; None: the whole face
    cop_margin: float = 0.0  # β: each pad's centre of pressure within (1 − β) a along x (module docstring); 0: exact

    def __post_init__(self):
        if not (self.grip_force > 0 and np.isfinite(self.grip_force)):
            raise ParameterError(f"grip force must be > 0 N, got {self.grip_force}")
        if not (self.pad_friction > 0 and np.isfinite(self.pad_friction)):
            raise ParameterError(f"pad friction must be > 0, got {self.pad_friction}")
        if not (self.width >= 0 and np.isfinite(self.width)):
            raise ParameterError(f"grasp width must be >= 0 m, got {self.width}")
        if self.facets < 3:
            raise ParameterError(f"a friction pyramid needs at least 3 facets, got {self.facets}")
        object.__setattr__(self, "cop_margin", check_cop_margin(self.cop_margin))
        object.__setattr__(self, "pad_half_size", tuple(float(v) for v in self.pad_half_size))
        object.__setattr__(self, "pad_centre", tuple(float(v) for v in self.pad_centre))
        if min(self.pad_half_size) <= 0:
            raise ParameterError(f"pad half-sizes must be > 0 m, got {self.pad_half_size}")
        low, high = self.pad_z_range
        if high - low <= 1e-6:
            raise ParameterError(f"the pads do not reach the material: depth {self.depth} m, pad z from "
                                 f"{self.pad_centre[1] - self.pad_half_size[1]:.4f} m")

    @staticmethod
    def from_scene(scene: Scene, width: float, depth: float | None = None, facets: int = DEFAULT_FACETS,
                   grasp_in_object=None, cop_margin: float | None = None) -> "GraspWrenchModel":
        """The scene's gripper (grip force, pad size and friction from the robot MJCF) at ``width``; with
        ``grasp_in_object`` (the TCP pose in the object frame) the pads touch only where the object's surface
        lies on them (:func:`~mjcplan.contact.pad_patch.pad_patches`), else over their whole faces. The
        centre-of-pressure margin is ``cop_margin``, or where that is None the planner's :data:`COP_MARGIN` (0:
        the exact rectangle)."""
        robot = require_scene(scene, "GraspWrenchModel.from_scene()").robot
        width = check_number(width, "grasp width", 0.0, what="a finite number >= 0 m")
        depth = None if depth is None else check_number(depth, "grasp depth", 0.0, what="a finite number >= 0 m")
        numbers = (float(robot.gripper_grip_force), float(robot.pad_friction), tuple(robot.pad_half_size), width,
                   tuple(robot.pad_centre), depth, check_int(facets, "facets", 3))
        margin = check_cop_margin(COP_MARGIN if cop_margin is None else cop_margin)
        full = _grasp_model(*numbers, None, margin)
        if grasp_in_object is None:
            return full
        x_range = (full.pad_centre[0] - full.pad_half_size[0], full.pad_centre[0] + full.pad_half_size[0])
        patch = pad_patches(scene, as_pose(grasp_in_object, name="grasp_in_object"), width, x_range, full.pad_z_range)
        return full if patch is None else _grasp_model(*numbers, patch, margin)

    def at_margin(self, grip_margin: float) -> "GraspWrenchModel":
        """The same pads at ``grip_margin`` (0, 1] of the grip force: the planner's safety factor
        (docs/design.md §12); itself at 1."""
        margin = check_grip_margin(grip_margin)
        return self if margin == 1.0 else dataclasses.replace(self, grip_force=self.grip_force * margin)

    @property
    def pad_z_range(self) -> tuple[float, float]:
        """The pads' touching extent along z, clipped to the material."""
        low = self.pad_centre[1] - self.pad_half_size[1]
        if self.depth is not None:
            low = max(low, -self.depth)
        return low, self.pad_centre[1] + self.pad_half_size[1]

    @functools.cached_property
    def corners(self) -> np.ndarray:
        """(8, 3) contact points in the TCP frame: left pad's 4 corners, then the right pad's (of its
        :attr:`patch` where given)."""
        half = 0.5 * self.width
        if self.patch is not None:
            return np.array([(x, y, z) for y, pad in zip((half, -half), self.patch) for x, z in pad])
        x0, a = self.pad_centre[0], self.pad_half_size[0]
        low, high = self.pad_z_range
        rectangle = [(x0 + a, high), (x0 - a, high), (x0 - a, low), (x0 + a, low)]
        return np.array([(x, y, z) for y in (half, -half) for x, z in rectangle])

    @functools.cached_property
    def normals(self) -> np.ndarray:
        """(8, 3) pad normals into the object: −y on the left pad, +y on the right."""
        return np.repeat([[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]], 4, axis=0)

    @functools.cached_property
    def wrench_map(self) -> np.ndarray:
        """(6, 24): the grasp wrench (force, torque about the TCP; TCP frame) of the pad variables, which
        are (N_c, s_x,c, s_z,c) per corner."""
        columns = np.zeros((8, PAD_VARIABLES, 3))
        columns[:, 0] = self.normals
        columns[:, 1] = (1.0, 0.0, 0.0)
        columns[:, 2] = (0.0, 0.0, 1.0)
        torques = np.cross(self.corners[:, None, :], columns)
        out = np.empty((6, 8 * PAD_VARIABLES))
        out[:3] = columns.reshape(-1, 3).T
        out[3:] = torques.reshape(-1, 3).T
        return out

    @functools.cached_property
    def torque_force_map(self) -> np.ndarray:
        """(3, 48): the torque rows of :attr:`wrench_map`, then its force rows, side by side, so that one
        product ``R @ torque_force_map`` rotates both into the world frame (the force QP's hot path)."""
        return np.hstack([self.wrench_map[3:], self.wrench_map[:3]])

    @functools.cached_property
    def facet_rows(self) -> np.ndarray:
        """(8k (+ 4), 24): ``rows @ pad ≤ 0`` is every corner's friction pyramid, then, with a
        :attr:`cop_margin`, the two pads' centre-of-pressure rows."""
        k = self.facets
        angle = 2.0 * np.pi * np.arange(k) / k + np.pi / k
        block = np.column_stack([np.full(k, -self.pad_friction * math.cos(math.pi / k)), np.cos(angle), np.sin(angle)])
        rows = np.zeros((8 * k, 8 * PAD_VARIABLES))
        for c in range(8):
            rows[c * k : (c + 1) * k, c * PAD_VARIABLES : (c + 1) * PAD_VARIABLES] = block
        return rows if self.cop_margin == 0 else np.vstack([rows, self._pressure_rows()])

    def _pressure_rows(self) -> np.ndarray:
        """(4, 24): per pad, ±Σ N_c (x_c − x̄) − (1 − β) a Σ N_c ≤ 0, x̄ and a the middle and half-length of
        its corners' x (of its patch where given; a line across x has a = 0: its centre stays on it)."""
        rows = np.zeros((4, 8 * PAD_VARIABLES))
        for pad in range(2):
            x = self.corners[4 * pad : 4 * pad + 4, 0]
            middle, half = 0.5 * (x.max() + x.min()), 0.5 * (x.max() - x.min())
            for side, sign in enumerate((1.0, -1.0)):
                rows[2 * pad + side, 4 * pad * PAD_VARIABLES : 4 * (pad + 1) * PAD_VARIABLES : PAD_VARIABLES] = (
                    sign * (x - middle) - (1.0 - self.cop_margin) * half)
        return rows

    @functools.cached_property
    def grip_row(self) -> np.ndarray:
        """(24,): ``grip_row @ pad`` is the sum of the normal forces, which must be 2F."""
        row = np.zeros(8 * PAD_VARIABLES)
        row[::PAD_VARIABLES] = 1.0
        return row

    def corner_forces(self, pad: np.ndarray) -> np.ndarray:
        """(8, 3) corner forces on the object, TCP frame, from the pad variables (24,)."""
        pad = np.asarray(pad).reshape(8, PAD_VARIABLES)
        forces = pad[:, :1] * self.normals
        forces[:, 0] += pad[:, 1]
        forces[:, 2] += pad[:, 2]
        return forces


@functools.lru_cache(maxsize=1024)
def _grasp_model(grip, friction, half_size, width, centre, depth, facets, patch=None, margin=0.0) -> GraspWrenchModel:
    """One model per set of numbers: its matrices are computed once and reused by every check."""
    return GraspWrenchModel(grip, friction, half_size, width, centre, depth, facets, patch, margin)


@functools.lru_cache(maxsize=256)
def grasp_rows(grasp: GraspWrenchModel, nlam: int):
    """The constant parts of the grasp QP's constraints for ``nlam`` support edges, as one matrix: the 10
    equality rows (their [I 0 0] rows 0-2 and 6-8 and the grip row 9 filled), then the 8k facet rows; and
    the equalities' right-hand side with the grip 2F. Copied before use."""
    npad = 8 * PAD_VARIABLES
    nvar = 3 + nlam + npad
    rows = np.zeros((10 + len(grasp.facet_rows), nvar))
    rows[0:3, 0:3] = np.eye(3)
    rows[6:9, 0:3] = np.eye(3)
    rows[9, 3 + nlam :] = grasp.grip_row
    rows[10:, 3 + nlam :] = grasp.facet_rows
    b = np.zeros(10)
    b[9] = 2.0 * grasp.grip_force
    return rows, b

