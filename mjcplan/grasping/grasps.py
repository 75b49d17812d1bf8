"""Grasp candidates (paper Sec. IV.B, Fig. 5b): annotate antipodal grasps on the object, keep those the
robot can reach without collision at both the start and the goal pose, best first.

**Annotation** (object frame, deterministic for a seed, cached on disk):

1. sample points on the object mesh; from each point p with outward normal n cast a ray along −n; the
   first hit q is the opposite surface. (p, q) is antipodal when q's normal is within ``cone`` of −n;
   its width |q − p| must fit the gripper (0-84 mm less 2 mm clearance), otherwise it is counted as
   ``infeasible width`` (a tatami's 82 cm and 164 cm spans, a cabinet's 29 cm depth);
2. the grasp closes along y = (q − p)/|q − p| about the centre c = (p + q)/2; approach directions z are
   taken around y every ``approach_step``; the TCP frame is (x = y × z, y, z) at c;
3. the pads must sit on material: the material's edge must lie behind the TCP (along −z) between
   ``min_depth`` and ``max_depth`` (beyond which the palm would hit the face); the gripper's own geometry
   (palm, fingers, fully open) must not intersect the object (FCL);
4. grasps are binned by centre (``spacing``) and approach, keeping in each bin the one whose depth is
   closest to ``target_depth``.

**Filtering** at an object pose, cheapest test first (fingers at the grasp width plus 2 mm): ``collided``
when the gripper alone, put at the TCP, cuts the environment; ``unreachable`` when the TCP is beyond the
arm's reach from any base position on the slide; ``unreachable`` when IK (mink, base along x, hinges at 0, joints in range) does not reach
the TCP to 1 mm and 0.5°; ``collided`` when the robot at the IK solution penetrates the environment or
the object (fingers and palm excepted).

**Score** (lower first). Start and goal usually rest on the environment, so their least hand force is
zero for every grasp and does not rank them. Two terms rank them instead:

- *lever*: the least hand force (force QP, as a fraction of the payload) at three probe poses, 10 %,
  50 % and 90 % of the way along the screw motion from start to goal, each lowered onto the environment
  until it rests in the crust, with kinetic friction at the contacts that slide towards the next probe
  1 % further on (a grasp off the line of a sliding object's friction must twist it: the planner's edge
  checks reject it, so it goes to the back); a probe whose TCP is out of reach costs 10. A grasp next to the pivot of the first move needs a huge force
  there (a flip held at its hinge) and goes to the back; a probe beyond the payload costs 10;
- *posture*: the largest joint-torque ratio max_j |g(q) + Jᵀ F|_j / τ_max,j at the start and goal IK
  solutions with F = min(payload, half the weight) upward: how hard the arm works holding such a load.
"""

from __future__ import annotations

import hashlib
import heapq
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import fcl
import mujoco
import numpy as np
import trimesh

from mjcplan.contact.compliance import base_position_for_tcp, dynamic_thickness, shoulder_position
from mjcplan.contact.crust import FclCrustModel, classify
from mjcplan.errors import MjcplanError, ParameterError
from mjcplan.robot.kinematics import ArmModel
from mjcplan.poses import compose, make_pose, rotation
from mjcplan.scene import Scene
from mjcplan.contact.statics import min_hand_force

FEASIBLE, COLLIDED, UNREACHABLE, INFEASIBLE_WIDTH = "feasible", "collided", "unreachable", "infeasible width"
# PoseCheck.cause: why a grasp was rejected at a pose, one value per test of check_grasp (in its order).
TOO_WIDE, GRIPPER_COLLISION, OUT_OF_REACH, IK_FAILED, ROBOT_COLLISION = (
    "too wide", "gripper collision", "out of reach", "ik failed", "robot collision")
REJECTION_CAUSES = (TOO_WIDE, GRIPPER_COLLISION, OUT_OF_REACH, IK_FAILED, ROBOT_COLLISION)
# Annotation costs about 0.12 ms and 25 kB per object face (measured: 16k faces 2.4 s, 99k faces 12.5 s and
# 2.1 GB); meshes above this are refused with a one-line message that says how to decimate them.
MAX_ANNOTATION_FACES = 20000
WIDTH_CLEARANCE = 0.002  # m left between the open fingers and the material
IK_POSITION_TOLERANCE = 1e-3
IK_ROTATION_TOLERANCE = np.radians(0.5)
logger = logging.getLogger(__name__)


class GraspFilteringTimeout(Exception):
    """The deadline given to :func:`filter_grasps` (the planner's ``max_time``) passed before it finished;
    the message says how far it got. The planner turns it into a failed plan with that reason."""


def _check_deadline(deadline: float | None, stage: str) -> None:
    if deadline is not None and time.perf_counter() > deadline:
        raise GraspFilteringTimeout(f"time limit reached during grasp {stage}: raise max_time (--max-time); a scene's "
                                    "first grasp filtering takes longest, later plans of the same scene reuse it")


@dataclass(frozen=True, eq=False)
class Grasp:
    """A TCP pose in the object frame, closing on ``width`` of material ``depth`` in from its edge."""

    tcp_in_object: np.ndarray  # (7,) pose
    width: float
    depth: float
    index: int

    @property
    def closing_axis(self) -> np.ndarray:
        return rotation(self.tcp_in_object).apply([0.0, 1.0, 0.0])

    @property
    def approach(self) -> np.ndarray:
        return rotation(self.tcp_in_object).apply([0.0, 0.0, 1.0])

    def tcp_pose(self, object_pose: np.ndarray) -> np.ndarray:
        """The TCP pose in the world for the object at ``object_pose``."""
        return compose(object_pose, self.tcp_in_object)

    def tcp_position(self, object_pose: np.ndarray) -> np.ndarray:
        """``tcp_pose(object_pose)[:3]``, the same arithmetic (the object's quaternion applied to the grasp's
        position, as mink's SE3 product does), without building the transforms."""
        position = np.empty(3)
        mujoco.mju_rotVecQuat(position, np.asarray(self.tcp_in_object[:3], dtype=float), np.asarray(object_pose[3:7], dtype=float))
        return position + object_pose[:3]


@dataclass(frozen=True, eq=False)
class GraspSet:
    grasps: list
    infeasible_width: int  # antipodal pairs rejected because they do not fit the gripper
    parameters: dict


@dataclass(frozen=True, eq=False)
class PoseCheck:
    """Feasibility of one grasp at one object pose."""

    status: str  # feasible | collided | unreachable | infeasible width
    detail: str
    q: np.ndarray | None = None  # ArmModel configuration (base_x, joint1..7)
    position_error: float = np.inf
    rotation_error: float = np.inf
    cause: str = ""  # one of REJECTION_CAUSES when rejected, "" when feasible
    geoms: tuple = ()  # what the gripper or the robot cuts: environment geom names ("object" for the object)
    miss: float = np.nan  # m by which it missed: gripper penetration, TCP beyond the reach, IK's position error


