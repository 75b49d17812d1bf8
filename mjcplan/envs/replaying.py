"""Physical replay of a plan in MuJoCo (the paper's simulated verification, Sec. VI.C).

A replay is the plan's policy run in the task's environment (:mod:`mjcplan.envs`), measured:

**Model** (:func:`mjcplan.envs.build_physics_model`, an :class:`mujoco.MjSpec` edit of the scene, no second
scene file): the compliance hinges are live; environment bodies named in ``remove`` (``("table",)``) are
deleted; the object is held by the fingers through friction at the gripper's grip force (``grasp="friction"``,
the default) or by a weld (``"weld"``: the rigid-attachment idealisation of the paper's table-removed
comparison, "the robot followed the same motion"; its report and log say ``grasp_model="weld"``).
``torque_limits="enforced"`` keeps the arm motors' force ranges (they saturate, as the real robot's would);
``"reported"`` removes them to show the torque the motion needs.

**Timing** (:class:`ReplayTiming`): phases ``close`` (the fingers close on the object resting on its
support), ``move`` (the planned motion, quasi-static: the object at most 5 cm/s and 0.2 rad/s, the arm
joints 0.3 rad/s, the base 5 cm/s; the arm's reference is the cubic Hermite through the trajectory's poses,
so its velocity is continuous, and its speed ramps up from rest over the first 0.3 s and down over the
last), ``hold`` (1 s at the goal), ``release`` (0.5 s of relax, in which the arm yields to the wrench its F/T
sensor measures until the hand presses on the object with nothing; then the fingers open over 0.3 s, and the
hand backs off 5 cm on a straight line, out along its approach axis or, where that would touch the object or
the environment, across the pads' faces (:mod:`mjcplan.envs.backoff`), a smoothstep no faster than the move), ``rest`` (1 s: the object
must stay at the goal by itself). A velocity step in the reference is K_d Δq̇ of torque in one physics step, which the per-step
peaks below see: the piecewise-linear reference of earlier versions put the flip's J2 at 1.01 of its limit
for 2 ms, against the 0.95 the motion stage planned.

**Control** (:class:`mjcplan.envs.PlanPolicy`): computed torque on the arm motors, τ = bias(q, q̇) + J_pᵀ F̂_h
+ J_rᵀ τ̂_h + K_p (q_ref − q) + K_d (q̇_ref − q̇), every physics step, from the environment's observations.
The base holds ``base_x`` with its position actuator. The replay runs the whole schedule: an object that
drops does not end it (``drop_terminates=False``), so the report says where the object ended.

**Measurement** (:class:`Measurements`): of the environment's observations at every physics step, exactly
as a plain ``dm_env`` loop receives them (so anyone's controller run in the environment is measured the same
way); the peaks are over every step, not over the log's ``log_rate`` samples (sampled at 25 Hz, a peak
between two samples was missed: without the table the lower cabinet's J4 read 0.95 of its limit, per
step 1.05): joint torques are the arm actuators' forces; the hand wrench comes from the F/T sensor at the
flange, moved to the TCP and corrected for the gripper's own weight; the in-hand pose is the TCP pose in
the object frame: where the pads took hold (the move's first step) against the planned grasp is the grasp
offset (the compliant base leans before the fingers close: 1-4 mm on the four tasks), and the in-hand slip
counts from there (it once counted from the planned grasp, and the lean used 4 of its 5 mm). Forces are those of the step that led to the instant (dm_control's
``legacy_step``); the log's contacts are read after an ``mj_forward`` at the state reached.
:class:`ReplayReport` summarises them; its verdict says whether the plan held.
"""

from __future__ import annotations

import time
from dataclasses import replace

import mujoco
import numpy as np

from mjcplan.envs.execution import perturbed_start
from mjcplan.envs.measurements import Measurements, ReplayReport, variant_name
from mjcplan.envs.model import check_grip_force
from mjcplan.envs.policy import PlanPolicy
from mjcplan.envs.schedule import ReplayTiming
from mjcplan.envs.task import load
from mjcplan.errors import ParameterError
from mjcplan.files.replaylog import ReplayLogger, json_list
from mjcplan.scene import Scene


