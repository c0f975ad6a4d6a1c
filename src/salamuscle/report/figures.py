"""Figures of a swimming run, in the order of the thesis' appendix (figs 4.14-4.18, 4.20,
4.21): desired against obtained angles, amplitude, phase lag and lateral displacement
against the salamander, the activation timing diagram, the muscles' working zones and the
energy per joint. Each function takes what it plots and writes one PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from salamuscle.analysis import SwimAnalysis, wrap_cycles
from salamuscle.model import muscle
from salamuscle.model.emg import LEFT, RIGHT
from salamuscle.model.target import Target
from salamuscle.reference import PublishedTiming
from salamuscle.report.curves import save_figure, subplots

ROBOT_STYLE = {"color": "tab:blue", "marker": "o", "label": "robot"}
ANIMAL_STYLE = {"color": "black", "marker": "s", "ls": "--", "label": "salamander"}


def angles_figure(
    time: np.ndarray, angles: np.ndarray, desired: np.ndarray, path: Path, window_start: float
) -> Path:
    """Obtained and desired angle of every joint against time (thesis fig 4.14); the
    analysis window starts at the dotted line. ``angles``, ``desired`` (T, n) rad."""
    n = angles.shape[1]
    fig, axes = subplots(
        n, 1, sharex=True, figsize=(8, 1.2 * n + 1), squeeze=False, layout="constrained"
    )
    for j, ax in enumerate(axes[:, 0]):
        ax.plot(time, desired[:, j], color="black", ls="--", lw=1, label="desired")
        ax.plot(time, angles[:, j], color="tab:blue", lw=1.2, label="obtained")
        ax.axvline(window_start, color="grey", ls=":", lw=1)
        ax.set_ylabel(f"joint {j + 1}\n(rad)", rotation=0, ha="right", va="center")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", ncol=2, fontsize="small")
    axes[0, 0].set_title("Desired and obtained joint angles")
    axes[-1, 0].set_xlabel("time (s)")
    return save_figure(fig, path)


def _against_animal(ax, x, robot, animal, spread=None):
    ax.plot(x, robot, **ROBOT_STYLE)
    if animal is not None:
        if spread is not None and np.any(np.isfinite(spread)):
            ax.errorbar(x, animal, yerr=np.nan_to_num(spread), capsize=3, **ANIMAL_STYLE)
        else:
            ax.plot(x, animal, **ANIMAL_STYLE)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")


def amplitude_figure(
    positions_bl: np.ndarray, result: SwimAnalysis, target: Target | None, path: Path
) -> Path:
    """Joint amplitude, (max-min)/2, against body position, robot and salamander (the
    target's spread as error bars where known) (thesis fig 4.15)."""
    fig, ax = subplots(figsize=(7, 4), layout="constrained")
    _against_animal(
        ax,
        positions_bl,
        result.amplitude_rad,
        None if target is None else target.amplitude_rad,
        None if target is None else target.amplitude_sd_rad,
    )
    ax.set(xlabel="joint position (BL)", ylabel="amplitude (rad)", title="Joint amplitude")
    return save_figure(fig, path)


def phase_lag_figure(
    positions_bl: np.ndarray, result: SwimAnalysis, target: Target | None, path: Path
) -> Path:
    """Phase lag of each joint behind the one in front, in cycles, placed between the two
    joints along the body, as the thesis suggested its fig 4.16 should be."""
    mid = 0.5 * (positions_bl[1:] + positions_bl[:-1])
    fig, ax = subplots(figsize=(7, 4), layout="constrained")
    _against_animal(
        ax,
        mid,
        result.phase_lag_cycles,
        None if target is None else target.phase_lag_rad[1:] / (2 * np.pi),
        None if target is None else target.phase_lag_sd_rad[1:] / (2 * np.pi),
    )
    ax.set(
        xlabel="position between the two joints (BL)",
        ylabel="phase lag (cycles)",
        title="Phase lag to the joint in front",
    )
    rad = ax.secondary_yaxis("right", functions=(lambda c: 2 * np.pi * c, lambda r: r / 2 / np.pi))
    rad.set_ylabel("rad")
    return save_figure(fig, path)


def lateral_displacement_figure(
    positions_bl: np.ndarray,
    result: SwimAnalysis,
    path: Path,
    reference: np.ndarray | None = None,
    reference_label: str = "salamander",
) -> Path:
    """Lateral displacement of the points from the snout tip (0) to the tail tip against
    their position (BL), with a reference curve when one is given (thesis fig 4.17)."""
    fig, ax = subplots(figsize=(7, 4), layout="constrained")
    ax.plot(positions_bl, result.lateral_displacement_bl, **ROBOT_STYLE)
    if reference is not None:
        ax.plot(positions_bl, reference, **(ANIMAL_STYLE | {"label": reference_label}))
    for i, (x, y) in enumerate(zip(positions_bl, result.lateral_displacement_bl, strict=True)):
        ax.annotate(str(i), (x, y), textcoords="offset points", xytext=(0, 6), fontsize=7)
    ax.set(
        xlabel="position along the body (BL)",
        ylabel="lateral displacement (BL)",
        title="Lateral displacement, (max-min)/2 across the swimming direction",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return save_figure(fig, path)


def timing_figure(
    positions_bl: np.ndarray,
    result: SwimAnalysis,
    path: Path,
    published: PublishedTiming | None = None,
) -> Path:
    """Muscle activation against body curvature (thesis figs 4.18 and 4.19), one side's
    muscles, in three panels. (a) Fig 4.18, in the style of D'Aout et al.: body position
    on x, time on y; red where the muscle is longest (its joint bent away from it), blue
    where it is shortest, yellow while it is stimulated. (b) Fig 4.19, the comparison: each
    joint's burst in cycles after the muscle's longest length (below 0: before it, while
    it lengthens), beside the ``published`` bursts of animals where given. (c) The EMG wave
    (onsets) and the curvature wave (angle maxima) along the body, with their fitted
    speeds in BL per cycle."""
    timing = result.timing
    if timing is None:
        fig, ax = subplots(figsize=(6, 6), layout="constrained")
        ax.text(0.5, 0.5, "muscles were not recorded", ha="center", transform=ax.transAxes)
        return save_figure(fig, path)
    fig, axes = subplots(1, 3, figsize=(16, 5.5), layout="constrained")
    width = 0.6 * np.min(np.diff(positions_bl)) if positions_bl.size > 1 else 0.05
    _timing_diagram(axes[0], positions_bl, timing, width)
    _timing_against_length(axes[1], positions_bl, timing, width, published)
    _body_waves(axes[2], timing)
    fig.suptitle(f"Stimulation and curvature, {timing.side_name} muscles")
    return save_figure(fig, path)


def _timing_diagram(ax, positions_bl, timing, width) -> None:
    period = timing.cycle_start[1] - timing.cycle_start[0] if timing.cycle_start.size > 1 else 1
    t0, t1 = timing.cycle_start[0], timing.cycle_start[-1] + period
    for j, x in enumerate(positions_bl):
        for k, (start, end) in enumerate(_bursts(timing.onset[:, j], timing.offset[:, j], t0, t1)):
            label = "stimulated" if j == 0 and k == 0 else None
            ax.bar(x, end - start, width, start, color="gold", alpha=0.7, label=label)
    for key, color, label in (
        ("longest", "tab:red", "muscle longest"),
        ("shortest", "tab:blue", "muscle shortest"),
    ):
        # Each cycle's events joined along the body within half a cycle of the joint in
        # front (the oblique lines of the thesis' figure), with a copy of the first and last
        # cycle a period beyond them to fill the edges.
        events = getattr(timing, key)
        lines = events[:, :1] + np.cumsum(
            np.concatenate(
                [np.zeros((events.shape[0], 1)), period * wrap_cycles(np.diff(events) / period)],
                axis=1,
            ),
            axis=1,
        )
        lines = np.vstack([lines[:1] - period, lines, lines[-1:] + period])
        for c in range(lines.shape[0]):
            ax.plot(
                positions_bl,
                lines[c],
                color=color,
                marker="o",
                ms=3,
                lw=1,
                label=label if c == 0 else None,
            )
    ax.set(
        xlabel="joint position (BL)",
        ylabel="time (s)",
        title="(a) Thesis fig 4.18: the swim",
        ylim=(t0, t1),
    )
    ax.invert_yaxis()
    ax.legend(fontsize="small", loc="lower left")


def _timing_against_length(ax, positions_bl, timing, width, published) -> None:
    ax.fill_between(
        positions_bl,
        timing.shortest_phase - 1,
        0.0,
        color="tab:red",
        alpha=0.08,
        lw=0,
        label="muscle lengthening",
    )
    ax.axhline(0.0, color="tab:red", lw=1.2, label="muscle longest")
    ax.plot(
        positions_bl,
        timing.shortest_phase,
        color="tab:blue",
        marker="o",
        ms=3,
        lw=1,
        label="muscle shortest",
    )
    ax.plot(positions_bl, timing.shortest_phase - 1, color="tab:blue", marker="o", ms=3, lw=1)
    ax.bar(
        positions_bl,
        timing.offset_phase - timing.onset_phase,
        width,
        timing.onset_phase,
        color="gold",
        alpha=0.8,
        label="stimulated (swim)",
    )
    if published is not None:
        species = np.array(published.species)
        for k, name in enumerate(dict.fromkeys(published.species)):
            rows = np.flatnonzero(species == name)
            x = published.position_bl[rows] + (k - 0.5) * 0.3 * width
            onset = published.onset_after_longest_cycles[rows]
            duration = published.offset_after_longest_cycles[rows] - onset
            style = {"color": "grey", "alpha": 0.5, "hatch": "//", "edgecolor": "black"}
            ax.bar(x, duration, 0.25 * width, onset, lw=0.5, **style)
            author = published.reference[rows[0]].split(",")[0]
            ax.plot(
                x,
                onset,
                ls="none",
                marker="sD^v"[k % 4],
                color="black",
                ms=5,
                label=f"{name}, {author}",
            )
    ax.set(
        xlabel="position (BL)",
        ylabel="cycles after the muscle's longest length",
        title="(b) Thesis fig 4.19: timing against muscle length",
        ylim=(-0.55, 1.05),
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize="x-small", loc="upper left")


def _body_waves(ax, timing) -> None:
    x = timing.positions_bl
    for phase, speed, color, name in (
        (timing.emg_phase, timing.emg_wave_speed_bl_per_cycle, "goldenrod", "EMG onset"),
        (
            timing.angle_max_phase,
            timing.curvature_wave_speed_bl_per_cycle,
            "tab:red",
            "angle maximum",
        ),
    ):
        ax.plot(x, phase, ls="none", marker="o", color=color, label=name)
        seen = np.isfinite(phase)
        if seen.sum() >= 2 and np.isfinite(speed):
            # The least-squares line passes through the mean point with slope 1/speed.
            fit = phase[seen].mean() + (x - x[seen].mean()) / speed
            ax.plot(x, fit, color=color, lw=1, label=f"{name} wave {speed:.3g} BL/cycle")
    ax.set(
        xlabel="joint position (BL)",
        ylabel="phase after a cycle start (cycles)",
        title=f"(c) Waves along the body: EMG/curvature speed {timing.wave_speed_ratio:.3g}",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")


def _bursts(onsets: np.ndarray, offsets: np.ndarray, t0: float, t1: float):
    """(start, end) of each burst within [t0, t1] (s): every onset with the first offset
    after it; a burst under way at t0 starts there and one still on at t1 ends there."""
    on, off = onsets[np.isfinite(onsets)], offsets[np.isfinite(offsets)]
    bursts = [(t0, off[0])] if off.size and (not on.size or off[0] < on[0]) else []
    for start in on:
        later = off[off > start]
        bursts.append((start, later[0] if later.size else t1))
    return bursts


def working_zone_figure(result: SwimAnalysis, w: float, path: Path) -> Path:
    """Each muscle's range of l/l_opt on the force-length and passive-force curves
    (thesis fig 4.20): one panel per joint, left and right muscles shaded."""
    lo, hi = result.l_over_l_opt_min, result.l_over_l_opt_max
    n = lo.shape[0]
    cols = 4
    rows = -(-n // cols)
    fig, axes = subplots(
        rows,
        cols,
        figsize=(10, 2.4 * rows + 0.5),
        squeeze=False,
        sharey=True,
        layout="constrained",
    )
    x = np.linspace(0.3, 1.9, 300)
    for j, ax in enumerate(axes.flat):
        if j >= n:
            ax.set_visible(False)
            continue
        ax.plot(x, muscle.force_length(x, 1.0, w), color="black", lw=1, label="f_l")
        ax.plot(
            x,
            muscle.passive_force(x, 1.0, 1.0, w),
            color="grey",
            ls="--",
            lw=1,
            label="F_pe / F_max",
        )
        for side, color, label in ((LEFT, "tab:blue", "left"), (RIGHT, "tab:red", "right")):
            if np.isfinite(lo[j, side]):
                ax.axvspan(lo[j, side], hi[j, side], color=color, alpha=0.25, label=label)
        ax.set(title=f"joint {j + 1}", ylim=(0, 1.5), xlim=(x[0], x[-1]))
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize="x-small")
    fig.supxlabel("l / l_opt")
    fig.suptitle("Muscle working zones")
    return save_figure(fig, path)


def energy_figure(result: SwimAnalysis, path: Path) -> Path:
    """Metabolic energy of each joint's two muscles over the analysis window (J) and the
    mean power (W) (thesis fig 4.21)."""
    n = result.energy_j.size
    joints = np.arange(1, n + 1)
    fig, ax = subplots(figsize=(7, 4), layout="constrained")
    ax.bar(joints, result.energy_j, color="tab:green")
    ax.axhline(0, color="black", lw=0.8)
    ax.set(
        xlabel="joint",
        ylabel=f"energy over {result.window_end_s - result.window_start_s:g} s (J)",
        title="Metabolic energy per joint (both muscles)",
        xticks=joints,
    )
    power = ax.secondary_yaxis(
        "right",
        functions=(
            lambda e: e / (result.window_end_s - result.window_start_s),
            lambda p: p * (result.window_end_s - result.window_start_s),
        ),
    )
    power.set_ylabel("mean power (W)")
    ax.grid(alpha=0.3, axis="y")
    return save_figure(fig, path)