@dataclass(frozen=True, eq=False)
class GraspCandidate:
    """A grasp feasible at start and goal, with its IK solutions and score."""

    grasp: Grasp
    start: PoseCheck
    goal: PoseCheck
    start_hand_force: float
    goal_hand_force: float
    score: float


@dataclass(frozen=True, eq=False)
class GraspReport:
    candidates: list  # GraspCandidate, best first
    rejected: list = field(default_factory=list)  # (Grasp, "start"|"goal", PoseCheck)
    infeasible_width: int = 0


# ---------------------------------------------------------------------------------------------- annotation


def _cache_dir() -> Path:
    return Path(os.environ.get("MJCPLAN_CACHE", Path.home() / ".cache" / "mjcplan"))


def _gripper_boxes(arm: ArmModel) -> list:
    """(half sizes, pose in the TCP frame) of every gripper geom, fingers open (whatever ``arm``'s are set to)."""
    from mjcplan.poses import inverse

    data = arm.data
    data.qpos[:] = arm.q_rest
    data.qpos[arm.finger_qpos] = arm.scene.robot.gripper_max_opening / 2.0
    mujoco.mj_kinematics(arm.model, data)
    tcp = make_pose(data.site_xpos[arm.tcp_site], _rot_from_mat(data.site_xmat[arm.tcp_site]))
    boxes = []
    for g in arm.gripper_geoms:
        if arm.model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            continue
        world = make_pose(data.geom_xpos[g], _rot_from_mat(data.geom_xmat[g]))
        boxes.append((arm.model.geom_size[g].copy(), compose(inverse(tcp), world)))
    return boxes


def _rot_from_mat(mat9):
    """A scipy rotation from a 3x3 (or 9-vector) matrix; a stack (n, 3, 3) gives a stack of rotations."""
    from scipy.spatial.transform import Rotation

    mat = np.asarray(mat9)
    return Rotation.from_matrix(mat if mat.ndim == 3 else mat.reshape(3, 3))


def annotate_grasps(
    scene: Scene,
    spacing: float = 0.06,
    approach_step: float = np.radians(30),
    cone: float = np.radians(15),
    min_depth: float = 0.008,
    target_depth: float = 0.015,
    max_depth: float = 0.06,
    samples_per_m2: float = 6000.0,
    seed: int = 0,
    use_cache: bool = True,
    max_faces: int = MAX_ANNOTATION_FACES,
    deadline: float | None = None,
    arm: ArmModel | None = None,
) -> GraspSet:
    """Antipodal grasps on the object mesh; see the module docstring. A mesh of more than ``max_faces``
    faces is refused (:class:`ParameterError`); past ``deadline`` (``time.perf_counter()`` seconds),
    :class:`GraspFilteringTimeout`. ``arm``: the scene's :class:`ArmModel`, if one is at hand (only its
    gripper's geometry at rest is read)."""
    if not 0 < approach_step <= np.pi:
        raise ParameterError(f"approach_step must be in (0, pi] rad, got {approach_step}")
    mesh = scene.object.mesh
    params = dict(spacing=spacing, approach_step=approach_step, cone=cone, min_depth=min_depth,
                  target_depth=target_depth, max_depth=max_depth, samples_per_m2=samples_per_m2, seed=seed,
                  opening=scene.robot.gripper_max_opening, clearance=WIDTH_CLEARANCE, version=1)
    boxes = _gripper_boxes(arm or ArmModel(scene))
    cache = _cache_dir() / f"grasps-{_annotation_key(mesh, params, boxes)}.npz"
    if use_cache and cache.is_file():
        try:
            stored = np.load(cache)
            grasps = [Grasp(p, float(w), float(d), i) for i, (p, w, d) in enumerate(zip(stored["poses"], stored["widths"], stored["depths"]))]
            return GraspSet(grasps, int(stored["infeasible_width"]), params)
        except (OSError, KeyError, ValueError):
            pass  # a damaged cache file is rebuilt
    faces = len(mesh.faces)
    if faces > max_faces:
        raise ParameterError(
            f"the object mesh of {scene.name} has {faces} faces, over grasp annotation's budget of {max_faces} (about "
            f"{faces * 0.12e-3:.0f} s and {faces * 25e-6:.1f} GB): decimate it to at most {max_faces} faces, e.g. "
            f"trimesh's mesh.simplify_quadric_decimation(face_count={max_faces}) (pip install fast-simplification) or "
            "Blender's Decimate modifier")
    _check_deadline(deadline, "annotation")
    max_width = scene.robot.gripper_max_opening - 2 * WIDTH_CLEARANCE
    points, closing, widths, infeasible_width = _antipodal_pairs(mesh, params, max_width, deadline)
    centres, axes, approaches, depths, widths = _best_per_bin(mesh, points, closing, widths, params, deadline)
    # The gripper's own geometry only for the bins' winners (the expensive test).
    _check_deadline(deadline, "annotation")
    tcps, rots = _winner_frames(centres, axes, approaches)
    cut = _GripperObjectTest(scene, boxes).cuts(tcps, rots)
    kept = [(tcp.copy(), width, depth) for tcp, width, depth, out in zip(tcps, widths.tolist(), depths.tolist(), cut) if not out]
    grasps = [Grasp(tcp, width, depth, idx) for idx, (tcp, width, depth) in enumerate(kept)]
    if use_cache:
        _write_annotation(cache, grasps, infeasible_width)
    return GraspSet(grasps, infeasible_width, params)


