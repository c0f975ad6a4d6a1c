"""Figures of the tracking pipeline (thesis figs 2.7-2.11 and 3.22)."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

from salamuscle.model.target import Target
from salamuscle.report.curves import save_figure, subplots


def sine_fit_figure(trial, path: Path) -> Path:
    """Raw and smoothed joint angles of one trial with their sine fits and (max-min)/2
    levels (thesis figs 2.7-2.8)."""
    n = trial.angles.shape[1]
    fig, axes = subplots(
        n, 1, sharex=True, figsize=(8, 1.2 * n + 1), squeeze=False, layout="constrained"
    )
    fit = trial.fit
    t = trial.time
    for j, ax in enumerate(axes[:, 0]):
        model = (
            fit.amplitude[j] * np.sin(2 * np.pi * fit.frequency[j] * (t - fit.t_ref) + fit.phase[j])
            + fit.offset[j]
        )
        ax.plot(t, trial.angles[:, j], ".", ms=3, color="grey", label="segmented")
        ax.plot(
            t, trial.smoothed[:, j], color="tab:blue", lw=1.2, label=f"smoothed ({trial.smoothing})"
        )
        ax.plot(t, model, color="tab:red", ls="--", lw=1, label="sine fit")
        mid = 0.5 * (trial.smoothed[:, j].max() + trial.smoothed[:, j].min())
        for level in (mid - trial.amplitude_rad[j], mid + trial.amplitude_rad[j]):
            ax.axhline(level, color="black", lw=0.6, ls=":")
        ax.set_ylabel(f"joint {j + 1}\n(rad)", rotation=0, ha="right", va="center")
    axes[0, 0].legend(fontsize="x-small", ncol=3, loc="upper right")
    axes[0, 0].set_title(f"Trial {trial.name}: sine fits on smoothed angles")
    axes[-1, 0].set_xlabel("time (s)")
    return save_figure(fig, path)


def median_figure(trials, quantity: str, summary, path: Path) -> Path:
    """Median amplitude or phase lag per joint with its standard deviation, every trial
    behind it (thesis figs 2.9, 2.10)."""
    if quantity == "amplitude":
        values = np.array([t.amplitude_rad for t in trials])
        median, sd, first = summary.amplitude_median, summary.amplitude_sd, 1
        label = "amplitude (max-min)/2 (rad)"
    else:
        values = np.array([t.phase_lag_rad for t in trials])
        median, sd, first = summary.lag_median, summary.lag_sd, 2
        label = "phase lag to the previous joint (rad)"
    joints = np.arange(first, first + median.size)
    fig, ax = subplots(figsize=(7, 4))
    for row in values:
        ax.plot(joints, row, color="grey", alpha=0.4, lw=0.8)
    ax.errorbar(joints, median, yerr=sd, color="black", marker="o", capsize=3, label="median")
    ax.set(
        xlabel="joint", ylabel=label, xticks=joints, title=f"Median {quantity.replace('_', ' ')}"
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return save_figure(fig, path)


def final_kinematics_figure(target: Target, path: Path) -> Path:
    """One cycle of the median joint angles at 1 Hz, the target (thesis fig 2.11)."""
    t = np.linspace(0.0, 1.0 / target.frequency, 200)
    angles = target.desired_angles(t)
    fig, ax = subplots(figsize=(7, 4))
    cmap = matplotlib.colormaps["viridis"]
    for j in range(target.n_joints):
        ax.plot(t, angles[:, j], color=cmap(j / max(1, target.n_joints - 1)), label=f"{j + 1}")
    ax.set(xlabel="time (s)", ylabel="joint angle (rad)", title="Final angle kinematics, 1 Hz")
    ax.legend(title="joint", fontsize="x-small", ncol=4)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def segmentation_figure(trials, summary, path: Path) -> Path:
    """Median joint amplitude along the trunk for the robot's segmentation and the
    animal's 16 vertebrae, with their fitted lines (thesis fig 3.22)."""
    robot_x, animal_x = trials[0].robot_positions_l, trials[0].animal_positions_l
    robot = summary.amplitude_median
    animal = np.median([t.animal_amplitude_rad for t in trials], axis=0)
    fig, ax = subplots(figsize=(7, 4))
    ax.plot(robot_x, robot, "o", color="tab:blue", label="robot segmentation (L/4.5)")
    ax.plot(animal_x, animal, "s", color="tab:orange", label="animal segmentation (L/16)")
    trunk = robot_x <= 1.0 + 1e-9
    for x, y, color in (
        (robot_x[trunk], robot[trunk], "tab:blue"),
        (animal_x, animal, "tab:orange"),
    ):
        slope, intercept = np.polyfit(x, y, 1)
        ax.plot(x, slope * x + intercept, color=color, lw=1)
    ax.set(
        xlabel="position behind the head base (L)",
        ylabel="amplitude (rad)",
        title=f"Segmentation effect: slope ratio {summary.segmentation_ratio:.2f} (thesis 0.32)",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return save_figure(fig, path)
