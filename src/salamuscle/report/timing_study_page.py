"""The timing study's page (docs/timing.md, "The timing study"): the verdict, a table of the
models (kinematic error, energy, waves, the rule's four checks), the onsets per joint, what
the published timing costs in kinematic error (the front), and three figures: the onset
phase along the body of every model beside the published fish and the salamander's
qualitative pattern, error, energy and waves against the EMG input, and the front."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize

from salamuscle.base.version import __version__
from salamuscle.reference import PublishedTiming, published_emg_timing
from salamuscle.report.curves import save_figure, subplots
from salamuscle.report.html import Figure, Section, Table, write_page
from salamuscle.report.swim_page import ANIMAL_TIMING, published_table

LINESTYLES = ("-", "--", ":", "-.")
MARKERS = ("o", "s", "^", "D", "v", "P")


def _styles(models):
    """A colour per model by its EMG wave speed, and a line style and marker per space."""
    speeds = [m.emg_wave_speed for m in models]
    low, high = min(speeds), max(speeds)
    norm = Normalize(low - 0.5, high + 0.5) if low == high else Normalize(low, high)
    cmap = matplotlib.colormaps["viridis"]
    spaces = list(dict.fromkeys(m.space for m in models))
    return norm, cmap, spaces


def onset_figure(models, path: Path, published: PublishedTiming | None = None) -> Path:
    """Each model's EMG onset after the muscle's longest length (cycles; below 0: before
    it, while the muscle lengthens) against the joints' positions (BL), coloured by the
    model's EMG wave speed, a line style per space, a filled marker where the onset falls
    during lengthening in most cycles; the ``published`` fish onsets and the salamander's
    qualitative pattern (an arrow: near the longest length in front, into lengthening
    behind) beside them."""
    published = published_emg_timing() if published is None else published
    norm, cmap, spaces = _styles(models)
    fig, ax = subplots(figsize=(10.5, 6.5 + 0.08 * len(models)), layout="constrained")
    ax.axhspan(-0.5, 0.0, color="tab:red", alpha=0.07, lw=0, label="before the longest length")
    ax.axhline(0.0, color="tab:red", lw=1.2, label="muscle longest")
    for model in models:
        color = cmap(norm(model.emg_wave_speed))
        style = LINESTYLES[spaces.index(model.space) % len(LINESTYLES)]
        x, onset = model.positions_bl, model.onset_after_longest
        ax.plot(x, onset, color=color, ls=style, lw=1.2, label=model.run)
        lengthening = np.nan_to_num(model.onset_lengthening_fraction) > 0.5
        ax.scatter(x[lengthening], onset[lengthening], color=color, s=22, zorder=3)
        ax.scatter(
            x[~lengthening], onset[~lengthening], facecolor="white", edgecolor=color, s=22,
            zorder=3,
        )  # fmt: skip
    species = np.array(published.species)
    names = list(dict.fromkeys(published.species))
    for k, name in enumerate(names):
        rows = np.flatnonzero(species == name)
        author = published.reference[rows[0]].split(",")[0]
        ax.plot(  # side by side where two species share a position and a phase
            published.position_bl[rows] + 0.012 * (k - (len(names) - 1) / 2),
            published.onset_after_longest_cycles[rows],
            ls="none",
            marker=MARKERS[(k + 1) % len(MARKERS)],
            color="black",
            ms=7,
            label=f"{name}, {author}",
        )
    front, rear = models[0].positions_bl[[0, -1]]
    ax.annotate(
        "",
        xy=(rear, -0.25),
        xytext=(front, 0.0),
        arrowprops={"arrowstyle": "simple,tail_width=2,head_width=5", "color": "grey",
                    "alpha": 0.25},
    )  # fmt: skip
    ax.text(
        front,
        -0.42,
        "salamander, qualitative (thesis fig 1.1): near the longest length in front,\n"
        "into lengthening towards the tail (no onset phases in numbers found)",
        fontsize="small",
        color="dimgrey",
    )
    fig.colorbar(ScalarMappable(norm, cmap), ax=ax, label="EMG wave speed (BL per cycle)")
    ax.set(
        xlabel="position (BL)",
        ylabel="EMG onset after the muscle's longest length (cycles)",
        ylim=(-0.5, 0.5),
        title="Onset against muscle length along the body (filled: during lengthening)",
    )
    ax.grid(alpha=0.3)
    fig.legend(fontsize="x-small", loc="outside lower center", ncol=4)
    return save_figure(fig, path)


def cost_figure(models, path: Path) -> Path:
    """(a) Each model's kinematic error against its energy per cycle, filled where it
    reproduces the animal's pattern; (b) the EMG-to-curvature wave-speed ratio and (c) the
    share of the rear half's onsets during lengthening, against the EMG wave speed put in,
    one line per space."""
    norm, cmap, spaces = _styles(models)
    fig, axes = subplots(1, 3, figsize=(15, 4.6), layout="constrained")
    for model in models:
        color = cmap(norm(model.emg_wave_speed))
        marker = MARKERS[spaces.index(model.space) % len(MARKERS)]
        axes[0].scatter(
            model.energy_per_cycle_j,
            model.error,
            marker=marker,
            s=45,
            color=color if model.check.reproduces else "white",
            edgecolor=color,
            zorder=3,
        )
    for k, space in enumerate(spaces):
        of_space = sorted((m for m in models if m.space == space), key=lambda m: m.emg_wave_speed)
        speed = [m.emg_wave_speed for m in of_space]
        style = {"ls": LINESTYLES[k % len(LINESTYLES)], "marker": MARKERS[k % len(MARKERS)]}
        axes[0].scatter([], [], marker=style["marker"], color="grey", label=space)
        axes[1].plot(speed, [m.check.wave_speed_ratio for m in of_space], label=space, **style)
        axes[2].plot(
            speed, [m.check.rear_lengthening_share for m in of_space], label=space, **style
        )
    axes[0].set(
        xlabel="metabolic energy of all muscles per cycle (J)",
        ylabel="kinematic error",
        title="(a) Error and energy (filled: the animal's pattern)",
    )
    fig.colorbar(ScalarMappable(norm, cmap), ax=axes[0], label="EMG wave speed (BL per cycle)")
    axes[1].axhline(1.0, color="black", lw=1)
    axes[1].set(
        xlabel="EMG wave speed put in (BL per cycle)",
        ylabel="EMG / curvature wave speed",
        title="(b) Above 1: the EMG wave is faster",
    )
    axes[2].axhline(0.5, color="black", lw=1)
    axes[2].set(
        xlabel="EMG wave speed put in (BL per cycle)",
        ylabel="share of rear-half joints",
        ylim=(-0.05, 1.05),
        title="(c) Rear-half onsets during lengthening",
    )
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    return save_figure(fig, path)


def timing_cost_figure(study, path: Path) -> Path:
    """The front of kinematic error against timing distance from the published onsets
    (`salamuscle.studies.timing.TimingCost`): the front's sets, coloured by run (ringed
    where the swim reproduces the animal's pattern), joined by the step line no set of the
    study crosses; every model's best set swum (a diamond, filled where it reproduces the
    pattern)."""
    runs = list(study.cost.runs)  # a refused run's best set is no model, its front may be
    colours = matplotlib.colormaps["tab10"]
    fig, ax = subplots(figsize=(8.5, 5.8), layout="constrained")
    points = study.cost.points
    if points:
        error = [p.error for p in points]
        distance = [p.timing_distance for p in points]
        ax.step(error, distance, where="post", color="black", lw=1.2, label="front")
        ax.scatter(
            error,
            distance,
            s=[30 if p.reproduces else 14 for p in points],
            color=[colours(runs.index(p.run) % 10) for p in points],
            edgecolor=["black" if p.reproduces else "none" for p in points],
            zorder=3,
        )
        ax.scatter([], [], s=30, color="grey", edgecolor="black",
                   label="front set that reproduces the pattern")  # fmt: skip
    for model in study.models:
        colour = colours(runs.index(model.run) % 10)
        ax.scatter(
            model.error,
            model.timing_distance,
            s=70,
            marker="D",
            color=colour if model.check.reproduces else "white",
            edgecolor=colour,
            zorder=4,
            label=f"{model.run} (weight {model.timing_weight:g})",
        )
    ax.set(
        xlabel="kinematic error",
        ylabel="timing distance from the published onsets (cycles, RMS)",
        title="What the published timing costs in kinematic error",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize="x-small")
    return save_figure(fig, path)


def timing_cost_table(cost) -> Table:
    """The least error on the front within each of the study's timing distances."""
    rows = []
    for d, point in cost.least_errors():
        rows.append([d, None if point is None else point.error, "" if point is None else point.run])
    return Table(
        "Least kinematic error on the front within a timing distance of the published onsets",
        ["timing distance at most (cycles)", "least error", "run"],
        rows,
    )


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def model_table(models) -> Table:
    """One row per model: its fit, error, energy, waves and the rule's checks."""
    return Table(
        "Models: the best set of each run swum at the default step",
        [
            "run",
            "space",
            "EMG wave put in (BL/cycle)",
            "iterations",
            "error (search)",
            "error",
            "energy per cycle (J)",
            "mean power (W)",
            "EMG wave (BL/cycle)",
            "curvature wave (BL/cycle)",
            "EMG / curvature",
            "timing weight",
            "timing distance (cycles)",
            "front onset (cycles)",
            "rear onsets lengthening (share)",
            "onset slope (cycles/BL)",
            "EMG faster",
            "rear lengthening",
            "shifts to tail",
            "front near longest",
            "reproduces",
        ],
        [
            [
                m.run,
                m.space,
                float(m.emg_wave_speed),
                f"{m.iterations}/{m.iterations_planned}",
                m.search_error,
                float(m.error),
                m.energy_per_cycle_j,
                m.mean_power_w,
                float(m.emg_wave_speed_measured),
                float(m.curvature_wave_speed),
                m.check.wave_speed_ratio,
                m.timing_weight,
                m.timing_distance,
                m.check.front_onset_cycles,
                m.check.rear_lengthening_share,
                m.check.onset_slope_cycles_per_bl,
                _yes(m.check.emg_faster),
                _yes(m.check.rear_lengthening),
                _yes(m.check.shifts_towards_tail),
                _yes(m.check.front_near_longest),
                _yes(m.check.reproduces),
            ]
            for m in models
        ],
    )


