"""Commands that look at results: ``inspect`` (MCAP summaries, the hand-force and torque plot, CSV),
``render`` (filmstrips and videos), ``render-scenes``, ``view`` (dm_control's viewer) and ``bench``."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from mjcplan.cli.arguments import check_outputs, parent_folder, plan_and_scene, saved_scene, scene_inputs, writable_dir
from mjcplan.cli.plan_commands import ROOT
from mjcplan.errors import MjcplanError, ParameterError
from mjcplan.tasks import builtin_scenes


def cmd_inspect(args) -> int:
    from mjcplan.files import mcapinspect as inspection

    if args.csv and len(args.logs) != 1:
        raise ParameterError("--csv exports one log at a time")
    outputs = [p for p in check_outputs([(args.plot, "--plot"), (args.csv, "--csv")], args.logs) if p is not None]
    summaries = [inspection.summarise(p) for p in args.logs]
    for output in outputs:
        writable_dir(parent_folder(output))
    if args.plot:
        inspection.plot(args.logs, args.plot)
    if args.csv:
        inspection.export_csv(args.logs[0], args.csv)
    if args.json:
        print(json.dumps(summaries if len(summaries) > 1 else summaries[0]))
    else:
        print("\n\n".join(inspection.format_summary(s) for s in summaries))
        if args.plot:
            print(f"plot written to {args.plot}")
        if args.csv:
            print(f"series written to {args.csv}")
    return 0


def cmd_render(args) -> int:
    import numpy as np

    from mjcplan.files.render import filmstrip, render_qpos, save_png

    source = Path(args.source)
    (out,) = check_outputs([(args.out, "--out")], [source])  # and the source's scene's files, once loaded
    video = out.suffix.lower() == ".mp4"
    if out.suffix.lower() not in (".png", ".mp4"):
        raise ParameterError(f"--out must end in .png (filmstrip) or .mp4 (video), got {out.name}")
    if args.frames < 1:
        raise ParameterError(f"--frames must be >= 1, got {args.frames}")
    if video:
        try:
            import imageio  # noqa: F401
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise MjcplanError("an .mp4 needs the video extra: pip install -e '.[video]' (or write a .png filmstrip)") from None
    scene, qpos_list = _render_source(source)
    check_outputs([(out, "--out")], [source, *scene_inputs(scene)])
    writable_dir(out.parent if str(out.parent) else Path("."))
    count = len(qpos_list) if video else args.frames
    picks = np.linspace(0, len(qpos_list) - 1, count).round().astype(int)
    frames = [qpos_list[i] for i in picks]
    poses = np.array([q[scene.object.qpos_adr : scene.object.qpos_adr + 3] for q in frames])
    lookat = poses.mean(axis=0)
    lookat[1] *= 0.6
    images = render_qpos(scene.model, frames, lookat, width=640 if video else 480, height=480 if video else 360,
                         distance=2.8, azimuth=65, elevation=-20)
    if video:
        import imageio

        from mjcplan.atomic import atomic_write

        with atomic_write(out) as tmp, imageio.get_writer(tmp, fps=25, codec="libx264", quality=7) as writer:
            for image in images:
                writer.append_data(image)
        print(f"video of {len(images)} frames written to {out}")
        return 0
    save_png(filmstrip(images, columns=min(args.frames, 3)), out)
    print(f"filmstrip of {args.frames} frames written to {out}")
    return 0


def _render_source(source: Path) -> tuple:
    """(scene, qpos list) of a replay log or a plan file, refused in one line when it has no steps."""
    if source.suffix == ".mcap":
        from mjcplan.files.logfile import read_log
        from mjcplan.files.mcapinspect import FRAME_TOPICS, frames, require_replay_log

        metadata, messages, _ = read_log(source)
        require_replay_log(source, metadata, messages, FRAME_TOPICS)
        scene = saved_scene(metadata.get("scene_path"), metadata.get("scene"))
        if metadata.get("scene_fingerprint", scene.fingerprint) != scene.fingerprint:
            raise MjcplanError(f"{source} was replayed in another scene than {scene.path} (edited since?): replay the plan again")
        return scene, frames(source, messages, scene)
    result, scene = plan_and_scene(source)
    if result.robot_trajectory is None:
        raise MjcplanError("the plan file has no robot trajectory to render")
    if len(result.robot_trajectory.qpos) == 0:
        raise MjcplanError(f"{source} has a trajectory of no steps: nothing to render (plan again with 'mjcplan plan')")
    return scene, list(result.robot_trajectory.qpos)


def cmd_render_scenes(args) -> int:
    from mjcplan.files.render import filmstrip, render_qpos, save_png
    from mjcplan.scene import load_scene
    from mjcplan.scenefiles import scene_files
    from mjcplan.tasks import scene_path

    names = builtin_scenes()
    pictures = [(Path(args.out) / f"{prefix}{name}.png", "--out") for name in names for prefix in ("", "grasps_")]
    check_outputs(pictures, [f for name in names for f in scene_files(scene_path(name))])
    folder = writable_dir(Path(args.out))  # never into the checkout unless asked: --out mjcf/images
    for name in names:
        scene = load_scene(name)
        qs = []
        for pose in (scene.start_pose, scene.goal_pose):
            q = scene.start_qpos.copy()
            q[scene.object.qpos_adr : scene.object.qpos_adr + 7] = pose
            qs.append(q)
        look = 0.5 * (scene.start_pose[:3] + scene.goal_pose[:3])
        look[1] *= 0.6
        distance = 3.4 if scene.object.mass < 3 else 2.4
        save_png(filmstrip(render_qpos(scene.model, qs, look, width=480, height=360, distance=distance, azimuth=65)),
                 folder / f"{scene.name}.png")
        print(f"{folder / (scene.name + '.png')}")
        if args.grasps:
            from mjcplan.files.render import render_grasps
            from mjcplan.grasping.ranking import filter_grasps

            report = filter_grasps(scene)
            checks = [(c.grasp, "feasible") for c in report.candidates]
            checks += [(g, check.status if where == "start" else "feasible") for g, where, check in report.rejected]
            look = scene.start_pose[:3].copy()
            look[1] -= 0.3
            image = render_grasps(scene, checks, scene.start_pose, scene.start_qpos, look,
                                  distance=2.2 if scene.object.mass < 3 else 1.4, azimuth=60, elevation=-35)
            save_png(image, folder / f"grasps_{scene.name}.png")
            print(f"{folder / ('grasps_' + scene.name + '.png')}: {len(report.candidates)} candidates")
    return 0


def cmd_bench(args, rest) -> int:
    if not (ROOT / "benchmarks" / "thickness_table.py").is_file():
        raise MjcplanError("mjcplan bench needs the source checkout (its benchmarks/ folder; cluster workers need only "
                           "the package): run it from a clone installed with pip install -e .")
    module = {"thickness": "thickness_table", "components": "components", "planners": "planner_table"}[args.which]
    return _checkout_benchmarks(module).main(rest)


def _checkout_benchmarks(module: str):
    """The checkout's ``benchmarks.<module>``, imported from its folder (``sys.path`` untouched)."""
    import importlib
    import importlib.util

    if "benchmarks" not in sys.modules:
        folder = ROOT / "benchmarks"
        spec = importlib.util.spec_from_file_location("benchmarks", folder / "__init__.py",
                                                      submodule_search_locations=[str(folder)])
        package = importlib.util.module_from_spec(spec)
        sys.modules["benchmarks"] = package
        spec.loader.exec_module(package)
    return importlib.import_module(f"benchmarks.{module}")