def _metadata(scene: Scene, plan, trajectory, remove, torque_limits, grasp, grip_force, path_steps, extra) -> dict:
    from mjcplan import __version__

    meta = {"scene": scene.name, "scene_path": str(scene.path.resolve()), "variant": variant_name(remove),
            "torque_limits": torque_limits, "grasp_model": grasp, "grip_force": grip_force, "seed": plan.seed,
            "thickness": plan.thickness_mode, "sampler": plan.sampler, "grasp": plan.grasp.index,
            "mujoco": mujoco.__version__, "mjcplan": __version__, "path_steps": path_steps,
            "trajectory": "optimised" if trajectory.torque_limited else "sequential IK"}
    meta.update(extra or {})
    return meta


def _check_replay_arguments(scene, plan, remove, trajectory, log_rate, grip_force):
    """replay()'s arguments, each checked before any work: (remove as a tuple of names, the trajectory)."""
    from mjcplan.errors import check_number

    if not isinstance(scene, Scene):
        raise ParameterError(f"scene must be a Scene (mjcplan.load_scene), not {type(scene).__name__}")
    if not hasattr(plan, "robot_trajectory") or not hasattr(plan, "object_path"):
        raise ParameterError(f"plan must be a ManipulationPlan (mjcplan.plan, or planfile.load_plan for a file), not {type(plan).__name__}")
    if isinstance(remove, str):
        raise ParameterError(f"remove is a tuple of body names, e.g. remove=({remove!r},), not the string {remove!r}")
    try:
        remove = tuple(dict.fromkeys(remove or ()))  # None: nothing removed; a name given twice: once
    except TypeError:
        raise ParameterError(f"remove is a tuple of environment body names, not {remove!r}") from None
    for name in remove:
        if name not in scene.removable_bodies:
            raise ParameterError(f"cannot remove {name!r}: the scene's environment bodies are {', '.join(scene.removable_bodies)}")
    trajectory = trajectory or plan.robot_trajectory
    if trajectory is None or len(trajectory.qpos) == 0 or plan.grasp is None:
        raise ParameterError("the plan has no robot trajectory to replay: plan with optimise_motion=True and check plan.success")
    if plan.scene_name != scene.name:
        raise ParameterError(f"the plan was made for scene {plan.scene_name!r}, not {scene.name!r}: replay it in its own scene")
    qpos = np.asarray(trajectory.qpos)
    if qpos.ndim != 2 or qpos.shape[1] != scene.model.nq or len(qpos) != len(plan.object_path):
        raise ParameterError(f"the trajectory's qpos has shape {qpos.shape}, the scene needs ({len(plan.object_path)}, "
                             f"{scene.model.nq}): one row per object path step, in the scene's qpos layout")
    for name, values in (("trajectory qpos", qpos), ("object path", plan.object_path), ("hand forces", plan.hand_forces)):
        if not np.all(np.isfinite(np.asarray(values, dtype=float))):
            raise ParameterError(f"the plan's {name} contains NaN or infinite values: it cannot be replayed; plan again")
    check_number(log_rate, "log_rate", minimum=0, inclusive=False, what="a positive number of samples per second")
    check_grip_force(grip_force)
    return remove, trajectory