def _winner_frames(centres: np.ndarray, axes: np.ndarray, approaches: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The bins' winners' TCP poses (n, 7), frame (x = y × z, y = closing axis, z = approach) at the centre,
    qw >= 0 as :func:`make_pose` gives them, and each pose's rotation matrix as :func:`rotation` gives it
    (n, 3, 3): the same arithmetic as one winner at a time, for all at once."""
    if not len(centres):
        return np.zeros((0, 7)), np.zeros((0, 3, 3))
    from scipy.spatial.transform import Rotation

    frames = np.stack([np.cross(axes, approaches), axes, approaches], axis=2)
    xyzw = _rot_from_mat(frames).as_quat()
    quats = xyzw[:, [3, 0, 1, 2]]
    quats[quats[:, 0] < 0] *= -1.0
    poses = np.concatenate([centres, quats], axis=1)
    return poses, Rotation.from_quat(quats[:, [1, 2, 3, 0]]).as_matrix()


def _annotation_key(mesh: trimesh.Trimesh, params: dict, boxes: list) -> str:
    """The cache key: all the annotation depends on (the mesh, the parameters, the width clearance and
    the gripper's geometry)."""
    gripper_bytes = b"".join(size.round(9).tobytes() + np.asarray(pose).round(9).tobytes() for size, pose in boxes)
    return hashlib.sha1(
        mesh.vertices.round(9).tobytes() + mesh.faces.tobytes() + repr(sorted(params.items())).encode() + gripper_bytes
    ).hexdigest()[:16]


def _write_annotation(cache: Path, grasps: list, infeasible_width: int) -> None:
    from mjcplan.atomic import atomic_write

    try:  # a cache: a full disk or a read-only home costs the next run this annotation, nothing more
        cache.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(cache) as tmp, open(tmp, "wb") as f:
            np.savez(f, poses=np.array([g.tcp_in_object for g in grasps]).reshape(-1, 7),
                     widths=np.array([g.width for g in grasps]), depths=np.array([g.depth for g in grasps]),
                     infeasible_width=infeasible_width)
    except (OSError, MjcplanError) as err:
        logger.warning("grasp cache not written (%s): the next run annotates again", err)


def _antipodal_pairs(mesh: trimesh.Trimesh, params: dict, max_width: float, deadline: float | None):
    """Step 1 of the annotation: sampled surface points, their closing axes (into the material) and
    widths, each antipodal pair once; and how many antipodal pairs are too wide for the gripper."""
    rng = np.random.default_rng(params["seed"])
    count = max(500, int(mesh.area * params["samples_per_m2"]))
    points, faces = trimesh.sample.sample_surface(mesh, count, seed=int(rng.integers(2**31)))
    normals = mesh.face_normals[faces]
    origins = points - normals * 1e-6
    hit_points, ray_ids, hit_faces = _first_hits_near_first(mesh, origins, -normals, deadline, max_width + 1e-3)
    widths = np.full(count, np.inf)
    opposite = np.zeros((count, 3))
    widths[ray_ids] = np.linalg.norm(hit_points - points[ray_ids], axis=1)
    opposite[ray_ids] = mesh.face_normals[hit_faces]
    antipodal = np.einsum("ij,ij->i", opposite, -normals) >= np.cos(params["cone"])
    fits = antipodal & (widths > 1e-3) & (widths <= max_width)
    infeasible_width = int(np.count_nonzero(antipodal & (widths > max_width)))
    index = np.flatnonzero(fits)
    closing = -normals[index]
    canonical = closing[np.arange(len(index)), np.argmax(np.abs(closing), axis=1)] > 0
    index, closing = index[canonical], closing[canonical]  # each pair once, not from both sides
    return points[index], closing, widths[index], infeasible_width


def _best_per_bin(mesh: trimesh.Trimesh, points, closing, widths, params: dict, deadline: float | None) -> dict:
    """Steps 2-4 up to the gripper test: every (pair, approach) at once (one batch of rays for the
    material's edge behind the TCP), binned, the depth closest to the target kept per bin. The bins'
    winners in the order of their keys ((centre cell), approach step, (closing axis)), as arrays:
    centres (n, 3), closing axes (n, 3), approaches (n, 3), depths (n,), widths (n,)."""
    centres = points + closing * widths[:, None] / 2
    helper = np.eye(3)[np.argmin(np.abs(closing), axis=1)]
    u0 = np.cross(closing, helper)
    u0 /= np.linalg.norm(u0, axis=1, keepdims=True)
    u1 = np.cross(closing, u0)
    steps = int(round(2 * np.pi / params["approach_step"]))
    theta = np.arange(steps) * params["approach_step"]
    approaches = (np.cos(theta)[None, :, None] * u0[:, None, :] + np.sin(theta)[None, :, None] * u1[:, None, :]).reshape(-1, 3)
    ray_centres = np.repeat(centres, steps, axis=0)
    # Only depths up to max_depth are kept: the rays' hits beyond it need not be the first (1 mm to spare).
    exits, exit_ray, _ = _first_hits(mesh, ray_centres, -approaches, deadline, need_faces=False,
                                     reach=params["max_depth"] + 1e-3)
    depths = np.full(len(ray_centres), np.inf)
    depths[exit_ray] = np.linalg.norm(exits - ray_centres[exit_ray], axis=1)
    # Bin key (centre cell, approach step, closing axis to 1e-3); per bin the depth closest to the target,
    # the first such ray on a tie. One lexsort: bins in key order (the keys' tuple order: the columns
    # compared in turn), then by that cost, then by ray; a bin's winner is its first row.
    rays = np.flatnonzero((depths >= params["min_depth"]) & (depths <= params["max_depth"]))
    pair, k = np.divmod(rays, steps)
    cells = np.floor(centres[pair] / params["spacing"]).astype(int)
    axes = np.round(closing[pair], 3) + 0.0  # + 0.0: -0.0 is 0.0 here as in a tuple's comparison
    cost = np.abs(depths[rays] - params["target_depth"])
    columns = [cells[:, 0], cells[:, 1], cells[:, 2], k, axes[:, 0], axes[:, 1], axes[:, 2]]
    order = np.lexsort([rays, cost] + columns[::-1])
    keys = np.column_stack(columns)[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = np.any(keys[1:] != keys[:-1], axis=1)
    r, p = rays[order][first], pair[order][first]
    return centres[p], closing[p], approaches[r], depths[r], widths[p]


RAY_CHUNK = 4000  # rays per query: about 0.2 s each, so the deadline is checked that often
# Up to this many faces every (ray, face) pair is tested at once (numpy, 12-faced box: about 60x faster
# than trimesh's r-tree walk); above it, trimesh's r-tree picks the candidate faces.
BRUTE_FORCE_FACES = 512
BRUTE_FORCE_PAIRS = 200000  # (ray, face) pairs per chunk (two boolean (faces, rays) arrays of 200 kB); the deadline is checked between chunks


def _ray_bounds(origins: np.ndarray, directions: np.ndarray, bounds: np.ndarray, buffer: float = 1e-5) -> np.ndarray:
    """trimesh's ``ray_bounds``, the same arithmetic with its per-ray Python loop vectorised: each ray's
    bounding box (n, 6) while it crosses ``bounds`` (2, 3) along its dominant axis, from ``buffer`` along
    the ray on, padded by ``buffer``."""
    rows = np.arange(len(origins))
    axis = np.abs(directions).argmax(axis=1)
    axis_bound = bounds.T[axis]
    axis_origin = origins[rows, axis].reshape((-1, 1))
    axis_direction = directions[rows, axis].reshape((-1, 1))
    nonzero = (axis_direction != 0.0).reshape(-1)
    t = np.zeros_like(axis_bound)
    t[nonzero] = (axis_bound[nonzero] - axis_origin[nonzero]) / axis_direction[nonzero]
    t[t < buffer] = buffer
    on_a = directions * t[:, :1] + origins
    on_b = directions * t[:, 1:2] + origins
    on_plane = np.stack([on_a, on_b], axis=1)
    return np.hstack((on_plane.min(axis=1), on_plane.max(axis=1))) + np.array([-1, -1, -1, 1, 1, 1]) * buffer


def _overlapping(boxes: np.ndarray, low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ray, face) index pairs whose boxes meet (``boxes`` (n, 6) against faces' ``low``/``high`` (f, 3)),
    by ray then face: six comparisons of (f, n) arrays, the pairs read face-major (a contiguous scan) and
    put in ray order by a stable sort (faces stay ascending within a ray)."""
    columns = np.ascontiguousarray(boxes.T)[:, None, :]  # (6, 1, n)
    high_t, low_t = np.ascontiguousarray(high.T)[:, :, None], np.ascontiguousarray(low.T)[:, :, None]  # (3, f, 1)
    meets = np.less_equal(columns[0], high_t[0])
    scratch = np.empty_like(meets)
    for k in range(1, 6):
        if k < 3:
            np.less_equal(columns[k], high_t[k], out=scratch)
        else:
            np.greater_equal(columns[k], low_t[k - 3], out=scratch)
        meets &= scratch
    face, ray = np.nonzero(meets)
    order = np.argsort(ray, kind="stable")
    return ray[order], face[order]


def _full_test(origins, directions, bounds, low, high, ray, face, distance, near: float = 1e-4) -> np.ndarray:
    """Whether each (ray, face) pair with a hit at ``distance`` passes the full query's box test (the
    ray's :func:`_ray_bounds` meets the face's box). A hit farther than ``near`` along the ray passes it:
    it lies on a face, so within the mesh's bounds, on the part of the ray the box spans (from 10 µm on),
    with the box's 10 µm padding to spare. So only the hits nearer than ``near`` are tested, with the boxes
    of their rays alone (each row of :func:`_ray_bounds` is its ray's)."""
    passes = np.ones(len(ray), dtype=bool)
    close = np.flatnonzero(distance < near)
    if len(close):
        rows, faces = ray[close], face[close]
        boxes = _ray_bounds(origins[rows], directions[rows], bounds)
        passes[close] = np.all((boxes[:, :3] <= high[faces]) & (boxes[:, 3:] >= low[faces]), axis=1)
    return passes


def _segment_bounds(origins: np.ndarray, directions: np.ndarray, reach: float, buffer: float = 1e-5) -> np.ndarray:
    """Each ray's bounding box (n, 6) from ``2 buffer`` behind its origin to ``reach + 2 buffer`` along it,
    padded by ``buffer``: it holds every point of the ray at a distance in (-1 µm, ``reach``] (where a hit
    counts) with ``buffer`` to spare, so a face with such a hit has a box that meets it."""
    start, end = origins - 2 * buffer * directions, origins + (reach + 2 * buffer) * directions
    return np.hstack((np.minimum(start, end) - buffer, np.maximum(start, end) + buffer))


def _first_hits_all_faces(mesh: trimesh.Trimesh, origins: np.ndarray, directions: np.ndarray, need_faces: bool = True,
                          reach: float | None = None):
    """The first hit of every ray, as trimesh's ray query finds it, with its own steps: the candidate faces
    are those whose bounding box meets the ray's (``ray_bounds``, which starts 10 µm along the ray, so
    the face a ray leaves from is not one), then ``planes_lines``, the barycentric test within
    ``tol.zero`` and hits from 1 µm behind the origin on; only the candidate search (an r-tree walk,
    one Python call per ray) is replaced by one box-overlap test of every (ray, face) pair. Where two
    faces tie for a ray's first hit (panels that meet), trimesh's pick depends on its r-tree's order:
    that order is read once from the r-tree and the tie broken by it. With ``reach`` (m, unit directions), a ray whose first hit is
    farther than ``reach`` may come back with a later hit or none: only the pairs whose box meets the ray's
    first ``reach`` (:func:`_segment_bounds`) are tested, and of those the ones the full test keeps
    (:func:`_full_test`), so every hit within ``reach`` and its pick are the same as without it."""
    from trimesh.constants import tol
    from trimesh.intersections import planes_lines
    from trimesh.triangles import points_to_barycentric

    triangles, normals = mesh.triangles, mesh.face_normals
    bounds = np.stack([triangles.min(axis=(0, 1)), triangles.max(axis=(0, 1))])
    low, high = triangles.min(axis=1), triangles.max(axis=1)
    if reach is None:
        ray, face = _overlapping(_ray_bounds(origins, directions, bounds), low, high)
    else:
        ray, face = _overlapping(_segment_bounds(origins, directions, reach), low, high)
    location, valid = planes_lines(triangles[face, 0], normals[face], origins[ray], directions[ray])
    ray, face = ray[valid], face[valid]
    barycentric = points_to_barycentric(triangles[face], location)
    hit = np.all(barycentric > -tol.zero, axis=1) & np.all(barycentric < 1 + tol.zero, axis=1)
    ray, face, location = ray[hit], face[hit], location[hit]
    distance = np.einsum("ij,ij->i", location - origins[ray], directions[ray])
    forward = distance > -1e-6
    if reach is not None:
        forward &= _full_test(origins, directions, bounds, low, high, ray, face, distance)
    ray, face, location, distance = ray[forward], face[forward], location[forward], distance[forward]
    order = np.lexsort((distance, ray))
    _, first = np.unique(ray[order], return_index=True)
    pick = order[first]
    runner_up = np.minimum(first + 1, len(order) - 1)
    tied = (first + 1 < len(order)) & (ray[order[runner_up]] == ray[pick]) & (distance[order[runner_up]] == distance[pick])
    if not need_faces or not np.any(tied):
        return location[pick], ray[pick], face[pick]
    # Where faces tie, trimesh's pick: the least of its own distances (util.diagonal_dot), the first of
    # those in its r-tree's order. Any query of that r-tree lists its faces in the order the query of the
    # whole mesh does (a depth-first walk visits a subset of the same nodes in the same order).
    from trimesh.util import diagonal_dot

    tree = mesh.triangles_tree
    rank = np.empty(len(mesh.faces), dtype=int)
    rank[np.fromiter(tree.intersection(tree.bounds), dtype=int)] = np.arange(len(mesh.faces))
    asked = np.isin(ray, ray[pick][tied])
    r, f = ray[asked], face[asked]
    trimesh_distance = diagonal_dot(location[asked] - origins[r], directions[r])
    resolved = np.lexsort((rank[f], trimesh_distance, r))
    resolved = np.flatnonzero(asked)[resolved[np.unique(r[resolved], return_index=True)[1]]]
    pick = pick.copy()
    pick[tied] = resolved
    return location[pick], ray[pick], face[pick]


def _first_hits(mesh: trimesh.Trimesh, origins: np.ndarray, directions: np.ndarray, deadline: float | None,
                need_faces: bool = True, reach: float | None = None):
    """trimesh's first hit of every ray (locations (k, 3), ray indices, faces), queried in chunks with the
    deadline checked between them (each ray's hit is independent of the others, so chunks change nothing).
    Without ``need_faces`` the face of a hit two faces tie for may be either (the location is the same).
    With ``reach`` (m) only hits within it are sure to be the first (:func:`_first_hits_all_faces`); a ray
    whose first hit is farther may come back with a later hit or none."""
    points, rays, faces = [np.zeros((0, 3))], [np.zeros(0, dtype=int)], [np.zeros(0, dtype=int)]
    brute = len(mesh.faces) <= BRUTE_FORCE_FACES
    chunk = max(1, BRUTE_FORCE_PAIRS // len(mesh.faces)) if brute else RAY_CHUNK
    for start in range(0, len(origins), chunk):
        _check_deadline(deadline, "annotation")
        if brute:
            hit, ray, face = _first_hits_all_faces(mesh, origins[start : start + chunk], directions[start : start + chunk],
                                                   need_faces, reach)
        else:
            hit, ray, face = mesh.ray.intersects_location(origins[start : start + chunk],
                                                          directions[start : start + chunk], multiple_hits=False)
        points.append(np.reshape(hit, (-1, 3)))  # no hit at all comes back with shape (0,)
        rays.append(np.asarray(ray, dtype=int) + start)
        faces.append(np.asarray(face, dtype=int))
    return np.concatenate(points), np.concatenate(rays), np.concatenate(faces)


def _first_hits_near_first(mesh: trimesh.Trimesh, origins: np.ndarray, directions: np.ndarray, deadline: float | None,
                           reach: float):
    """:func:`_first_hits` (faces too) of every ray, found in two passes: all rays with only the faces
    within ``reach`` (m) of their origins, whose hits within ``reach`` are their first; then, in full, only
    the rays without such a hit. Most of an object's rays end within the gripper's reach (across a panel or
    a tatami), so the full query is asked for few. (Above :data:`BRUTE_FORCE_FACES` trimesh's r-tree
    answers every query in full: one pass.)"""
    if len(mesh.faces) > BRUTE_FORCE_FACES:
        return _first_hits(mesh, origins, directions, deadline)
    points, rays, faces = _first_hits(mesh, origins, directions, deadline, reach=reach)
    near = np.einsum("ij,ij->i", points - origins[rays], directions[rays]) <= reach  # the distance the query compares
    rest = np.setdiff1d(np.arange(len(origins)), rays[near])
    far_points, far_rays, far_faces = _first_hits(mesh, origins[rest], directions[rest], deadline)
    return (np.concatenate([points[near], far_points]), np.concatenate([rays[near], rest[far_rays]]),
            np.concatenate([faces[near], far_faces]))


def _boxes_overlap(ca, RA, a, cb, RB, b, parallel_slack: float = 1e-6) -> np.ndarray:
    """Whether boxes A and B overlap, for whole arrays of pairs at once: centres (..., 3), axes as the
    columns of (..., 3, 3), half sizes (..., 3). The separating-axis test of Gottschalk, Lin and Manocha
    ("OBBTree", SIGGRAPH 1996): the 3 + 3 face normals and the 9 edge cross products. For the edge axes
    |R| gets ``parallel_slack``, as ODE's and FCL's box-box tests do, so that nearly parallel edges
    (a cross product of rounding noise) never claim a separation. Checked against FCL's box-box collide
    on 100,000 random pairs near contact and on every annotated grasp of the nine scenes: the same
    answer for every pair but those touching to within rounding (1e-12 m)."""
    shape = np.broadcast_shapes(ca.shape[:-1], RA.shape[:-2], a.shape[:-1], cb.shape[:-1], RB.shape[:-2], b.shape[:-1])

    def flat(x, tail):  # components first, the pairs along the last axis: every row below is contiguous
        x = np.broadcast_to(x, shape + tail).reshape((-1,) + tail)
        return np.ascontiguousarray(np.moveaxis(x, 0, -1))

    RA, RB, a, b, d = flat(RA, (3, 3)), flat(RB, (3, 3)), flat(a, (3,)), flat(b, (3,)), flat(cb - ca, (3,))
    R = np.einsum("kin,kjn->ijn", RA, RB)  # B's axes in A's frame
    T = np.einsum("kin,kn->in", RA, d)  # B's centre in A's frame
    Q = np.abs(R)
    apart = np.any(np.abs(T) > a + np.einsum("ijn,jn->in", Q, b), axis=0)
    apart |= np.any(np.abs(np.einsum("in,ijn->jn", T, R)) > np.einsum("in,ijn->jn", a, Q) + b, axis=0)
    Q += parallel_slack
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            apart |= np.abs(T[i2] * R[i1, j] - T[i1] * R[i2, j]) > (a[i1] * Q[i2, j] + a[i2] * Q[i1, j]
                                                                    + b[j1] * Q[i, j2] + b[j2] * Q[i, j1])
    return ~apart.reshape(shape)


class _GripperObjectTest:
    """Whether the open gripper at TCP poses (object frame) cuts the object: its boxes against the object's
    box geoms by :func:`_boxes_overlap`, all poses at once; against any other geom by FCL, one at a time."""

    def __init__(self, scene: Scene, boxes: list):
        model = scene.model
        self.half = np.array([size for size, _ in boxes]).reshape(-1, 3)
        self.local_rot = np.array([rotation(pose).as_matrix() for _, pose in boxes]).reshape(-1, 3, 3)
        self.local_pos = np.array([np.asarray(pose[:3], dtype=float) for _, pose in boxes]).reshape(-1, 3)
        ids = [int(g) for g in scene.object.geom_ids]
        box = [g for g in ids if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX]
        self.part_half = model.geom_size[box].copy()
        self.part_pos = model.geom_pos[box].copy()
        self.part_rot = np.zeros((len(box), 9))
        for row, g in zip(self.part_rot, box):
            mujoco.mju_quat2Mat(row, model.geom_quat[g])
        self.part_rot = self.part_rot.reshape(-1, 3, 3)
        # The other geoms as FclCrustModel builds them (not its environment's), placed in the object frame.
        self.request = fcl.CollisionRequest()  # read only by collide: one for every call
        self.gripper = [fcl.CollisionObject(fcl.Box(*(2 * size)), fcl.Transform()) for size, _ in boxes]
        self.parts = [fcl.CollisionObject(geometry, local) for geometry, local in
                      (FclCrustModel._fcl_geometry(model, g, world=False) for g in ids if g not in box)]

    def cuts(self, tcps: np.ndarray, rots: np.ndarray) -> np.ndarray:
        """(n,) whether the gripper at each TCP pose (n, 7) with rotation matrices (n, 3, 3) cuts the object."""
        centres = np.einsum("nij,bj->nbi", rots, self.local_pos) + tcps[:, None, :3]  # (n, boxes, 3)
        axes = rots[:, None] @ self.local_rot[None]  # (n, boxes, 3, 3)
        hit = np.zeros(len(tcps), dtype=bool)
        if len(self.part_half):
            hit = np.any(_boxes_overlap(centres[:, :, None], axes[:, :, None], self.half[None, :, None],
                                        self.part_pos[None, None], self.part_rot[None, None], self.part_half[None, None]),
                         axis=(1, 2))
        if self.parts:  # the object's other geoms, for the poses the boxes left uncut
            for k in np.flatnonzero(~hit):
                hit[k] = any(self._fcl_cuts(obj, axes[k, b], centres[k, b]) for b, obj in enumerate(self.gripper))
        return hit

    def _fcl_cuts(self, obj, rot: np.ndarray, centre: np.ndarray) -> bool:
        obj.setTransform(fcl.Transform(rot, centre))
        return any(fcl.collide(obj, part, self.request, fcl.CollisionResult()) for part in self.parts)


# ---------------------------------------------------------------------------------------------- filtering


def _ik_seeds(arm: ArmModel, tcp: np.ndarray) -> list[np.ndarray]:
    base_x = base_position_for_tcp(arm.scene, tcp[:3])
    seeds = []
    for j1_offset in (0.0, -0.6, 0.6):
        q = arm.q_rest.copy()
        q[arm.base_qpos] = base_x
        q[arm.arm_qpos[0]] += j1_offset
        seeds.append(q)
    return seeds


def reach_possible(scene: Scene, tcp: np.ndarray) -> bool:
    """Whether some base position on the slide brings the TCP within reach of the shoulder."""
    base_x = base_position_for_tcp(scene, tcp)
    return bool(np.linalg.norm(tcp - shoulder_position(scene, base_x)) <= scene.robot.tcp_reach)


def check_grasp(scene: Scene, grasp: Grasp, object_pose: np.ndarray, arm: ArmModel | None = None) -> PoseCheck:
    """Feasibility of ``grasp`` with the object at ``object_pose`` (see the module docstring)."""
    arm = arm or ArmModel(scene)
    return precheck_grasp(scene, grasp, object_pose, arm) or _ik_check(scene, grasp, object_pose, arm)


def precheck_grasp(scene: Scene, grasp: Grasp, object_pose: np.ndarray, arm: ArmModel) -> PoseCheck | None:
    """The cheap tests of :func:`check_grasp` (width, the gripper alone against the environment, the
    reach from the slide): their rejection, or ``None`` when only IK can tell."""
    return precheck_grasps(scene, [grasp], object_pose, arm)[0]


def precheck_grasps(scene: Scene, grasps: list, object_pose: np.ndarray, arm: ArmModel) -> list:
    """:func:`precheck_grasp` of each of ``grasps`` at one object pose, the gripper's geometry moved to
    all the TCPs of a finger opening at once (:meth:`ArmModel.gripper_distances_many`). Leaves the
    fingers at the last opening asked."""
    max_width = scene.robot.gripper_max_opening - 2 * WIDTH_CLEARANCE
    checks: list = [None] * len(grasps)
    by_opening: dict = {}
    for k, grasp in enumerate(grasps):
        if grasp.width > max_width:
            checks[k] = PoseCheck(INFEASIBLE_WIDTH, f"{grasp.width * 1000:.0f} mm does not fit the {scene.robot.gripper_max_opening * 1000:.0f} mm gripper",
                                  cause=TOO_WIDE, miss=grasp.width - max_width)
        else:
            by_opening.setdefault(grasp.width + 2 * WIDTH_CLEARANCE, []).append(k)
    for opening, ks in by_opening.items():
        arm.set_fingers(opening)
        tcps = np.array([grasps[k].tcp_pose(object_pose) for k in ks])
        for k, tcp, distances in zip(ks, tcps, arm.gripper_distances_many(tcps)):
            hits = sorted(name for name, distance in distances.items() if distance < 0)
            if hits:
                checks[k] = PoseCheck(COLLIDED, "gripper cuts " + ", ".join(hits), cause=GRIPPER_COLLISION, geoms=tuple(hits),
                                      miss=-min(distances.values()))
            elif not reach_possible(scene, tcp[:3]):
                beyond = np.linalg.norm(tcp[:3] - shoulder_position(scene, base_position_for_tcp(scene, tcp[:3]))) - scene.robot.tcp_reach
                checks[k] = PoseCheck(UNREACHABLE, "TCP beyond the arm's reach from every base position", cause=OUT_OF_REACH,
                                      miss=float(beyond))
    return checks


def _ik_check(scene: Scene, grasp: Grasp, object_pose: np.ndarray, arm: ArmModel) -> PoseCheck:
    """The expensive half of :func:`check_grasp`: IK from three seeds, then the robot's collisions."""
    tcp = grasp.tcp_pose(object_pose)
    arm.set_fingers(grasp.width + 2 * WIDTH_CLEARANCE)
    best, closest = None, np.inf
    for seed_q in _ik_seeds(arm, tcp):
        result = arm.solve_tcp(tcp, seed_q)
        closest = min(closest, result.position_error)
        if result.position_error < IK_POSITION_TOLERANCE and result.rotation_error < IK_ROTATION_TOLERANCE:
            collisions = arm.robot_collisions(result.q, object_pose)
            if not collisions:
                return PoseCheck(FEASIBLE, "", result.q, result.position_error, result.rotation_error)
            best = best or PoseCheck(COLLIDED, "robot cuts " + ", ".join(sorted({f"{a}-{b}" for a, b in collisions})),
                                     result.q, result.position_error, result.rotation_error, cause=ROBOT_COLLISION,
                                     geoms=tuple(sorted({b for _, b in collisions})))
    if best is not None:
        return best
    return PoseCheck(UNREACHABLE, "IK did not reach the TCP within 1 mm and 0.5 deg", cause=IK_FAILED, miss=float(closest))


def _hand_force(scene: Scene, grasp: Grasp, pose: np.ndarray, next_pose: np.ndarray | None = None) -> float:
    """The least hand force at ``pose``; with ``next_pose`` the contacts that slide on the way there have
    kinetic friction (what the grip must overcome when the object is pushed along its support)."""
    from mjcplan.planning.constraints import slip_directions

    tcp = grasp.tcp_position(pose)
    thickness = max(dynamic_thickness(scene, tcp), 1e-3)
    state = classify(scene, pose, thickness)
    directions = None if next_pose is None else slip_directions(pose, next_pose, state.contacts)
    result = min_hand_force(scene, pose, state.contacts, grasp_in_object=grasp.tcp_in_object, grasp_width=grasp.width,
                            grasp_depth=grasp.depth, sliding_directions=directions)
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


class LazyCandidates:
    """The candidates of :func:`filter_grasps`, in its order (best first), each checked only as far as
    it must be: what the planner's loop walks, which rarely goes past the first few.

    A grasp's score is ``posture + lever (+ 10 without a balance at start or goal)``, with ``posture >=
    0`` and ``lever = max over the probes of min(force / payload, 10) + 10 per probe out of reach``. Every
    grasp first gets the probes' reach terms, a lower bound of its score. Then, best bound first, a grasp
    gets its next stage: the cheap tests at start and goal (:func:`precheck_grasp`, which may reject it),
    the force at the probe that most often set a lever (the bound becomes that term plus the reach terms),
    IK at the start (the bound adds the start's posture), the other probes' forces (the largest term so
    far), IK at the goal (the whole posture), then the hand forces at start and goal (its score). Every
    bound is a sum of lower bounds of the score's terms, so the stages' order changes what is computed
    before a candidate is known, never the candidates. ``self[k]`` is handed out once no grasp's
    bound can beat it (ties broken by grasp index, as the full sort): the order is exactly the full
    filter's, a grasp whose bound is already high (a probe beyond the payload or out of reach) never
    costs an IK solve, and one whose posture already puts it behind never costs the start's and goal's
    force QPs. Work done is kept, so a second plan of the scene repeats none. Past ``deadline``,
    :class:`GraspFilteringTimeout`; a later call may pass a later deadline and go on."""

    def __init__(self, scene: Scene, grasps: list | None = None, deadline: float | None = None):
        self.scene = scene
        self.grasp_set = None
        self.arm = ArmModel(scene)
        if grasps is None:
            self.grasp_set = annotate_grasps(scene, deadline=deadline, arm=self.arm)
            grasps = self.grasp_set.grasps
        self.grasps = list(grasps)
        self.probes = probe_motions(scene)
        self.rejected: list = []  # (Grasp, "start"|"goal", PoseCheck), in the order they were found
        self.checked: list = []  # GraspCandidate, best first: self[k] for k < len(self.checked)
        self._bounds: list = []  # heap of (bound, index, next stage (-1 or in _plan), grasp, ((probe, term), ...), reach terms)
        self._reach: list = []  # per grasp ranked, its reach terms
        self._prechecks: dict = {}  # grasp index -> the cheap tests' rejection (where, check) or None
        self._probe_wins = [0] * len(self.probes)  # per probe: how many grasps' lever it set (see _next_probe)
        # A grasp's stages after the cheap tests: the probe most likely to set its lever, IK at the start,
        # the other probes, IK at the goal, the score. IK at the start before the other probes: on the
        # tasks the first probe asked is nearly always the largest term, and a solve that succeeds costs
        # about one force QP; the posture it adds then often puts the grasp behind without two more QPs.
        self._plan = ("probe", "start") + ("probe",) * (len(self.probes) - 1) + ("goal", "score")
        self._final: dict = {}  # grasp index -> (start PoseCheck, start posture) then (start, goal PoseCheck, posture)
        self._scored: list = []  # heap of (score, index, candidate) checked, not yet handed out
        self._ranked = 0  # grasps with their reach terms
        self._prechecked = 0  # grasps through the cheap tests (the progress log counts them)
        self._passed_start: set = set()  # grasps rejected at the goal's cheap tests that passed the start's
        self.log_candidates = True  # an INFO line per candidate handed out (the planner's loop); filter_grasps: one line

    def rank(self, deadline: float | None = None) -> None:
        """The probes' reach for every grasp not yet ranked (resumes where a deadline stopped it)."""
        scene = self.scene
        while self._ranked < len(self.grasps):
            grasp = self.grasps[self._ranked]
            _check_deadline(deadline, f"filtering ({self._ranked} of {len(self.grasps)} grasps ranked)")
            self._ranked += 1
            reach = sum(10.0 for probe, _ in self.probes if not reach_possible(scene, grasp.tcp_position(probe)))
            self._reach.append(reach)
            heapq.heappush(self._bounds, (reach, grasp.index, -1, grasp, (), reach))

    def _refine(self) -> None:
        """The next stage of the grasp with the lowest bound: the cheap tests at start and goal, then the
        stages of :attr:`_plan` (a probe's force, IK at start or goal, the score)."""
        bound, index, stage, grasp, terms, reach = heapq.heappop(self._bounds)
        if stage < 0:
            scene = self.scene
            self._prechecked += 1
            logger.debug("grasp filtering %d/%d (#%d)", self._prechecked, len(self.grasps), grasp.index,
                         extra={"mjcplan_stage": True})
            rejection = self._precheck(grasp, reach)
            if rejection is None:
                heapq.heappush(self._bounds, (bound, index, 0, grasp, terms, reach))
                return
            self.rejected.append((grasp, *rejection))
            if rejection[0] == "goal":
                self._passed_start.add(grasp.index)
            return
        step = self._plan[stage]
        if step == "probe":
            # Until some grasp has all its terms, the first to get one gets them all: which probe sets the
            # levers is known after one grasp rather than after every grasp's first term.
            for _ in range(1 if any(self._probe_wins) else len(self.probes) - len(terms)):
                k = self._next_probe(terms)
                probe, ahead = self.probes[k]
                terms = terms + ((k, min(_hand_force(self.scene, grasp, probe, ahead) / self.scene.robot.max_hand_force, 10.0)),)
            lever = max(term for _, term in terms)
            if len(terms) == len(self.probes):  # the probe that set this grasp's lever is asked first from now on
                self._probe_wins[max(terms, key=lambda t: t[1])[0]] += 1
            heapq.heappush(self._bounds, (self._posture_so_far(index) + (lever + reach), index, self._after(stage, terms),
                                          grasp, terms, reach))
            return
        bound = self._check(step, max(term for _, term in terms) + reach, grasp)
        if step != "score" and bound is not None:
            heapq.heappush(self._bounds, (bound, index, self._after(stage, terms), grasp, terms, reach))

    def _after(self, stage: int, terms: tuple) -> int:
        """The stage after ``stage`` in :attr:`_plan`, past probe stages once every probe has its term."""
        stage += 1
        while self._plan[stage] == "probe" and len(terms) == len(self.probes):
            stage += 1
        return stage

    def _posture_so_far(self, index: int) -> float:
        """The posture term known for grasp ``index``: 0 before IK at the start, then the start's, then
        the larger of start's and goal's."""
        known = self._final.get(index)
        return 0.0 if known is None else known[-1]

    def _precheck(self, grasp: Grasp, reach: float):
        """(where, PoseCheck) of the cheap tests' rejection of ``grasp`` at start, else goal, or None. The
        first asked for a reach term checks every grasp of that term at once (:func:`precheck_grasps`):
        a grasp's bound before its cheap tests is its reach term, so all of a term come up before a
        candidate whose score is above it (the zero term, always)."""
        if grasp.index not in self._prechecks:
            scene = self.scene
            batch = [g for g, r in zip(self.grasps, self._reach) if r == reach and g.index not in self._prechecks]
            starts = precheck_grasps(scene, batch, scene.start_pose, self.arm)
            passed = [g for g, check in zip(batch, starts) if check is None]
            goals = dict(zip((g.index for g in passed), precheck_grasps(scene, passed, scene.goal_pose, self.arm)))
            for g, start in zip(batch, starts):
                self._prechecks[g.index] = ("start", start) if start is not None else (
                    ("goal", goals[g.index]) if goals[g.index] is not None else None)
        return self._prechecks[grasp.index]

    def _next_probe(self, terms: tuple) -> int:
        """The probe a grasp with ``terms`` ((probe, term), ...) is asked next: of those it has not been
        asked, the one that most often set a grasp's lever so far (then the first). The bound is the
        largest term in any order, so the order only decides how soon a grasp's bound passes the best
        score: on the upright cabinet the last probe sets every lever, and asking it first saves a third of
        the force QPs before the first candidate."""
        asked = {k for k, _ in terms}
        return max((k for k in range(len(self.probes)) if k not in asked), key=lambda k: (self._probe_wins[k], -k))

    def _posture(self, check: PoseCheck) -> float:
        """The posture term at one IK solution: the largest torque ratio holding the design load."""
        scene = self.scene
        design = np.array([0.0, 0.0, min(scene.robot.max_hand_force, scene.object.weight / 2)])
        return np.max(np.abs(self.arm.joint_torques(check.q, design)) / scene.robot.torque_limits)

    def _check(self, step: str, lever: float, grasp: Grasp) -> float | None:
        """The stages of :attr:`_plan` past the probes, each a lower bound of the score (the full filter's
        sum, in its order of terms): ``"start"``, IK at the start (``lever`` + its posture); ``"goal"``, IK
        at the goal (``lever`` + the posture); ``"score"``, the hand forces at start and goal, and the
        candidate is scored. Returns the new bound, or None (rejected, or scored)."""
        scene = self.scene
        if step != "score":
            check = _ik_check(scene, grasp, scene.start_pose if step == "start" else scene.goal_pose, self.arm)
            if check.status != FEASIBLE:
                self.rejected.append((grasp, step, check))
                self._final.pop(grasp.index, None)
                return None
            if step == "start":
                self._final[grasp.index] = (check, self._posture(check))
                return self._final[grasp.index][1] + lever
            start, posture_start = self._final[grasp.index]
            posture = max(posture_start, self._posture(check))  # max over (start, goal): the first on a tie
            self._final[grasp.index] = (start, check, posture)
            return posture + lever
        start, goal, posture = self._final.pop(grasp.index)
        f_start, f_goal = _hand_force(scene, grasp, scene.start_pose), _hand_force(scene, grasp, scene.goal_pose)
        score = posture + lever + (10.0 if not np.isfinite(max(f_start, f_goal)) else 0.0)
        heapq.heappush(self._scored, (score, grasp.index, GraspCandidate(grasp, start, goal, f_start, f_goal, score)))
        return None

    def __getitem__(self, k):
        """The k-th best candidate (``IndexError`` past the last), or a list for a slice ``[:n]``;
        ``get`` passes a deadline."""
        if isinstance(k, slice):
            stop = k.stop if k.stop is not None and k.stop >= 0 and (k.start or 0) >= 0 else None
            return list(self)[k] if stop is None else [c for i, c in zip(range(stop), self)][k]
        return self.get(k)

    def __len__(self) -> int:
        """How many candidates there are: checks every grasp (the full filter's work, kept)."""
        while not self.exhausted(len(self.checked)):
            pass
        return len(self.checked)

    def __iter__(self):
        k = 0
        while True:
            try:
                yield self.get(k)
            except IndexError:
                return
            k += 1

    @property
    def remaining_bound(self) -> int:
        """How many candidates there can be at most (the checked ones and those not yet ruled out)."""
        return len(self.checked) + len(self._scored) + len(self._bounds) + len(self.grasps) - self._ranked

    def get(self, k: int, deadline: float | None = None) -> GraspCandidate:
        self.rank(deadline)
        while len(self.checked) <= k:
            best = self._scored[0][:2] if self._scored else None
            if self._bounds and (best is None or self._bounds[0][:2] < best):
                _check_deadline(deadline, f"filtering ({len(self.checked) + len(self._scored)} candidates, "
                                f"{len(self._bounds)} grasps still to check)")
                self._refine()
            elif best is not None:
                self.checked.append(heapq.heappop(self._scored)[2])
                if self.log_candidates:
                    logger.info("%s: candidate %d is grasp #%d, feasible at start and goal (%d of %d grasps checked)",
                                self.scene.name, len(self.checked), self.checked[-1].grasp.index,
                                self._prechecked, len(self.grasps))
            else:
                raise IndexError(k)
        return self.checked[k]

    def exhausted(self, k: int) -> bool:
        """Whether there is no k-th candidate (checking as far as needed to know)."""
        try:
            self.get(k)
        except IndexError:
            return True
        return False


def filter_grasps(scene: Scene, grasps: list | None = None, progress=None, deadline: float | None = None) -> GraspReport:
    """Check every grasp at start and goal; return the candidates (best first) and the rejections (in
    grasp order). Past ``deadline`` (``time.perf_counter()`` seconds), :class:`GraspFilteringTimeout`."""
    lazy = LazyCandidates(scene, grasps, deadline)
    lazy.log_candidates = False
    candidates = []
    while True:
        try:
            candidates.append(lazy.get(len(candidates), deadline))
        except IndexError:
            break
        if progress:
            progress(len(candidates))
    rejected = []
    for grasp, where, check in sorted(lazy.rejected, key=lambda r: r[0].index):
        _check_deadline(deadline, "filtering (the rejections' breakdown)")
        if grasp.index in lazy._passed_start:  # the full check does IK at the start before any test at the goal
            start = _ik_check(scene, grasp, scene.start_pose, lazy.arm)
            if start.status != FEASIBLE:
                where, check = "start", start
        rejected.append((grasp, where, check))
    logger.info("%s: %d of %d grasps feasible at start and goal", scene.name, len(candidates), len(lazy.grasps))
    return GraspReport(candidates, rejected, lazy.grasp_set.infeasible_width if lazy.grasp_set else 0)


def candidate_grasps(scene: Scene) -> list:
    """Grasps feasible at both start and goal, best first (the list the planner walks)."""
    return filter_grasps(scene).candidates
