"""Read MCAP logs back: summaries, peaks against limits, the paper's Fig. 8 plot, CSV export (each
output written whole or not at all, :func:`mjcplan.atomic.atomic_write`), the configurations a filmstrip
shows. A log that is not an mjcplan replay log (another program's MCAP), has no samples, or whose
messages lack what mjcplan writes is one :class:`~mjcplan.errors.MjcplanError` line saying what is missing."""

from __future__ import annotations

import contextlib
import csv
from pathlib import Path

import numpy as np

from mjcplan.atomic import atomic_write, refuse_inputs, save_figure
from mjcplan.bodies import ARM_JOINTS
from mjcplan.errors import MjcplanError
from mjcplan.files.logfile import read_log
from mjcplan.outcomes import times_limit

SUMMARY_TOPICS = ("/joint_torques", "/hand_wrench", "/object_pose")  # what a summary, a plot and a CSV read
FRAME_TOPICS = ("/joint_states", "/object_pose")  # what a filmstrip of a log reads


def require_replay_log(path, metadata: dict, messages: dict, topics=SUMMARY_TOPICS) -> None:
    """Refuse, in one line saying what is missing, a log that is not an mjcplan replay log (another program's
    MCAP) or has no samples on ``topics``."""
    missing = [topic for topic in topics if not messages.get(topic)]
    if "scene" not in metadata and len(missing) == len(topics):
        found = ", ".join(sorted(messages)[:4]) or "none"
        raise MjcplanError(f"'{path}' is not an mjcplan replay log: it has no 'mjcplan' metadata and no {', '.join(topics)} "
                           f"messages (its topics: {found}): inspect the logs 'mjcplan replay --log' writes")
    if missing:
        raise MjcplanError(f"'{path}' has no {', '.join(missing)} samples, which an mjcplan replay log has: write the log "
                           "again with 'mjcplan replay --log'")


@contextlib.contextmanager
def _messages_of(path):
    """Messages that lack what mjcplan writes (a field, a number) are one line, not a KeyError."""
    try:
        yield
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as err:
        what = f"no field {err}" if isinstance(err, KeyError) else f"{type(err).__name__}: {err}".splitlines()[0][:80]
        raise MjcplanError(f"'{path}' is not an mjcplan replay log: its messages have {what}") from None


def summarise(path) -> dict:
    """Channels, counts, duration, metadata, per-joint peak torque vs limit, peak hand force, verdict."""
    metadata, messages, schemas = read_log(path)
    require_replay_log(path, metadata, messages)
    with _messages_of(path):
        return _summary(path, metadata, messages, schemas)


