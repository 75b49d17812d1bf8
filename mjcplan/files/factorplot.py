"""The picture of a Monte Carlo verification: each trial's outcome against each factor it drew (one panel
per factor; a trial is a dot at its drawn value, up for success, down for failure, and the success rate of
the trials in each fifth of the range as a line), written whole or not at all."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mjcplan.atomic import save_figure

# (row key of the perturbation, axis label, factor to show it in)
FACTORS = (("pad_friction", "pad friction (x)", 1.0), ("support_friction", "support friction (x)", 1.0),
           ("object_friction", "object friction (x)", 1.0), ("mass", "object mass (x)", 1.0),
           ("grip_force", "grip force (x)", 1.0), ("base_stiffness", "base stiffness (x)", 1.0),
           ("dx", "object x offset (mm)", 1000.0), ("dy", "object y offset (mm)", 1000.0),
           ("dyaw", "object yaw offset (deg)", math.degrees(1.0)))
BINS = 5


def binned_rates(values: np.ndarray, ok: np.ndarray, bins: int = BINS) -> tuple[np.ndarray, np.ndarray]:
    """(bin centres, success rate per bin) over the range of ``values``; empty bins are left out."""
    low, high = float(np.min(values)), float(np.max(values))
    if high <= low:
        return np.array([low]), np.array([float(np.mean(ok))])
    edges = np.linspace(low, high, bins + 1)
    which = np.clip(np.digitize(values, edges) - 1, 0, bins - 1)
    centres, rates = [], []
    for b in range(bins):
        mask = which == b
        if mask.any():
            centres.append(0.5 * (edges[b] + edges[b + 1]))
            rates.append(float(np.mean(ok[mask])))
    return np.array(centres), np.array(rates)


def plot_factors(rows, out, title: str = "") -> Path:
    """See the module docstring. ``rows``: :func:`mjcplan.envs.montecarlo.run_trial`'s rows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = np.array([bool(r["ok"]) for r in rows], dtype=float)
    jitter = np.random.default_rng(0).uniform(-0.04, 0.04, len(rows))  # fixed: the same rows, the same picture
    fig, axes = plt.subplots(3, 3, figsize=(11, 8), sharey=True)
    for ax, (key, label, scale) in zip(axes.flat, FACTORS):
        values = np.array([r["perturbation"][key] for r in rows], dtype=float) * scale
        ax.scatter(values, ok + jitter, s=9, c=np.where(ok > 0, "tab:green", "tab:red"), alpha=0.7)
        if len(rows):
            centres, rates = binned_rates(values, ok)
            ax.plot(centres, rates, "k-o", ms=3, lw=1)
        ax.set_xlabel(label)
        ax.set_ylim(-0.15, 1.15)
    for ax in axes[:, 0]:
        ax.set_ylabel("success")
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, out, dpi=90)
