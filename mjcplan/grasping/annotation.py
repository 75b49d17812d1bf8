"""Antipodal grasp annotation on the object mesh (paper Sec. IV.B, Fig. 5b), in the object frame,
deterministic for a seed and cached on disk:

1. sample points on the object mesh; from each point p with outward normal n cast a ray along −n; the
   first hit q is the opposite surface. (p, q) is antipodal when q's normal is within ``cone`` of −n;
   its width |q − p| must fit the gripper (0-84 mm less 2 mm clearance), otherwise it is counted as
   ``infeasible width`` (a tatami's 82 cm and 164 cm spans, a cabinet's 29 cm depth);
2. the grasp closes along y = (q − p)/|q − p| about the centre c = (p + q)/2; approach directions z are
   taken around y every ``approach_step``; the TCP frame is (x = y × z, y, z) at c;
3. the pads must sit on material: the material's edge must lie behind the TCP (along −z) between
   ``min_depth`` and ``max_depth`` (beyond which the palm would hit the face); the gripper's own geometry
   (palm, fingers, fully open) must not intersect the object (:mod:`mjcplan.grasping.overlap`);
4. grasps are binned by centre (``spacing``) and approach, keeping in each bin the one whose depth is
   closest to ``target_depth``."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import logging
import os
from pathlib import Path

import mujoco
import numpy as np
import trimesh

from mjcplan.errors import MjcplanError, ParameterError
from mjcplan.grasping.feasibility import WIDTH_CLEARANCE
from mjcplan.grasping.grasps import Grasp, GraspSet, check_deadline
from mjcplan.grasping.overlap import GripperObjectTest
from mjcplan.grasping.rays import first_hits, first_hits_near_first
from mjcplan.poses import UNIT_QUAT_TOLERANCE, compose, make_pose
from mjcplan.robot.kinematics import ArmModel
from mjcplan.scene import Scene

# Annotation costs about 0.12 ms and 25 kB per object face (measured: 16k faces 2.4 s, 99k faces 12.5 s and
# 2.1 GB); meshes above this are refused with a one-line message that says how to decimate them.
MAX_ANNOTATION_FACES = 20000

logger = logging.getLogger(__name__)


# ---------------------------------------------------------------------------------------------- annotation


# The cache entry's own format: poses (n, 7), widths (n,), depths (n,), infeasible_width, version. An entry
# without a version is of version 1 (the same arrays).
CACHE_VERSION = 1
CACHE_ARRAYS = ("poses", "widths", "depths", "infeasible_width")


def cache_dir() -> Path | None:
    """The grasp cache's folder: ``$MJCPLAN_CACHE`` (``~`` expanded, made absolute), or ``~/.cache/mjcplan``
    when it is unset or empty; None (no cache, said once) when that is a file or no home is known."""
    return _cache_folder(os.environ.get("MJCPLAN_CACHE", "").strip(), os.environ.get("HOME"), os.getcwd())


@functools.lru_cache(maxsize=None)
def _cache_folder(value: str, home, cwd) -> Path | None:
    """The folder for one value of ``$MJCPLAN_CACHE`` (and the home and working folders it may be relative
    to), validated once."""
    try:
        folder = (Path(value).expanduser() if value else Path.home() / ".cache" / "mjcplan").absolute()
    except RuntimeError as err:  # no home folder to expand ~ or find ~/.cache in
        logger.warning("no grasp cache (%s): set MJCPLAN_CACHE to a folder to keep annotations between runs", err)
        return None
    for parent in (folder, *folder.parents):
        if os.path.exists(parent):  # (never an OSError, for a name too long either)
            if not os.path.isdir(parent):
                logger.warning("no grasp cache: %s is a file, not a folder: set MJCPLAN_CACHE to a folder", parent)
                return None
            break
    return folder


def _read_cache(path: Path, opening: float):
    """(grasps, infeasible_width) of a cache entry, or None when there is none; an entry that is not whole
    (not a zip, cut short, missing or malformed arrays, NaN, another version) is discarded with a warning
    (and rebuilt by the caller): a cache is a speed-up, never a source of failure."""
    if not os.path.isfile(path):  # (a FIFO is not read: np.load would wait on it for ever)
        return None
    try:
        with np.load(path, allow_pickle=False) as stored:
            arrays = {k: np.asarray(stored[k]) for k in CACHE_ARRAYS}
            version = stored["version"] if "version" in stored.files else CACHE_VERSION
        problem = _cache_problem(arrays, version, opening)
    except Exception as err:  # noqa: BLE001 - EOFError, BadZipFile, KeyError, ValueError, OSError, ...: all "not whole"
        problem = f"{type(err).__name__}: {err}".splitlines()[0][:120]
    if problem is None:
        poses, widths, depths = arrays["poses"].astype(float), arrays["widths"].astype(float), arrays["depths"].astype(float)
        grasps = [Grasp(p, float(w), float(d), i) for i, (p, w, d) in enumerate(zip(poses, widths, depths))]
        return grasps, int(arrays["infeasible_width"])
    logger.warning("grasp cache entry %s discarded (%s): annotating again", path, problem)
    with contextlib.suppress(OSError):
        path.unlink()
    return None


def _cache_problem(arrays: dict, version, opening: float) -> str | None:
    """What is wrong with a cache entry's arrays, or None."""
    poses, widths, depths, wide = (arrays[k] for k in CACHE_ARRAYS)
    if np.ndim(version) != 0 or not np.issubdtype(np.asarray(version).dtype, np.integer) or int(version) != CACHE_VERSION:
        return f"version {version}, this mjcplan writes {CACHE_VERSION}"
    if any(a.dtype.kind not in "fiu" for a in (poses, widths, depths, wide)):
        return "arrays that are not numbers"
    n = len(poses) if poses.ndim == 2 else -1
    if poses.shape != (n, 7) or widths.shape != (n,) or depths.shape != (n,) or wide.shape != ():
        return f"shapes {poses.shape}, {widths.shape}, {depths.shape}, {wide.shape}"
    if not (np.all(np.isfinite(poses)) and np.all(np.isfinite(widths)) and np.all(np.isfinite(depths))):
        return "NaN or infinite values"
    if n and np.max(np.abs(np.linalg.norm(poses[:, 3:], axis=1) - 1.0)) > UNIT_QUAT_TOLERANCE:
        return "quaternions not of unit norm"
    if np.any(widths <= 0) or np.any(widths > opening) or np.any(depths < 0) or int(wide) < 0:
        return "widths, depths or counts out of range"
    return None


