"""The inverse study's page (docs/timing.md, "The inverse"): the verdict, the torque the
motion needs and who makes it, the activations and stimulation left and right along the
body, their timing beside the animal's pattern and Delvolve's EMG, and the sweep.

Renders a `salamuscle.studies.inverse.InverseStudy`; runs nothing."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from salamuscle.base.version import __version__
from salamuscle.reference import published_emg_timing
from salamuscle.report.curves import save_figure, subplots
from salamuscle.report.html import Figure, Section, Table, write_page
from salamuscle.report.swim_page import ANIMAL_TIMING, published_table

SIDES = ("left", "right")


def torque_figure(answer, path: Path) -> Path:
    """(a) The torque each joint's motion needs over the cycle (N*m); (b) at each joint,
    the RMS of the needed torque and of its shares: the muscles' passive forces, the
    tissue, and what is left for the activations."""
    fig, axes = subplots(1, 2, figsize=(13, 4.8), layout="constrained")
    phase = answer.time * answer.motion.frequency
    n = answer.robot.n_joints
    colours = [f"C{j % 10}" for j in range(n)]
    for j in range(n):
        axes[0].plot(phase, answer.needed_torque[:, j], color=colours[j], label=f"joint {j + 1}")
    axes[0].set(
        xlabel="phase (cycles)", ylabel="needed torque (N*m)", title="Torque the motion takes"
    )
    axes[0].legend(fontsize="x-small", ncol=2)
    x = np.arange(1, n + 1)

    def rms(values):
        return np.sqrt(np.mean(values**2, axis=0))

    width = 0.2
    for k, (label, values) in enumerate(
        (
            ("needed", answer.needed_torque),
            ("muscles' passive", answer.passive_torque),
            ("tissue", answer.tissue_torque),
            ("active (activations)", answer.active_torque),
        )
    ):
        axes[1].bar(x + (k - 1.5) * width, rms(values), width, label=label)
    axes[1].set(xlabel="joint", ylabel="RMS over the cycle (N*m)", title="Who makes it")
    axes[1].legend(fontsize="small")
    return save_figure(fig, path)


def activation_figure(answer, path: Path) -> Path:
    """Needed activation (clipped at 1, hatched where more is needed) and the inferred
    stimulation of each joint's left and right muscle over the cycle."""
    fig, axes = subplots(2, 2, figsize=(12, 7), layout="constrained", sharex=True, sharey=True)
    phase = answer.time * answer.motion.frequency
    joints = np.arange(1, answer.robot.n_joints + 1)
    extent = (phase[0], phase[-1], joints[0] - 0.5, joints[-1] + 0.5)
    for s, side in enumerate(SIDES):
        image = axes[0, s].imshow(
            answer.activation[:, :, s].T, aspect="auto", origin="lower", extent=extent,
            vmin=0, vmax=1, cmap="viridis",
        )  # fmt: skip
        too_weak = (answer.activation_needed[:, :, s] > 1.0).T.astype(float)
        if too_weak.any():
            axes[0, s].contourf(
                phase, joints, too_weak, levels=[0.5, 1.5], colors="none", hatches=["///"]
            )
        axes[0, s].set(title=f"{side} activation (hatched: more than 1 needed)", ylabel="joint")
        axes[1, s].imshow(
            answer.stimulation[:, :, s].T, aspect="auto", origin="lower", extent=extent,
            vmin=0, vmax=1, cmap="viridis",
        )  # fmt: skip
        axes[1, s].set(title=f"{side} stimulation", xlabel="phase (cycles)", ylabel="joint")
    fig.colorbar(image, ax=axes, label="activation, stimulation")
    return save_figure(fig, path)


def onset_figure(study, path: Path) -> Path:
    """The needed stimulation's onset after the muscle's longest length along the body
    (cycles; below 0: while it lengthens) for every answer, the baseline bold, beside the
    onsets of Delvolve's EMG on the same kinematics and the published fish onsets."""
    published = published_emg_timing()
    fig, ax = subplots(figsize=(10, 6), layout="constrained")
    ax.axhspan(-0.5, 0.0, color="tab:red", alpha=0.07, lw=0, label="before the longest length")
    ax.axhline(0.0, color="tab:red", lw=1.2)
    x = study.baseline.robot.joint_positions_bl
    for k, answer in enumerate(study.answers[1:], start=1):
        ax.plot(x, answer.timing.onset_phase, color=f"C{k % 10}", lw=0.9, alpha=0.7,
                label=answer.label)  # fmt: skip
    ax.plot(x, study.baseline.timing.onset_phase, color="black", lw=2.5, marker="o",
            label=f"{study.baseline.label} (baseline)")  # fmt: skip
    ax.plot(x, study.delvolve.onset_phase, color="grey", lw=2, ls="--", marker="s",
            label="Delvolve's EMG (the fits'), same kinematics")  # fmt: skip
    ax.plot(published.position_bl, published.onset_after_longest_cycles, ls="none",
            marker="^", color="tab:purple", ms=8, label="published fish onsets")  # fmt: skip
    ax.set(
        xlabel="position (BL)",
        ylabel="onset after the longest length (cycles)",
        ylim=(-0.5, 0.5),
        title="Where the needed stimulation starts in the length cycle",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize="x-small", ncol=2)
    return save_figure(fig, path)


