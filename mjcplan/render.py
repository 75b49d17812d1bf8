"""Offscreen pictures of scenes and motions (MuJoCo's renderer; set ``MUJOCO_GL=egl`` on a headless machine)."""

from __future__ import annotations

import mujoco
import numpy as np


def _camera(model: mujoco.MjModel, data: mujoco.MjData, lookat, distance=3.2, azimuth=-60.0, elevation=-22.0):
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = lookat
    cam.distance = distance
    cam.azimuth = azimuth
    cam.elevation = elevation
    return cam


def render_qpos(model: mujoco.MjModel, qpos_list, lookat, width=640, height=480, **camera) -> list[np.ndarray]:
    """Render one RGB frame per configuration in ``qpos_list`` (each of length ``model.nq``)."""
    data = mujoco.MjData(model)
    frames = []
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        for qpos in qpos_list:
            data.qpos[:] = qpos
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=_camera(model, data, lookat, **camera))
            frames.append(renderer.render().copy())
    return frames


def filmstrip(frames: list[np.ndarray], columns: int | None = None) -> np.ndarray:
    """Tile frames left to right (and top to bottom when ``columns`` is given)."""
    columns = columns or len(frames)
    rows = -(-len(frames) // columns)
    h, w, _ = frames[0].shape
    sheet = np.full((rows * h, columns * w, 3), 255, dtype=np.uint8)
    for i, frame in enumerate(frames):
        r, c = divmod(i, columns)
        sheet[r * h : (r + 1) * h, c * w : (c + 1) * w] = frame
    return sheet


def save_png(image: np.ndarray, path) -> None:
    """Write an RGB array as PNG (through matplotlib, already a dependency)."""
    import matplotlib.image

    matplotlib.image.imsave(str(path), image)