def per_joint_table(models, caption: str, field: str) -> Table:
    """One row per model, one column per joint, of the per-joint array ``field``."""
    n = max(m.positions_bl.size for m in models)
    rows = []
    for m in models:
        values = [float(v) for v in getattr(m, field)]
        rows.append([m.run, *values, *([None] * (n - len(values)))])
    return Table(caption, ["run", *[f"joint {j + 1}" for j in range(n)]], rows)


RULE = [
    "A model reproduces the animal's pattern when all four hold (docs/timing.md, 'The "
    "verdict rule'): (1) the EMG wave runs faster than the bending wave (EMG / curvature "
    "wave speed above 1); (2) in the rear half of the joints (behind the middle of their "
    "span) most onsets fall while the muscle is still lengthening (in more than half of the "
    "cycles); (3) the onset comes earlier in the length cycle towards the tail (the "
    "least-squares slope of the onset against position is negative); (4) the front half's "
    "onsets lie within a quarter cycle of the longest length (their circular mean), nearer "
    "the longest length than the shortest.",
    "What the model decides: the EMG wave's speed is an input (swept here), the curvature "
    "wave follows from the fitted kinematics and the fit's time lag sets the overall phase; "
    "the model's own answer is the phase of activation against muscle length along the body.",
]


def write_timing_study_page(study, folder: Path) -> list[Path]:
    """Write ``folder/figures/onset_along_body.png``, ``folder/figures/error_energy.png``,
    ``folder/figures/timing_cost.png`` and ``folder/report.html`` for the
    `salamuscle.studies.timing.TimingStudy` ``study``; returns their paths."""
    models = list(study.models)
    published = published_emg_timing()
    onset_png = onset_figure(models, folder / "figures" / "onset_along_body.png", published)
    cost_png = cost_figure(models, folder / "figures" / "error_energy.png")
    front_png = timing_cost_figure(study, folder / "figures" / "timing_cost.png")
    refused = [
        f"Left out: run {run}, whose best set the swim refused: {reason}"
        for run, reason in study.refused
    ]
    sections = [
        Section("Verdict", notes=[study.verdict, *refused, *RULE]),
        Section(
            "Models",
            notes=[
                "Error: the thesis' kinematic error of the swim (the search's in its own "
                "column); energy: the metabolic energy of all muscles over the analysis "
                "window, per cycle; waves and onsets: the left muscles (docs/analysis.md, "
                "'Timing')."
            ],
            tables=[model_table(models)],
            figures=[Figure(cost_png, "Error, energy and waves against the EMG wave put in.")],
        ),
        Section(
            "What the timing costs",
            notes=[
                study.cost.sentence(),
                "Timing distance: the root mean square, over the published positions, of the "
                "circular gap between the published onset after the longest length and the "
                "set's (docs/fitting.md, 'Fitting the timing too'). The front holds the sets "
                "no other set of the study beats in both error and distance: each run's best "
                "set, and the sets the runs fitted with a timing term kept on their own "
                "fronts, each swum at the default step with the swim's step check.",
            ],
            tables=[timing_cost_table(study.cost)],
            figures=[Figure(front_png, "Kinematic error against timing distance.")],
        ),
        Section(
            "Timing along the body",
            notes=list(ANIMAL_TIMING),
            tables=[
                per_joint_table(
                    models,
                    "EMG onset after the muscle's longest length (cycles; negative: before it)",
                    "onset_after_longest",
                ),
                per_joint_table(
                    models,
                    "Share of cycles whose onset falls while the muscle lengthens",
                    "onset_lengthening_fraction",
                ),
                per_joint_table(models, "Joint position (BL)", "positions_bl"),
                published_table(published),
            ],
            figures=[
                Figure(
                    onset_png,
                    "Onset after the longest length along the body, every model, beside the "
                    "published fish and the salamander's qualitative pattern.",
                )
            ],
        ),
    ]
    page = write_page(
        folder / "report.html",
        "Timing of activation against bending: the study",
        sections,
        f"salamuscle {__version__}; {len(models)} models",
    )
    return [onset_png, cost_png, front_png, page]