def joint_table(answer, delvolve) -> Table:
    s = answer.summary()
    rows = []
    for j in range(answer.robot.n_joints):
        rows.append(
            [
                j + 1,
                float(answer.robot.joint_positions_bl[j]),
                s["needed_torque_amplitude_nm"][j],
                s["active_torque_amplitude_nm"][j],
                s["passive_share"][j],
                s["peak_activation_needed"][j],
                s["infeasible_share"][j],
                s["largest_shortfall_nm"][j],
                s["stimulation_clipped_share"][j],
                float(answer.timing.onset_phase[j]),
                float(delvolve.onset_phase[j]),
            ]
        )
    return Table(
        f"Joint by joint ({answer.label}): torque amplitudes (N*m), passive share (RMS "
        "passive / RMS needed), peak needed activation, share of the cycle it exceeds 1, "
        "largest torque left unmade (N*m), share of the cycle the stimulation is clipped, "
        "onset after the longest length (cycles) needed and Delvolve's",
        [
            "joint",
            "position (BL)",
            "needed",
            "active",
            "passive share",
            "peak activation",
            "share > 1",
            "shortfall",
            "stimulation clipped",
            "onset needed",
            "onset Delvolve",
        ],
        rows,
    )


def sweep_table(study) -> Table:
    rows = []
    for answer in study.answers:
        p, t = answer.pattern, answer.timing
        forward = answer.forward
        rows.append(
            [
                answer.label,
                None if forward is None else forward.error,
                t.emg_wave_speed_bl_per_cycle,
                t.curvature_wave_speed_bl_per_cycle,
                p.front_onset_cycles,
                p.rear_lengthening_share,
                p.onset_slope_cycles_per_bl,
                float(answer.infeasible_share.max()),
                "yes" if p.reproduces else "no",
            ]
        )
    return Table(
        "Every answer: the forward check's error, the EMG and bending waves (BL per cycle), "
        "the front half's onset (cycles after the longest length), the rear half's share "
        "of onsets while lengthening, the onset's slope along the body (cycles/BL), the "
        "largest share of the cycle a joint's muscles are too weak, the animal's pattern",
        [
            "answer",
            "forward error",
            "EMG wave",
            "bending wave",
            "front onset",
            "rear lengthening",
            "onset slope",
            "too weak (share)",
            "pattern",
        ],
        rows,
    )


def write_inverse_page(study, folder: Path) -> list[Path]:
    """Write the figures and ``folder/report.html``; returns their paths."""
    base = study.baseline
    torque_png = torque_figure(base, folder / "figures" / "needed_torque.png")
    activation_png = activation_figure(base, folder / "figures" / "activation.png")
    onset_png = onset_figure(study, folder / "figures" / "onset_along_body.png")
    sections = [
        Section("Verdict", notes=[study.verdict]),
        Section(
            "The torque the motion needs",
            notes=[
                "The target's joint wave imposed on the robot in water (prescribed mode): "
                "the head and the tail move freely, the torque each joint's motion takes is "
                "recorded at every step over the cycles after the transient and averaged "
                "cycle by cycle. The muscles' passive forces and the tissue take their "
                "share first; the activations make the rest."
            ],
            figures=[Figure(torque_png, "Needed torque and its shares.")],
        ),
        Section(
            "Activations and stimulation",
            notes=[
                "Static optimisation: the least sum of squared activations, so the "
                "antagonist is silent and the agonist at active torque / (arm F_max f_l "
                "f_v), clipped to [0, 1]; the stimulation inverts the activation dynamics "
                "and is clipped to [0, 1] where the activation would have to rise or fall "
                "faster than the muscle can."
            ],
            tables=[joint_table(base, study.delvolve)],
            figures=[Figure(activation_png, "Needed activation and stimulation.")],
        ),
        Section(
            "Timing along the body",
            notes=list(ANIMAL_TIMING),
            tables=[published_table(published_emg_timing())],
            figures=[Figure(onset_png, "Onset after the longest length along the body.")],
        ),
        Section("What the answer depends on", tables=[sweep_table(study)]),
    ]
    page = write_page(
        folder / "report.html",
        "The activation the body needs: the inverse",
        sections,
        f"salamuscle {__version__}; robot {base.robot.name}; sets {', '.join(study.sources)}",
    )
    return [torque_png, activation_png, onset_png, page]
