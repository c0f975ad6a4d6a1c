"""Figures of the robot's control loop: a cycle log's timing and joints, the loop-time
ladder against the thesis, and the stability sweep (thesis fig 5.1)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from salamuscle.report.curves import save_figure, subplots
from salamuscle.robot.cyclelog import n_joints

PHASES = (("read_s", "read"), ("compute_s", "compute"), ("write_s", "write"))


def cycle_log_figures(frame: pd.DataFrame, out: Path) -> list[Path]:
    """``out/cycle_times.png`` (each phase per cycle, and the cycle times' histogram) and
    ``out/joints.png`` (angles and torques over the run)."""
    out = Path(out)
    t = frame["t_start_s"].to_numpy()
    fig, (series, spread) = subplots(1, 2, figsize=(11, 4), width_ratios=(3, 1))
    bottom = np.zeros(len(frame))
    for column, label in PHASES:
        ms = frame[column].to_numpy() * 1e3
        series.fill_between(t, bottom, bottom + ms, step="post", label=label, alpha=0.8)
        bottom = bottom + ms
    series.set(xlabel="time (s)", ylabel="ms", title="Time of each phase per cycle")
    series.legend(fontsize="small")
    spread.hist(frame["cycle_s"].to_numpy() * 1e3, bins=40, color="tab:grey")
    spread.set(xlabel="cycle time (ms)", ylabel="cycles", title="Spread")
    files = [save_figure(fig, out / "cycle_times.png")]
    n = n_joints(frame)
    fig, (angles, torques) = subplots(2, 1, figsize=(10, 6), sharex=True)
    for j in range(1, n + 1):
        angles.plot(t, frame[f"angle_{j}"], lw=0.8, label=f"{j}")
        torques.plot(t, frame[f"torque_{j}"], lw=0.8)
    angles.set(ylabel="measured angle (rad)", title="Joints")
    angles.legend(fontsize="x-small", ncol=n, title="joint")
    torques.set(xlabel="time (s)", ylabel="torque sent (N*m)")
    files.append(save_figure(fig, out / "joints.png"))
    return files


def ladder_figure(rows: list[dict], path: Path) -> Path:
    """The loop time of each protocol step, emulated against the thesis' measurement."""
    fig, ax = subplots(figsize=(8, 4))
    x = np.arange(len(rows))
    ours = [r["emulated_ms"] for r in rows]
    low = [r["thesis_low_ms"] for r in rows]
    high = [r["thesis_high_ms"] for r in rows]
    ax.bar(x - 0.2, ours, 0.4, label="emulated", color="tab:blue")
    ax.bar(x + 0.2, high, 0.4, label="thesis 5.3", color="tab:grey", alpha=0.6)
    ax.errorbar(
        x + 0.2,
        high,
        yerr=[np.subtract(high, low), np.zeros(len(rows))],
        fmt="none",
        color="k",
        capsize=3,
    )
    ax.set_xticks(x, [r["step"] for r in rows], fontsize="small", rotation=12)
    ax.set(ylabel="loop time (ms)", title="The loop-time ladder (8 modules)")
    ax.legend(fontsize="small")
    return save_figure(fig, path)


def stability_figure(rows: list[dict], path: Path) -> Path:
    """Joint amplitude and peak torque against the control period, per frequency,
    activation update and head law; unstable runs marked."""
    fig, (amp, peak) = subplots(1, 2, figsize=(11, 4))
    keys = sorted({(r["frequency_hz"], r["activation"], r["law"]) for r in rows})
    for f, act, law in keys:
        sel = sorted(
            (r for r in rows if (r["frequency_hz"], r["activation"], r["law"]) == (f, act, law)),
            key=lambda r: r["period_ms"],
        )
        periods = [r["period_ms"] for r in sel]
        style = {"exact": "-o", "euler": "--s"}[act] if law == "explicit" else ":^"
        (line,) = amp.plot(
            periods, [r["amplitude_rad"] for r in sel], style, label=f"{f:g} Hz, {act}, {law}"
        )
        peak.plot(periods, [r["peak_torque_nm"] for r in sel], style, color=line.get_color())
        bad = [r for r in sel if not r["stable"]]
        amp.plot(
            [r["period_ms"] for r in bad], [r["amplitude_rad"] for r in bad], "x", color="red", ms=9
        )
    amp.set(
        xlabel="control period (ms)",
        ylabel="mean joint amplitude (rad)",
        title="Gait against the period (x: unstable)",
    )
    peak.set(xlabel="control period (ms)", ylabel="peak torque sent (N*m)", title="Peak torque")
    amp.legend(fontsize="small")
    return save_figure(fig, path)


def faults_figure(rows: list[dict], path: Path) -> Path:
    """Joint amplitude and speed with each fault, and the cycles that missed answers."""
    fig, (gait, missing) = subplots(1, 2, figsize=(12, 4.5))
    y = np.arange(len(rows))
    names = [r["fault"] for r in rows]
    gait.barh(y - 0.2, [r["amplitude_rad"] for r in rows], 0.4, label="amplitude (rad)")
    gait.barh(y + 0.2, [r["speed_bl_per_s"] for r in rows], 0.4, label="U (BL/s)")
    gait.set_yticks(y, names, fontsize="small")
    gait.invert_yaxis()
    gait.set(title="Gait with each fault (empty: the run stopped)")
    gait.legend(fontsize="small")
    missing.barh(y, [r["cycles_missing_answers"] for r in rows], color="tab:red")
    missing.set_yticks(y, [""] * len(rows))
    missing.invert_yaxis()
    missing.set(xlabel="cycles", title="Cycles missing an answer")
    return save_figure(fig, path)


def architecture_figure(study: dict, path: Path) -> Path:
    """Kinematic error against the control (broadcast) period for each architecture, with
    the engine's error as a line; unstable runs marked."""
    fig, ax = subplots(1, 1, figsize=(6, 4))
    for architecture, style in (("head", "-o"), ("modules", "-s")):
        sel = sorted(
            (r for r in study["runs"] if r["architecture"] == architecture),
            key=lambda r: r["period_ms"],
        )
        ax.plot([r["period_ms"] for r in sel], [r["error"] for r in sel], style, label=architecture)
        bad = [r for r in sel if not r["stable"]]
        ax.plot([r["period_ms"] for r in bad], [r["error"] for r in bad], "x", color="red", ms=9)
    ax.axhline(study["engine"]["error"], color="gray", ls="--", label="engine")
    ax.set(xlabel="period (ms)", ylabel="kinematic error", title="Head or modules (x: unstable)")
    ax.legend(fontsize="small")
    return save_figure(fig, path)
