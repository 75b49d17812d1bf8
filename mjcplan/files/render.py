"""Offscreen pictures of scenes and motions (MuJoCo's renderer; set ``MUJOCO_GL=egl`` on a headless machine)."""

from __future__ import annotations

import mujoco
import numpy as np

from mjcplan.errors import ParameterError
from mjcplan.planning.check import SceneCheck
from mjcplan.scene import Scene


def _camera(lookat, distance=3.2, azimuth=-60.0, elevation=-22.0):
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = lookat
    cam.distance = distance
    cam.azimuth = azimuth
    cam.elevation = elevation
    return cam


def render_qpos(model: mujoco.MjModel, qpos_list, lookat, width=640, height=480, **camera) -> list[np.ndarray]:
    """Render one RGB frame per configuration in ``qpos_list`` (each of length ``model.nq``, finite)."""
    for qpos in qpos_list:
        if np.shape(qpos) != (model.nq,) or not np.all(np.isfinite(qpos)):
            raise ParameterError(f"a configuration to render must be {model.nq} finite numbers, got shape {np.shape(qpos)}")
    data = mujoco.MjData(model)
    frames = []
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        for qpos in qpos_list:
            data.qpos[:] = qpos
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=_camera(lookat, **camera))
            frames.append(renderer.render().copy())
    return frames


def filmstrip(frames: list[np.ndarray], columns: int | None = None) -> np.ndarray:
    """Tile frames left to right (and top to bottom when ``columns`` is given)."""
    if not len(frames):
        raise ParameterError("a filmstrip needs at least one frame")
    columns = columns or len(frames)
    rows = -(-len(frames) // columns)
    h, w, _ = frames[0].shape
    sheet = np.full((rows * h, columns * w, 3), 255, dtype=np.uint8)
    for i, frame in enumerate(frames):
        r, c = divmod(i, columns)
        sheet[r * h : (r + 1) * h, c * w : (c + 1) * w] = frame
    return sheet


def save_png(image: np.ndarray, path) -> None:
    """Write an RGB array as PNG (through matplotlib, already a dependency), whole or not at all
    (:func:`mjcplan.atomic.atomic_write`)."""
    import matplotlib.image

    from mjcplan.atomic import atomic_write

    with atomic_write(path) as tmp:
        matplotlib.image.imsave(str(tmp), image, format="png")


GRASP_COLOURS = {  # the paper's Fig. 5b: original colour = feasible, red = collided, yellow = unreachable
    "feasible": (0.1, 0.8, 0.2, 1.0),
    "collided": (0.9, 0.1, 0.1, 1.0),
    "unreachable": (1.0, 0.85, 0.0, 1.0),
    "infeasible width": (0.5, 0.5, 0.5, 1.0),
}


def render_grasps(scene, checks, pose, qpos, lookat, width=800, height=600, **camera) -> np.ndarray:
    """Render the scene with each grasp drawn as a short stick along its approach, ending at the TCP,
    coloured by its status. ``checks`` is a list of (Grasp, status)."""
    model = scene.model
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        renderer.update_scene(data, camera=_camera(lookat, **camera))
        for grasp, status in checks:
            tcp = grasp.tcp_pose(pose)
            from mjcplan.poses import rotation

            approach = rotation(tcp).apply([0.0, 0.0, 1.0])
            user = renderer.scene
            if user.ngeom >= user.maxgeom:
                break
            geom = user.geoms[user.ngeom]
            mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.zeros(9),
                                np.array(GRASP_COLOURS[status], dtype=np.float32))
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.004, tcp[:3] - 0.06 * approach, tcp[:3])
            user.ngeom += 1
        return renderer.render().copy()


def render_check(scene: Scene, check: SceneCheck, width: int = 640, height: int = 480) -> np.ndarray:
    """The start and the goal side by side, every grasp drawn at its pose coloured by its outcome there."""
    size = float(np.max(scene.object.mesh.extents))
    frames = []
    for index, pose in enumerate((scene.start_pose, scene.goal_pose)):
        qpos = scene.start_qpos.copy()
        qpos[scene.object.qpos_adr : scene.object.qpos_adr + 7] = pose
        checks = [(grasp, outcome[index].status) for grasp, *outcome in check.outcomes]
        # From beyond the object, looking back towards the robot (which then hides nothing), 30 deg to one side.
        away = pose[:2] - np.array([np.clip(pose[0], *scene.robot.base_range), 0.0])
        azimuth = np.degrees(np.arctan2(-away[1], -away[0])) + 30.0 if np.linalg.norm(away) > 1e-6 else 60.0
        frames.append(render_grasps(scene, checks, pose, qpos, pose[:3], width=width, height=height,
                                    distance=max(1.2, 1.6 * size), azimuth=azimuth, elevation=-40))
    return filmstrip(frames)
