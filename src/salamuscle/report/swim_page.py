"""The HTML report of one swim, laid out like one run of the thesis' "Appendix: All
Optimization": parameters, swimming data, speeds, then the figures and the animation."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from salamuscle.analysis import SwimAnalysis
from salamuscle.base.version import __version__
from salamuscle.reference import PublishedTiming, published_emg_timing
from salamuscle.report.html import Figure, Section, Table, write_page

LITERATURE_FROUDE = "0.75 +- 0.04 (D'Aout and Aerts 1997, a Froude efficiency)"


def parameter_table(f_max, l_opt, r, time_lag: float) -> Table:
    """Per joint F_max (N), l_opt (m), r (m), and the time lag (s) in the caption."""
    rows = [
        [j + 1, float(f), float(lo), float(rr)]
        for j, (f, lo, rr) in enumerate(zip(f_max, l_opt, r, strict=True))
    ]
    return Table(
        f"Muscle parameters (time lag {time_lag:.4g} s)",
        ["joint", "F_max (N)", "l_opt (m)", "r (m)"],
        rows,
    )


def swimming_tables(result: SwimAnalysis, target, reference: SwimAnalysis) -> list[Table]:
    """Per joint kinematics against the target, lateral displacement per point, speeds."""
    n = result.amplitude_rad.size
    lag = np.concatenate([[np.nan], result.phase_lag_rad])
    lag_cycles = np.concatenate([[np.nan], result.phase_lag_cycles])
    joints = Table(
        "Swimming data per joint",
        [
            "joint",
            "amplitude (rad)",
            "salamander (rad)",
            "sine-fit amplitude (rad)",
            "phase lag (rad)",
            "salamander (rad)",
            "phase lag (cycles)",
            "frequency (Hz)",
        ],
        [
            [
                j + 1,
                float(result.amplitude_rad[j]),
                float(target.amplitude_rad[j]),
                float(result.amplitude_sinefit_rad[j]),
                float(lag[j]),
                float(target.phase_lag_rad[j]),
                float(lag_cycles[j]),
                float(result.frequency_hz[j]),
            ]
            for j in range(n)
        ],
    )
    lateral = Table(
        "Lateral displacement, (max-min)/2 across the swimming direction (BL)",
        ["point", "robot", "target angles imposed"],
        [
            [i, float(a), float(b)]
            for i, (a, b) in enumerate(
                zip(result.lateral_displacement_bl, reference.lateral_displacement_bl, strict=True)
            )
        ],
    )
    speeds = Table(
        "Speed data",
        ["quantity", "robot", "target angles imposed"],
        [
            ["speed U (BL/s)", result.speed_bl_per_s, reference.speed_bl_per_s],
            ["body-wave speed V (BL/s)", result.wave_speed_bl_per_s, reference.wave_speed_bl_per_s],
            ["slip ratio U/V ('efficiency')", result.efficiency, reference.efficiency],
            [
                "Froude efficiency (elongated-body theory)",
                result.froude_efficiency,
                reference.froude_efficiency,
            ],
            ["distance (BL)", result.distance_bl, reference.distance_bl],
            ["error (MODEL.md 6)", result.error, reference.error],
            ["fitness 1/error", 1 / result.error if result.error > 0 else None, None],
        ],
    )
    return [joints, lateral, speeds]


def muscle_table(result: SwimAnalysis) -> Table:
    """Working zones and energy per joint."""
    lo, hi = result.l_over_l_opt_min, result.l_over_l_opt_max
    return Table(
        "Muscle working zones (fibre l/l_opt), metabolic energy (contractile elements) and "
        "the elastic energy the tendons stored and gave back, over the window",
        [
            "joint",
            "left min",
            "left max",
            "right min",
            "right max",
            "energy (J)",
            "power (W)",
            "tendon elastic (J)",
            "onset after longest (cycles)",
        ],
        [
            [
                j + 1,
                float(lo[j, 0]),
                float(hi[j, 0]),
                float(lo[j, 1]),
                float(hi[j, 1]),
                float(result.energy_j[j]),
                float(result.mean_power_w[j]),
                float(result.tendon_energy_j[j]),
                None if result.timing is None else float(result.timing.onset_phase[j]),
            ]
            for j in range(lo.shape[0])
        ],
    )


CAPTIONS = {
    "angles": "Desired (dashed) and obtained joint angles; the analysis window starts at the "
    "dotted line (thesis fig 4.14).",
    "amplitude": "Joint amplitude against the salamander (thesis fig 4.15).",
    "phase_lag": "Phase lag to the joint in front, between the two joints (thesis fig 4.16).",
    "lateral": "Lateral displacement of the points 0 (snout tip) to the tail tip. The thesis "
    "does not tabulate the salamander's, so the reference is this robot with the target "
    "angles imposed exactly (thesis fig 4.17).",
    "timing": "Stimulation against body curvature: (a) D'Aout style (thesis fig 4.18), (b) "
    "each joint's burst after the muscle's longest length, beside the published ones (thesis "
    "fig 4.19), (c) the EMG and curvature waves along the body.",
    "working_zone": "Each muscle's range on its force-length curve (thesis fig 4.20).",
    "energy": "Metabolic energy per joint (thesis fig 4.21).",
}


# The animal's timing where no numbers could be had (docs/timing.md gives the sources).
ANIMAL_TIMING = (
    "The salamander (thesis section 1 and fig 1.1, after D'Aout et al.'s axolotl): the EMG "
    "wave runs faster than the bending wave; muscles are activated near their longest length "
    "anteriorly and while still lengthening posteriorly. No onset phases in numbers were found.",
    "Fish: the EMG wave is faster than the bending wave (Wardle et al. 1995; Jayne and Lauder "
    "1995, largemouth bass, bursts 0.45 cycle long anteriorly to 0.35 posteriorly); in the eel "
    "the onset comes near the end of lengthening and the offset during shortening, bursts 0.2-0.3 "
    "cycle (Gillis 1998); mackerel and saithe in numbers in the last table (Wardle and Videler "
    "1993, EMG wave 1.5-1.6 BL per cycle).",
)


def published_table(published: PublishedTiming) -> Table:
    """The published fish onsets and offsets (docs/timing.md)."""
    return Table(
        "Published onset and offset phases (cycles after the muscle's longest length)",
        ["species", "position (BL)", "onset", "offset", "source"],
        [
            [name, float(x), float(on), float(off), ref]
            for name, x, on, off, ref in zip(
                published.species,
                published.position_bl,
                published.onset_after_longest_cycles,
                published.offset_after_longest_cycles,
                published.reference,
                strict=True,
            )
        ],
    )


def timing_sections(result: SwimAnalysis, timing_figure: Path) -> list[Section]:
    """The report's "Timing" section (docs/timing.md): per joint the phases of the
    stimulation against the muscle's length and the joint angle, the two waves along the
    body, the published phases and ``timing_figure``; none without recorded muscles."""
    timing = result.timing
    if timing is None:
        return []
    published = published_emg_timing()
    fraction = timing.onset_lengthening_fraction
    lengthening = timing.onset_during_lengthening
    shortening = fraction <= 0.5  # neither where a joint had no burst (NaN)
    falls = [
        "lengthening" if up else "shortening" if down else None
        for up, down in zip(lengthening, shortening, strict=True)
    ]
    joints = Table(
        f"Stimulation timing per joint, {timing.side_name} muscles (cycles after the event; "
        "negative: before it)",
        [
            "joint",
            "position (BL)",
            "onset after longest",
            "offset after longest",
            "onset after angle max",
            "offset after angle max",
            "onsets while lengthening (fraction)",
            "onset falls during",
        ],
        [
            [
                j + 1,
                float(timing.positions_bl[j]),
                float(timing.onset_phase[j]),
                float(timing.offset_phase[j]),
                float(timing.onset_after_angle_max[j]),
                float(timing.offset_after_angle_max[j]),
                float(fraction[j]),
                falls[j],
            ]
            for j in range(timing.positions_bl.size)
        ],
    )
    waves = Table(
        "Waves along the body (BL per cycle, positive from head to tail)",
        ["wave", "swim", "animal"],
        [
            ["EMG (stimulation onset)", timing.emg_wave_speed_bl_per_cycle, "1.5-1.6 (fish)"],
            ["curvature (angle maximum)", timing.curvature_wave_speed_bl_per_cycle, None],
            ["EMG / curvature", timing.wave_speed_ratio, "> 1 (salamander, fish)"],
        ],
    )
    literature = published_table(published)
    notes = [
        "Onset and offset: where the stimulation that drove the muscles (the set's time lag "
        "applied) crosses 5 % of its peak. The angle maximum is the joint's largest bend away "
        "from the muscle (the thesis' 'maximal angle' with the muscle 'fully extended'); with "
        "this model's rigid muscle geometry it is the muscle's longest instant.",
        "The EMG wave follows from the stimulation's rostrocaudal lag, an input (1 cycle per BL "
        "by default, an assumption: docs/model.md); the model's own answer is the phase of the "
        "stimulation against each muscle's length. Onsets fall during lengthening at "
        f"{_joint_list(lengthening)} and during shortening at {_joint_list(shortening)}.",
        *ANIMAL_TIMING,
    ]
    return [
        Section(
            "Timing",
            notes=notes,
            tables=[joints, waves, literature],
            figures=[Figure(timing_figure, CAPTIONS["timing"])],
        )
    ]


def _joint_list(mask: np.ndarray) -> str:
    """The joints (numbered from 1) where ``mask`` holds, as "joints 1, 2", or "no joint"."""
    found = np.flatnonzero(mask) + 1
    return "joints " + ", ".join(str(j) for j in found) if found.size else "no joint"


def _drive_words(setup) -> str:
    if setup.cpg is None:
        return f"reconstructed EMG at {setup.frequency:g} Hz"
    return f"the CPG's bursts (intrinsic frequency {setup.frequency:.4g} Hz)"


def cpg_sections(setup, frequency: float, figures: dict) -> list[Section]:
    """The CPG's section: its drive, gains and the frequency it beat at (as metrics.json
    says them, `CPG.summary`), and its oscillators."""
    if setup.cpg is None or "cpg" not in figures:
        return []
    s = setup.cpg.summary(frequency)
    gains = setup.cpg.feedback_phase, setup.cpg.feedback_amplitude
    feedback = (
        "no feedback"
        if not (np.any(gains[0]) or np.any(gains[1]))
        else f"stretch feedback, phase gains {np.array2string(gains[0], precision=3)} rad/s "
        f"and amplitude gains {np.array2string(gains[1], precision=3)}"
    )
    return [
        Section(
            "CPG",
            notes=[
                f"Drive {s['drive']:.4g}, turning {s['turning']:.4g}, intrinsic frequency "
                f"{s['intrinsic_frequency_hz']:.4g} Hz; the oscillators beat at "
                f"{s['frequency_hz']:.4g} Hz over the run's second half, the frequency the "
                f"swim is analysed at; {feedback} (docs/model.md, 'The CPG').",
            ],
            figures=[
                Figure(
                    figures["cpg"],
                    "The oscillators: bursts along the body, amplitudes, and each joint's lag "
                    "behind the one before it against its phase bias.",
                )
            ],
        )
    ]


def write_swim_report(
    setup,
    result,
    reference,
    figures: dict,
    movies: list[Path],
    path: Path,
    extra_sections: list[Section] = (),
    frequency: float | None = None,
):
    """Write the report of one swim (`salamuscle.swim.run_swim` calls it);
    ``extra_sections`` follow the first; ``frequency`` (Hz) is the one the swim was
    analysed at (`salamuscle.swim.swimming_frequency`; default the setup's)."""
    frequency = setup.frequency if frequency is None else frequency
    p = setup.params
    run = Section(
        "Run",
        notes=[
            f"Robot {setup.robot.name}, {_drive_words(setup)}, "
            f"{setup.duration:g} s with steps of {setup.dt * 1e3:g} ms; analysed over "
            f"{result.window_start_s:g}-{result.window_end_s:g} s ({result.n_cycles} cycles). "
            f"Target: {setup.target.source}. Muscle parameters: {setup.params_source}.",
            "U/V is the slip ratio, which the thesis called efficiency; the salamander's "
            f"{LITERATURE_FROUDE} compares with the Froude efficiency row.",
            *(f"Warning: {note}" for note in result.limit_warnings()),
        ],
        tables=[parameter_table(p.f_max[0], p.l_opt[0], p.r[0], float(p.time_lag[0]))],
    )
    kinematics = Section(
        "Kinematics",
        tables=swimming_tables(result, setup.target, reference),
        figures=[
            Figure(figures[k], CAPTIONS[k]) for k in ("angles", "amplitude", "phase_lag", "lateral")
        ],
    )
    muscles = Section(
        "Muscles",
        tables=[muscle_table(result)],
        figures=[Figure(figures[k], CAPTIONS[k]) for k in ("working_zone", "energy")],
    )
    timing = timing_sections(result, figures["timing"])
    sections = [run, *extra_sections, *cpg_sections(setup, frequency, figures), *timing]
    sections += [kinematics, muscles]
    gifs = [m for m in movies if m.suffix == ".gif"]
    if gifs:
        sections.append(
            Section(
                "Animation",
                notes=["Seen from above; muscles coloured by activation."],
                figures=[Figure(gifs[0], "The swimming body, 5 s after the transient.")],
            )
        )
    return write_page(
        path,
        f"Swim: {setup.robot.name} at {setup.frequency:g} Hz",
        sections,
        f"salamuscle {__version__}",
    )
