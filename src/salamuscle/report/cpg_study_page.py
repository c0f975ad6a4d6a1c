"""The CPG study's report (`salamuscle.studies.cpg`): tables and figures of its numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from salamuscle.base.version import __version__
from salamuscle.report.curves import save_figure, subplots
from salamuscle.report.html import Figure, Section, Table, write_page

# D'Aout and Aerts 1997 (J. Exp. Biol. 200:1135): the axolotl's speed rises linearly with
# its tailbeat frequency (r^2 0.71), its wavelength and tail-tip amplitude do not change.
AXOLOTL = (
    "The axolotl (D'Aout and Aerts 1997, J. Exp. Biol. 200): swimming speed linear in "
    "tailbeat frequency (r^2 0.71), wavelength and tail-tip amplitude independent of it."
)


def _frequency_figure(sweep: dict, path: Path) -> Path:
    fig, axes = subplots(2, 2, figsize=(9, 7), layout="constrained")
    panels = (
        ("speed_bl_per_s", "speed U (BL/s)"),
        ("stride_bl_per_cycle", "stride (BL/cycle)"),
        ("wavelength_bl", "wavelength (BL)"),
        ("tail_tip_amplitude_bl", "tail-tip amplitude (BL)"),
    )
    for ax, (key, label) in zip(axes.flat, panels, strict=True):
        for drive, style in (("open_loop", "s--"), ("cpg", "o-")):
            rows = [r[drive] for r in sweep["rows"] if r[drive]]
            f = [g["frequency_hz"] for g in rows]
            ax.plot(
                f,
                [g[key] for g in rows],
                style,
                label=drive.replace("_", "-") + " EMG" if drive == "open_loop" else "CPG",
            )
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize="small")
    axes[0, 0].set_title("Gait against frequency")
    return save_figure(fig, path)


def _push_figure(push: dict, path: Path) -> Path:
    fig, ax = subplots(figsize=(8, 4), layout="constrained")
    time = np.array(push["time_s"])
    for row, departure in zip(push["rows"], push["departure_rad"], strict=True):
        ax.plot(time, departure, lw=1, label=f"sigma {row['gain_rad_s']:g} rad/s")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("|theta_pushed - theta_unpushed| (rad)")
    ax.set_title("Departure of the pushed body's joint angles from the unpushed body's")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return save_figure(fig, path)


def _timing_figure(steady: list[dict], positions, reference: dict, path: Path) -> Path:
    fig, ax = subplots(figsize=(8, 4), layout="constrained")
    for row in steady:
        ax.plot(
            positions,
            row["onset_after_longest_cycles"],
            "o-",
            lw=1,
            label=f"sigma {row['gain_rad_s']:g} rad/s",
        )
    ax.plot(
        reference["position_bl"],
        reference["onset_after_longest_cycles"],
        "ks--",
        label=reference["source"],
    )
    ax.set_xlabel("position (BL)")
    ax.set_ylabel("onset after longest length (cycles)")
    ax.set_title("Activation against bending, with and without feedback")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return save_figure(fig, path)


def write_cpg_study_page(study: dict, folder: Path) -> list[Path]:
    """Write ``folder/report.html`` and its figures from ``study``; returns the files."""
    positions = study["joint_positions_bl"]
    sweep, turning, feedback = study["frequency"], study["turning"], study["feedback"]
    figures = {
        "frequency": _frequency_figure(sweep, folder / "frequency.png"),
        "push": _push_figure(feedback["push"], folder / "push.png"),
        "timing": _timing_figure(
            feedback["steady"], positions, feedback["timing_reference"], folder / "timing.png"
        ),
    }
    gait_columns = [
        "Hz",
        "drive",
        "U (BL/s)",
        "stride (BL/cycle)",
        "wavelength (BL)",
        "tail tip (BL)",
        "last joint (rad)",
        "error",
    ]
    gait_rows = []
    for r in sweep["rows"]:
        for drive in ("open_loop", "cpg"):
            g = r[drive]
            if g is None:
                gait_rows.append(
                    [
                        r["frequency_hz"],
                        "open-loop EMG: refused (lag > period)",
                        None,
                        None,
                        None,
                        None,
                        None,
                        None,
                    ]
                )
                continue
            gait_rows.append(
                [
                    r["frequency_hz"],
                    "open-loop EMG" if drive == "open_loop" else "CPG",
                    g["speed_bl_per_s"],
                    g["stride_bl_per_cycle"],
                    g["wavelength_bl"],
                    g["tail_tip_amplitude_bl"],
                    g["last_joint_amplitude_rad"],
                    g["error"],
                ]
            )
    fit_rows = [
        [
            name,
            f.get("slope_bl_per_cycle"),
            f.get("r2"),
            f.get("stride_spread"),
            f.get("wavelength_spread"),
            f.get("tail_tip_amplitude_spread"),
        ]
        for name, f in (("CPG", sweep["cpg_fit"]), ("open-loop EMG", sweep["open_loop_fit"]))
    ]
    steady = feedback["steady"]
    sections = [
        Section(
            "Frequency: the gait from 0.5 to 2 Hz",
            notes=[
                AXOLOTL,
                "The CPG's drive sets both its frequency and its bursts' strength "
                "(docs/model.md, 'The CPG'); the open-loop EMG keeps its 0.8 bursts. The "
                "fitted set's 0.59 s time lag is longer than a period above 1.7 Hz, which "
                "`swim` refuses for the open-loop EMG; the CPG takes it as a phase.",
            ],
            tables=[
                Table("Gait per frequency", gait_columns, gait_rows),
                Table(
                    "Speed against frequency (straight line) and how much the rest varies "
                    "((max - min) / mean)",
                    ["drive", "slope (BL/cycle)", "r^2", "stride", "wavelength", "tail tip"],
                    fit_rows,
                ),
            ],
            figures=[
                Figure(
                    figures["frequency"],
                    "Speed, stride, wavelength and tail-tip "
                    "amplitude against frequency, CPG and open-loop EMG.",
                )
            ],
        ),
        Section(
            "Turning: radius against the drive difference",
            notes=[
                "Left drive minus right drive; > 0 should turn left (heading rate > 0). "
                "Radius: the cycle-averaged centroid's speed along its path over the "
                "heading rate."
            ],
            tables=[
                Table(
                    "Turning",
                    ["turning", "heading rate (rad/s)", "path speed (BL/s)", "radius (BL)"],
                    [
                        [
                            r["turning"],
                            r["heading_rate_rad_s"],
                            r["path_speed_bl_per_s"],
                            r["radius_bl"],
                        ]
                        for r in turning
                    ],
                )
            ],
        ),
        Section(
            "Feedback: timing, drag and a push",
            notes=[
                "Stretch feedback gains sigma (rad/s) and rho = 0.05 sigma on every joint; a "
                "negative gain pushes a stretched muscle's oscillator away from its onset. "
                "Timing distance: the rms circular gap (cycles) of the left muscles' onsets "
                "after their longest length from the published fish pattern, the measure "
                "of docs/timing.md and of the fits' timing term.",
                f"Twice the drag: every link's normal and tangential drag coefficient x "
                f"{study['plan']['drag_factor']:g}. The push: {study['plan']['push_speed']:g} "
                f"m/s of sideways velocity given to the head at {study['plan']['push_at']:g} "
                "s; recovered once the joint angles stay within 10 % of the peak departure "
                "from the same swim unpushed (none: still departing at the end).",
            ],
            tables=[
                Table(
                    "Steady swimming",
                    [
                        "sigma (rad/s)",
                        "frequency (Hz)",
                        "U (BL/s)",
                        "error",
                        "timing distance (cycles)",
                    ],
                    [
                        [
                            r["gain_rad_s"],
                            r["frequency_hz"],
                            r["speed_bl_per_s"],
                            r["error"],
                            r["timing_distance_cycles"],
                        ]
                        for r in steady
                    ],
                ),
                Table(
                    "The sensed stretch leading the length (xi + tau dxi/dt): timing",
                    [
                        "sigma (rad/s)",
                        "tau (s)",
                        "frequency (Hz)",
                        "U (BL/s)",
                        "error",
                        "onsets after longest (cycles)",
                        "timing distance (cycles)",
                    ],
                    [
                        [
                            r["gain_rad_s"],
                            r["lead_s"],
                            r["frequency_hz"],
                            r["speed_bl_per_s"],
                            r["error"],
                            " ".join(f"{x:+.2f}" for x in r["onset_after_longest_cycles"]),
                            r["timing_distance_cycles"],
                        ]
                        for r in feedback["leads"]
                    ],
                ),
                Table(
                    "Twice the drag, against the steady swim",
                    [
                        "sigma (rad/s)",
                        "speed change",
                        "frequency change",
                        "last joint amplitude change",
                    ],
                    [
                        [
                            r["gain_rad_s"],
                            r["speed_change"],
                            r["frequency_change"],
                            r["amplitude_change"],
                        ]
                        for r in feedback["drag"]
                    ],
                ),
                Table(
                    "The push",
                    [
                        "sigma (rad/s)",
                        "peak departure (rad)",
                        "recovery (s)",
                        "heading error (rad)",
                        "speed ratio (last 2 s)",
                    ],
                    [
                        [
                            r["gain_rad_s"],
                            r["peak_departure_rad"],
                            r["recovery_s"],
                            r["heading_error_rad"],
                            r["speed_ratio"],
                        ]
                        for r in feedback["push"]["rows"]
                    ],
                ),
            ],
            figures=[
                Figure(
                    figures["timing"],
                    "Onset after longest length along the body, per "
                    "feedback gain, beside the published pattern.",
                ),
                Figure(
                    figures["push"],
                    "How far the pushed body's joint angles depart from "
                    "the unpushed body's, per feedback gain.",
                ),
            ],
        ),
    ]
    page = write_page(
        folder / "report.html",
        "CPG study: feedback, turning and frequency",
        sections,
        f"salamuscle {__version__}",
    )
    return [*figures.values(), page]
