"""Figures of the model's inputs: the reconstructed EMG (thesis fig 2.16) and the muscle
properties (thesis figs 3.20, 3.27, 3.28, with the series tendon and the fibre types of
thesis 6.3)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from salamuscle.model import fibres, joint, muscle, tendon
from salamuscle.model.emg import LEFT, RIGHT, Stimulation


def subplots(*grid, figsize: tuple[float, float], layout: str = "constrained", **options):
    """A figure and its axes, as `matplotlib.pyplot.subplots` makes them but outside pyplot:
    a `matplotlib.figure.Figure` of its own, so that drawing a report neither needs nor
    changes the caller's backend (a notebook's, say) and leaves no figure open."""
    fig = Figure(figsize=figsize, layout=layout)
    return fig, fig.subplots(*grid, **options)


def save_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as PNG at ``path`` (folders created)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def emg_figure(stimulation: Stimulation, path: Path, title: str = "Reconstructed EMG") -> Path:
    """One panel per joint, right and left stimulation against time (thesis fig 2.16)."""
    n = stimulation.n_joints
    fig, axes = subplots(
        n, 1, sharex=True, figsize=(8, 1.1 * n + 1), squeeze=False, layout="constrained"
    )
    for j, ax in enumerate(axes[:, 0]):
        ax.plot(stimulation.time, stimulation.u[:, j, RIGHT], color="tab:red", label="right")
        ax.plot(stimulation.time, stimulation.u[:, j, LEFT], color="tab:blue", label="left")
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel(f"joint {j + 1}", rotation=0, ha="right", va="center")
        ax.set_yticks([0, 1])
    axes[0, 0].legend(loc="upper right", ncol=2, fontsize="small")
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("time (s)")
    return save_figure(fig, path)


def muscle_properties_figure(
    path: Path, w: float = muscle.W_ANIMAL, l_opt: float = 0.095, f_max: float = 1.0
) -> Path:
    """Passive force, force-length, force-velocity and contractile force (thesis fig 3.20),
    and the future-work model's series tendon and fibre types' recruitment (thesis 6.3)."""
    l_norm = np.linspace(0.2, 1.8, 400)
    v_max = muscle.V_MAX_PER_L_OPT * l_opt
    v_norm = np.linspace(-1.0, 1.0, 400)
    fig, ax = subplots(2, 3, figsize=(14, 7), layout="constrained")
    ax[0, 0].plot(l_norm, muscle.passive_force(l_norm * l_opt, f_max, l_opt, w))
    ax[0, 0].set(
        title="passive element", xlabel="l / l_opt", ylabel="F_pe (N)", ylim=(0, 3 * f_max)
    )
    ax[0, 1].plot(l_norm, muscle.force_length(l_norm * l_opt, l_opt, w))
    ax[0, 1].set(title="force-length", xlabel="l / l_opt", ylabel="f_l")
    ax[1, 0].plot(
        v_norm,
        muscle.force_velocity(v_norm * v_max, v_max),
        label="one population, or the slow fibres",
    )
    ax[1, 0].plot(
        v_norm,
        muscle.force_velocity(v_norm * v_max, fibres.FAST_SPEED_RATIO * v_max),
        "--",
        label=f"fast fibres ({fibres.FAST_SPEED_RATIO:g} v_max)",
    )
    ax[1, 0].set(title="force-velocity (v > 0 shortening)", xlabel="v / v_max", ylabel="f_v")
    ax[1, 0].legend(fontsize="small")
    for a in (0.25, 0.5, 0.75, 1.0):
        ax[1, 1].plot(
            l_norm,
            muscle.contractile_force(a, l_norm * l_opt, 0.0, f_max, l_opt, w),
            label=f"a = {a:g}",
        )
    ax[1, 1].set(title="contractile element, v = 0", xlabel="l / l_opt", ylabel="F_ce (N)")
    ax[1, 1].legend(fontsize="small")
    strain = np.linspace(-0.02, 2 * tendon.EPS_REF, 200)
    slack = 1.0
    ax[0, 2].plot(strain, [tendon.tendon_force(slack * (1 + e), f_max, slack) for e in strain])
    ax[0, 2].set(
        title="series tendon (Geyer)", xlabel="tendon strain (l - l_s) / l_s", ylabel="F_se (N)"
    )
    u = np.linspace(0.0, 1.0, 101)
    shares = np.array([fibres.recruitment(x) for x in u])
    ax[1, 2].plot(u, shares[:, 0], label="slow fibres, sin(pi u / 2)")
    ax[1, 2].plot(u, shares[:, 1], "--", label="fast fibres, 1 - cos(pi u / 2)")
    ax[1, 2].set(title="recruitment, slow first", xlabel="stimulation u", ylabel="excitation")
    ax[1, 2].legend(fontsize="small")
    for a in ax.flat:
        a.grid(alpha=0.3)
    fig.suptitle(f"Hill muscle (Geyer), F_max = {f_max:g} N, l_opt = {l_opt:g} m, w = {w:.3g}")
    return save_figure(fig, path)


def w_rescaling_figure(path: Path) -> Path:
    """The robot's w against the real-segmentation joint angle (thesis fig 3.27)."""
    angles = np.linspace(*joint.REAL_ANGLE_RANGE, 200)
    fig, ax = subplots(figsize=(7, 4), layout="constrained")
    for convention, label in (
        ("thesis", "thesis eq. 3.4 as evaluated"),
        ("strain", "equal normalised stretch"),
    ):
        w = joint.w_rescaling_curve(angles, convention=convention)
        mean = joint.rescaled_w(convention=convention)
        ax.plot(angles, w, label=f"{label} (mean {mean:.3f})")
    ax.axhline(muscle.W_ANIMAL, color="grey", ls="--", label="animal w = 0.56")
    ax.set(
        xlabel="real-segmentation joint angle (rad)",
        ylabel="robot w",
        title="w rescaling for the robot segmentation",
    )
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def w_effect_figure(path: Path, w_robot: float | None = None) -> Path:
    """Force-length and passive curves for the animal's and the robot's w (thesis fig 3.28)."""
    w_robot = joint.rescaled_w() if w_robot is None else w_robot
    l_norm = np.linspace(0.2, 1.8, 400)
    fig, ax = subplots(figsize=(7, 4), layout="constrained")
    for w, style in ((muscle.W_ANIMAL, "-"), (w_robot, "--")):
        ax.plot(
            l_norm,
            muscle.force_length(l_norm, 1.0, w),
            style,
            color="tab:blue",
            label=f"f_l, w = {w:.3g}",
        )
        ax.plot(
            l_norm,
            muscle.passive_force(l_norm, 1.0, 1.0, w),
            style,
            color="tab:orange",
            label=f"F_pe / F_max, w = {w:.3g}",
        )
    ax.set(
        xlabel="l / l_opt",
        ylabel="normalised force",
        ylim=(0, 1.6),
        title="effect of w on the working zone",
    )
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def muscle_curve_figures(
    out_dir: Path, w: float | None = None, f_max: float = 1.0, l_opt: float = 0.095
) -> list[Path]:
    """Write the three muscle figures into ``out_dir``; ``w`` defaults to the robot's.

    With the default F_max = 1 N the forces read as fractions of F_max, as in the thesis.
    """
    w = joint.rescaled_w() if w is None else w
    return [
        muscle_properties_figure(out_dir / "muscle_properties.png", w=w, l_opt=l_opt, f_max=f_max),
        w_rescaling_figure(out_dir / "w_rescaling.png"),
        w_effect_figure(out_dir / "w_effect.png", w_robot=w),
    ]