def gripper_boxes(arm: ArmModel) -> list:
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
    boxes = gripper_boxes(arm or ArmModel(scene))
    folder = cache_dir() if use_cache else None
    cache = folder / f"grasps-{_annotation_key(mesh, params, boxes)}.npz" if folder is not None else None
    stored = _read_cache(cache, scene.robot.gripper_max_opening) if cache is not None else None
    if stored is not None:
        return GraspSet(stored[0], stored[1], params)
    faces = len(mesh.faces)
    if faces > max_faces:
        raise ParameterError(
            f"the object mesh of {scene.name} has {faces} faces, over grasp annotation's budget of {max_faces} (about "
            f"{faces * 0.12e-3:.0f} s and {faces * 25e-6:.1f} GB): decimate it to at most {max_faces} faces, e.g. "
            f"trimesh's mesh.simplify_quadric_decimation(face_count={max_faces}) (pip install fast-simplification) or "
            "Blender's Decimate modifier")
    check_deadline(deadline, "annotation")
    max_width = scene.robot.gripper_max_opening - 2 * WIDTH_CLEARANCE
    points, closing, widths, infeasible_width = _antipodal_pairs(mesh, params, max_width, deadline)
    centres, axes, approaches, depths, widths = _best_per_bin(mesh, points, closing, widths, params, deadline)
    # The gripper's own geometry only for the bins' winners (the expensive test).
    check_deadline(deadline, "annotation")
    tcps, rots = _winner_frames(centres, axes, approaches)
    cut = GripperObjectTest(scene, boxes).cuts(tcps, rots)
    kept = [(tcp.copy(), width, depth) for tcp, width, depth, out in zip(tcps, widths.tolist(), depths.tolist(), cut) if not out]
    grasps = [Grasp(tcp, width, depth, idx) for idx, (tcp, width, depth) in enumerate(kept)]
    if cache is not None:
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
                     widths=np.array([g.width for g in grasps]).reshape(-1), depths=np.array([g.depth for g in grasps]).reshape(-1),
                     infeasible_width=infeasible_width, version=CACHE_VERSION)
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
    hit_points, ray_ids, hit_faces = first_hits_near_first(mesh, origins, -normals, deadline, max_width + 1e-3)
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
    exits, exit_ray, _ = first_hits(mesh, ray_centres, -approaches, deadline, need_faces=False,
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