def cmd_view(args) -> int:
    """dm_control's viewer on the task of a scene (planned first, seed 0) or of a plan file, the plan as its policy."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise MjcplanError("no display to open the viewer on (DISPLAY is not set): 'mjcplan render' draws pictures without one")
    if os.environ.get("MUJOCO_GL") != "glfw" or "PYOPENGL_PLATFORM" in os.environ:
        # ``import mjcplan`` chose EGL (headless rendering) for OpenGL in this process; the window needs GLFW's.
        env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
        argv = ["view", args.source, "--grasp", args.grasp] + (["--grip-force", str(args.grip_force)] if args.grip_force is not None else [])
        sys.stdout.flush()
        sys.stderr.flush()
        os.execve(sys.executable, [sys.executable, "-m", "mjcplan.cli", *argv], dict(env, MUJOCO_GL="glfw"))
    from mjcplan import envs
    from mjcplan.scene import load_scene

    source = Path(args.source)
    if source.suffix == ".npz":
        from mjcplan.files.planfile import load_plan

        result, scene_path = load_plan(source)
        scene = load_scene(scene_path)
    else:
        from mjcplan.planning.pipeline import plan

        scene = load_scene(source)
        result = plan(scene, seed=0)
        if not result.success:
            raise MjcplanError(f"{scene.name}: planning failed: {result.reason}")
    policy = envs.PlanPolicy(scene, result, grasp=args.grasp)
    import warnings

    warnings.filterwarnings("ignore", module="glfw")  # GLFW warns as well as failing (and again at exit): one line says it
    try:
        from dm_control.viewer import application

        app = application.Application(title=f"mjcplan view: {scene.name}", width=1280, height=800)
    except Exception as err:
        raise MjcplanError(f"no display the viewer can open a window on (DISPLAY={os.environ.get('DISPLAY')}): {err}") from None
    app.launch(lambda: envs.load(scene, grasp=args.grasp, time_limit=policy.end_time, grip_force=args.grip_force,
                                 initial_qpos=policy.initial_qpos), policy=policy)
    return 0