def replay(scene: Scene, plan, remove=(), torque_limits: str = "reported", grasp: str = "friction",
           grip_force: float | None = None, log_path=None, trajectory=None, log_rate: float = 25.0,
           timing: ReplayTiming = ReplayTiming(), progress=None, metadata=None,
           fail_after_steps: int | None = None, perturbation=None, retarget: bool = True) -> ReplayReport:
    """Replay ``plan`` (its ``robot_trajectory``, or ``trajectory``) in physics; see the module docstring.

    ``perturbation`` (:class:`~mjcplan.envs.uncertainty.Perturbation`) replays it in a world with that model
    error, the object displaced and settled; ``retarget`` then re-targets the plan to the object's observed
    pose before the grasp (:mod:`mjcplan.envs.execution`); the report's ``execution`` says what was done.

    ``fail_after_steps`` raises after that many physics steps (for testing interrupted logs)."""
    remove, trajectory = _check_replay_arguments(scene, plan, remove, trajectory, log_rate, grip_force)
    policy = PlanPolicy(scene, plan, grasp=grasp, trajectory=trajectory, timing=timing)
    env = load(scene, remove, grasp, torque_limits=torque_limits, grip_force=grip_force,
               initial_qpos=policy.initial_qpos, drop_terminates=False, perturbation=perturbation, reward=False)
    physics = env.physics
    model, data = physics.model.ptr, physics.data.ptr
    start = None
    if perturbation is not None:
        start = perturbed_start(scene, model, replace(plan, robot_trajectory=trajectory), policy.initial_qpos,
                                perturbation, retarget)
        plan, trajectory = start.plan, start.plan.robot_trajectory
        policy = PlanPolicy(scene, plan, grasp=grasp, trajectory=trajectory, timing=timing, approach_from=start.initial_qpos)
        env.task.initial_qpos = start.initial_qpos
    force = float(model.actuator_forcerange[model.actuator("gripper").id, 1]) if grasp == "friction" else float("nan")
    measure = Measurements(scene, model, plan)
    writer = None
    if log_path is not None:
        meta = _metadata(scene, plan, trajectory, remove, torque_limits, grasp, force, len(plan.object_path), metadata)
        writer = ReplayLogger(log_path, meta, model, scene)
    log_every = max(1, int(round(1.0 / (log_rate * model.opt.timestep))))
    steps = int(np.ceil(policy.end_time / model.opt.timestep))
    wall0 = time.perf_counter()
    task = env.task
    measure.use_layout(task.observation_slices)
    try:
        with physics.suppress_physics_errors():  # a diverging replay is still measured (and fails), not raised
            env.reset()
            policy.reset()
            # The environment's step without its observation, reward and time step: the task steps, the
            # policy and the measurements read MuJoCo's sensordata where it is (docs/design.md §9).
            obs, sensordata = task.live_observation(), data.sensordata
            act, step_task, record = policy.act, task.step, measure.record
            for step in range(steps):
                if fail_after_steps is not None and step >= fail_after_steps:
                    raise RuntimeError("replay interrupted (injected failure)")
                step_task(act(obs), physics)
                record(sensordata, obs, policy)
                if step % log_every and step != steps - 1:
                    continue
                if progress and step % (log_every * 50) == 0:
                    progress(data.time, policy.end_time)
                if writer is not None:
                    sample = measure.sample(obs, policy)
                    # The log reads the contacts and their forces from the state reached: mj_step1 left its
                    # positions and velocities, so only the acceleration stage (the constraint forces) runs
                    # again, without the sensors: the next step acts on them as the step left them.
                    mujoco.mj_forwardSkip(model, data, mujoco.mjtStage.mjSTAGE_VEL, 1)
                    writer.log(data, sample)
        report = measure.report(task.get_observation(physics), remove, torque_limits, grasp, force,
                                time.perf_counter() - wall0)
        if start is not None:
            report.execution = start.to_dict(scene)
        if writer is not None:
            report.log_path = str(writer.close(_summary(report)))
            report.message_counts = dict(writer.counts)
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    return report


def _summary(report: ReplayReport) -> dict:
    """The log's ``mjcplan.report`` metadata record."""
    return {"verdict": report.verdict, "grasp_model": report.grasp_model,
            "peak_torque_ratio": json_list(report.peak_torque_ratio), "peak_hand_force": f"{report.peak_hand_force:.3f}",
            "in_hand_slip": f"{report.in_hand_slip:.5f}", "in_hand_rotation": f"{report.in_hand_rotation:.5f}",
            "grasp_offset": f"{report.grasp_offset:.5f}", "grasp_offset_rotation": f"{report.grasp_offset_rotation:.5f}",
            "peak_grasp_wrench": json_list(report.peak_grasp_wrench),
            "goal_position_error": f"{report.goal_position_error:.4f}", "goal_rotation_error": f"{report.goal_rotation_error:.4f}",
            "rest_position_error": f"{report.rest_position_error:.4f}", "rest_rotation_error": f"{report.rest_rotation_error:.4f}",
            "hand_force_after_release": f"{report.hand_force_after_release:.3f}"}
