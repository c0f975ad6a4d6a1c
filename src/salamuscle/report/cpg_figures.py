"""The CPG's oscillators in a swim's report: the bursts along the body, the amplitudes, and
the phase differences between neighbours against the biases that set them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from salamuscle.model.cpg import CPG
from salamuscle.report.curves import save_figure, subplots


def neighbour_lags(phase: np.ndarray) -> np.ndarray:
    """The right oscillators' lag of each joint behind the one before it (cycles, wrapped to
    [-0.5, 0.5)), (T, n_joints - 1), from phases (T, N) rad."""
    right = phase[:, 1::2]
    lag = (right[:, :-1] - right[:, 1:]) / (2 * math.pi)
    return lag - np.floor(lag + 0.5)


def oscillators_figure(
    time: np.ndarray, oscillators: np.ndarray, stimulation: np.ndarray, cpg: CPG, path: Path
) -> Path:
    """Three panels over a swim of set 0: each right muscle's stimulation along the body
    over the last three cycles, every oscillator's amplitude r, and each joint's lag behind
    the one before it (cycles) beside the lag its phase bias sets. ``oscillators`` (T, N, 2)
    phase (rad) and amplitude, ``stimulation`` (T, n_joints, 2)."""
    fig, axes = subplots(3, 1, figsize=(8, 9), layout="constrained")
    nj = cpg.n_joints
    period = 1.0 / max(cpg.frequency, 1e-9)
    last = time >= time[-1] - 3 * period
    image = axes[0].imshow(
        stimulation[last, :, 1].T,
        aspect="auto",
        origin="lower",
        extent=(time[last][0], time[-1], 0.5, nj + 0.5),
        cmap="magma",
        vmin=0.0,
        vmax=1.0,
    )
    fig.colorbar(image, ax=axes[0], label="stimulation")
    axes[0].set_ylabel("joint (right muscle)")
    axes[0].set_title("Bursts along the body, last three cycles")
    for i in range(cpg.n_oscillators):
        style = "-" if i % 2 else "--"
        axes[1].plot(time, oscillators[:, i, 1], ls=style, lw=0.8, color=f"C{i // 2 % 10}")
    axes[1].set_ylabel("amplitude r")
    axes[1].set_title("Oscillator amplitudes (solid right, dashed left)")
    axes[1].grid(alpha=0.3)
    lags = neighbour_lags(oscillators[:, :, 0])
    biases = cpg.phase_bias[1::2, 1::2].diagonal(-1) / (2 * math.pi)
    biases = biases - np.floor(biases + 0.5)
    for j in range(nj - 1):
        axes[2].plot(time, lags[:, j], lw=1, color=f"C{j % 10}", label=f"{j + 1}->{j + 2}")
        axes[2].axhline(biases[j], color=f"C{j % 10}", ls=":", lw=1)
    axes[2].set_ylabel("lag (cycles)")
    axes[2].set_xlabel("time (s)")
    axes[2].set_title("Each joint's lag behind the one before it; dotted: its phase bias")
    axes[2].grid(alpha=0.3)
    axes[2].legend(fontsize="x-small", ncol=4)
    return save_figure(fig, path)