def _summary(path, metadata: dict, messages: dict, schemas: dict) -> dict:
    times = [t for series in messages.values() for t, _ in series]
    torques = np.array([m["torque"] for _, m in messages.get("/joint_torques", [])]).reshape(-1, 7)
    limits = np.array(messages["/joint_torques"][0][1]["limit"]) if "/joint_torques" in messages else np.full(7, np.nan)
    peak = np.abs(torques).max(axis=0) if len(torques) else np.full(7, np.nan)
    hand = [m["hand_force_norm"] for _, m in messages.get("/hand_wrench", [])]
    predicted = [m["predicted_force_norm"] for _, m in messages.get("/hand_wrench", [])]
    ratio = peak / limits
    within = bool(np.all(ratio <= 1.0))
    over = [f"joint{j + 1} {times_limit(r)}" for j, r in enumerate(ratio) if r > 1.0]
    verdict = ("torques within limits" if within else "over the torque limits: " + ", ".join(over))
    if "report.verdict" in metadata:  # the replay's own verdict: torques, in-hand slip, payload, goal after hold and release
        verdict = metadata["report.verdict"]
    slip = [m.get("in_hand_slip", np.nan) for _, m in messages.get("/object_pose", []) if m.get("phase") in ("move", "hold")]
    slip_rotation = [m.get("in_hand_rotation", np.nan) for _, m in messages.get("/object_pose", []) if m.get("phase") in ("move", "hold")]
    grasp = [[m["grasp_force"][k] for k in "xyz"] + [m["grasp_torque"][k] for k in "xyz"]
             for _, m in messages.get("/hand_wrench", []) if "grasp_force" in m]
    return {
        "path": str(path),
        "channels": {topic: {"schema": schemas.get(topic, ""), "messages": len(series)} for topic, series in sorted(messages.items())},
        "duration": (max(times) - min(times)) if times else 0.0,
        "metadata": metadata,
        "joints": [{"joint": name, "peak_torque": float(p), "limit": float(l), "ratio": float(r)}
                   for name, p, l, r in zip(ARM_JOINTS, peak, limits, ratio)],
        "peak_hand_force": float(max(hand)) if hand else float("nan"),
        "peak_hand_force_predicted": float(max(predicted)) if predicted else float("nan"),
        "within_limits": within,
        "grasp_model": metadata.get("grasp_model", "?"),
        "in_hand_slip": float(np.nanmax(slip)) if slip else float("nan"),
        "in_hand_rotation": float(np.nanmax(slip_rotation)) if slip_rotation else float("nan"),
        "peak_grasp_wrench": np.abs(np.array(grasp)).max(axis=0).tolist() if grasp else [float("nan")] * 6,
        "verdict": verdict,
        "nonfinite_values": int(metadata.get("report.nonfinite_values", 0)),
    }


def format_summary(summary: dict) -> str:
    meta = summary["metadata"]
    lines = [f"{summary['path']}: {meta.get('scene', '?')}, {meta.get('variant', '?')}, torque limits {meta.get('torque_limits', '?')}, "
             f"{summary['duration']:.1f} s"]
    lines.append("channels: " + ", ".join(f"{t} ({c['schema']}) x{c['messages']}" for t, c in summary["channels"].items()))
    lines.append("metadata: " + ", ".join(f"{k}={v}" for k, v in sorted(meta.items()) if not k.startswith("report.")))
    lines.append("joint    peak |tau| (N m)  limit (N m)  ratio   (over the log's samples; the verdict's peaks are over every physics step)")
    for j in summary["joints"]:
        flag = "  OVER" if j["ratio"] > 1.0 else ""
        lines.append(f"{j['joint']:<8} {j['peak_torque']:>16.2f}  {j['limit']:>11.0f}  {j['ratio']:>5.2f}{flag}")
    lines.append(f"peak hand force: {summary['peak_hand_force']:.1f} N measured, {summary['peak_hand_force_predicted']:.1f} N planned "
                 "(the log's samples, every phase; the verdict's: move and hold, every physics step)")
    lines.append(f"grasp ({summary['grasp_model']}): in-hand slip {summary['in_hand_slip'] * 1000:.1f} mm / "
                 f"{np.degrees(summary['in_hand_rotation']):.1f} deg; peak wrench at the TCP (gripper frame) |F| "
                 + " ".join(f"{v:.1f}" for v in summary["peak_grasp_wrench"][:3]) + " N, |tau| "
                 + " ".join(f"{v:.2f}" for v in summary["peak_grasp_wrench"][3:]) + " N m")
    if summary["nonfinite_values"]:
        lines.append(f"warning: the replay produced {summary['nonfinite_values']} NaN or infinite values; the log holds "
                     "0 for a NaN and the largest float for an infinity")
    lines.append(f"verdict: {summary['verdict']}")
    return "\n".join(lines)


def _series(path):
    metadata, messages, _ = read_log(path)
    require_replay_log(path, metadata, messages)
    with _messages_of(path):
        return _arrays(messages)


def _arrays(messages: dict):
    t = np.array([t for t, _ in messages["/joint_torques"]])
    torques = np.array([m["torque"] for _, m in messages["/joint_torques"]])
    limits = np.array(messages["/joint_torques"][0][1]["limit"])
    hand = np.array([[m["hand_force"][k] for k in "xyz"] for _, m in messages["/hand_wrench"]])
    predicted = np.array([m["predicted_force_norm"] for _, m in messages["/hand_wrench"]])
    payload = messages["/hand_wrench"][0][1]["payload_force"]
    error = np.array([m["position_error"] for _, m in messages["/object_pose"]])
    phases = [m.get("phase", "") for _, m in messages["/object_pose"]]
    if torques.shape != (len(t), 7) or hand.shape != (len(t), 3) or len(predicted) != len(t) or len(error) != len(t):
        raise ValueError(f"series of different lengths ({len(t)} torques, {len(hand)} hand forces, {len(error)} poses)")
    return t, torques, limits, hand, predicted, payload, error, phases


def frames(path, messages: dict, scene) -> list:
    """The scene's qpos at every logged sample of a replay log (its joints and the object's pose)."""
    require_replay_log(path, {"scene": ""}, messages, FRAME_TOPICS)
    with _messages_of(path):
        qpos_list = []
        for (_, joints), (_, pose) in zip(messages["/joint_states"], messages["/object_pose"]):
            qpos = scene.start_qpos.copy()
            for joint in joints["joints"]:
                qpos[scene.model.joint(joint["name"]).qposadr[0]] = joint["position"]
            p, o = pose["pose"]["position"], pose["pose"]["orientation"]
            qpos[scene.object.qpos_adr : scene.object.qpos_adr + 7] = [p["x"], p["y"], p["z"], o["w"], o["x"], o["y"], o["z"]]
            qpos_list.append(qpos)
    return qpos_list


def plot(paths, out) -> Path:
    """The paper's Fig. 8: hand force, then the joint torques in groups J1-2, J3-5, J6-7 with the limits
    dashed; one column per log (with-table and without-table side by side when given two)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    refuse_inputs([(out, "the plot")], list(paths))
    groups = ((0, 1), (2, 3, 4), (5, 6))
    fig, axes = plt.subplots(4, len(paths), figsize=(5.5 * len(paths), 9), squeeze=False, sharex="col")
    for col, path in enumerate(paths):
        t, torques, limits, hand, predicted, payload, _, _ = _series(path)
        meta, _, _ = read_log(path)
        ax = axes[0, col]
        ax.plot(t, np.linalg.norm(hand, axis=1), label="measured |F_h|")
        ax.plot(t, predicted, label="planned |F_h|", alpha=0.8)
        ax.axhline(payload, color="k", ls="--", lw=1, label="payload")
        ax.set_ylabel("hand force (N)")
        ax.set_title(f"{meta.get('scene', '')}: {meta.get('variant', '')}")
        ax.legend(fontsize=8)
        for row, group in enumerate(groups, start=1):
            ax = axes[row, col]
            for j in group:
                line, = ax.plot(t, torques[:, j], label=f"J{j + 1}")
                ax.axhline(limits[j], color=line.get_color(), ls="--", lw=0.8)
                ax.axhline(-limits[j], color=line.get_color(), ls="--", lw=0.8)
            ax.set_ylabel("torque (N m)")
            ax.legend(fontsize=8, loc="upper right")
        axes[-1, col].set_xlabel("time (s)")
    fig.tight_layout()
    return save_figure(fig, out, dpi=100)


def export_csv(path, out) -> Path:
    refuse_inputs([(out, "the CSV")], [path])
    t, torques, limits, hand, predicted, payload, error, phases = _series(path)
    out = Path(out)
    with atomic_write(out) as tmp, open(tmp, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["time"] + [f"tau_{n}" for n in ARM_JOINTS] + ["hand_fx", "hand_fy", "hand_fz", "hand_force",
                                                                       "planned_hand_force", "object_position_error", "phase"])
        for i in range(len(t)):
            writer.writerow([f"{t[i]:.4f}", *[f"{v:.4f}" for v in torques[i]], *[f"{v:.4f}" for v in hand[i]],
                             f"{np.linalg.norm(hand[i]):.4f}", f"{predicted[i]:.4f}", f"{error[i]:.5f}", phases[i]])
    return out
