"""The pages of fitting runs: a run's fitness history and parameter convergence (a section
of the swim report of its best parameters) and the index over all runs, the thesis'
"Appendix: All Optimization". `salamuscle.fitting.report` swims the runs and writes them."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

from salamuscle.base.version import __version__
from salamuscle.report.curves import save_figure, subplots
from salamuscle.report.html import Figure, Section, Table, write_page


def fitness_history_figure(history, path: Path) -> Path:
    """Best and mean fitness of the swarm per iteration."""
    fig, ax = subplots(figsize=(7, 4), layout="constrained")
    ax.plot(history.iteration + 1, history.best_fitness, color="tab:blue", label="best")
    ax.plot(history.iteration + 1, history.mean_fitness, color="tab:grey", label="swarm mean")
    ax.set(xlabel="iteration", ylabel="fitness", title="Fitness history")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return save_figure(fig, path)


def convergence_figure(history, names: list[str], path: Path) -> Path:
    """The best particle's position in the unit box per iteration, one line per parameter
    (0 and 1 are the bounds of its range)."""
    fig, ax = subplots(figsize=(8, 4.5), layout="constrained")
    cmap = matplotlib.colormaps["viridis"]
    d = history.best_unit.shape[1]
    for k in range(d):
        ax.plot(
            history.iteration + 1,
            history.best_unit[:, k],
            color=cmap(k / max(1, d - 1)),
            lw=1,
            label=names[k] if d <= 12 else None,
        )
    ax.set(
        xlabel="iteration",
        ylabel="position in its range (0 = low, 1 = high)",
        ylim=(-0.02, 1.02),
        title="Parameter convergence of the best particle",
    )
    if d <= 12:
        ax.legend(fontsize="x-small", ncol=3)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def fit_section(
    record, history, names: list[str], figure_dir: Path, resimulated_error: float | None = None
) -> Section:
    """The run's settings, best fitness and the two figures; with ``resimulated_error``
    (the best set's error at the default step) a comparison with the search's error, and a
    warning where they differ by more than a fifth."""
    config = record.config
    notes = [
        "The search simulated at the run's step and integrator; the rest of this page "
        "re-simulates the best parameters at the default step."
    ]
    evaluation = record.best_evaluation or {}
    if resimulated_error is not None and config["fitness"] == "inverse-error":
        # With a timing term the fitness is 1/(error + weight x distance): the store keeps
        # the error itself.
        searched = evaluation.get("error") or 1.0 / record.best_fitness
        at_hz = evaluation.get("error_at_hz")
        if at_hz:  # scored at several frequencies: the report swims the run's frequency
            each = ", ".join(f"{e:.4g} at {f} Hz" for f, e in at_hz.items())
            notes.append(f"The search scored the mean of the errors at each frequency: {each}.")
            searched = at_hz.get(f"{config['frequency']:g}", searched)
        notes.append(
            f"Error of the best set: {searched:.4g} in the search, {resimulated_error:.4g} "
            "at the default step."
        )
        if abs(resimulated_error / searched - 1.0) > 0.2:
            notes.append(
                "Warning: the two differ by more than 20 %: the search step flatters or "
                "wrongs this set; search again at a finer --dt before trusting it."
            )
    settings = Table(
        f"Run {record.name} ({record.status}, {record.iterations} of "
        f"{config['iterations']} iterations)",
        ["setting", "value"],
        [[k, json.dumps(v) if isinstance(v, dict) else v] for k, v in sorted(config.items())]
        + [["salamuscle version", record.version], ["best fitness", record.best_fitness]],
    )
    figures = [
        Figure(
            fitness_history_figure(history, figure_dir / "fitness_history.png"),
            "Best and mean fitness per iteration.",
        ),
        Figure(
            convergence_figure(history, names, figure_dir / "parameter_convergence.png"),
            "Where the best particle sits in each parameter's range.",
        ),
    ]
    if evaluation.get("front"):
        figures.append(
            Figure(
                front_figure(evaluation, figure_dir / "front.png"),
                "The sets no other evaluated set beats in both kinematic error and timing "
                "distance (docs/fitting.md, 'Fitting the timing too').",
            )
        )
    return Section("Optimisation", notes=notes, tables=[settings], figures=figures)


def front_figure(evaluation: dict, path: Path) -> Path:
    """The run's front: kinematic error against timing distance, the best set marked."""
    front = evaluation["front"]
    fig, ax = subplots(figsize=(6.5, 4.5), layout="constrained")
    ax.plot([p["error"] for p in front], [p["timing_distance"] for p in front], "-o", ms=4,
            label="front")  # fmt: skip
    if evaluation.get("error") is not None and evaluation.get("timing_distance") is not None:
        ax.plot(evaluation["error"], evaluation["timing_distance"], "*", ms=14, color="tab:red",
                label="the run's best (its weight)")  # fmt: skip
    ax.set(xlabel="kinematic error", ylabel="timing distance (cycles)",
           title="Error against timing")  # fmt: skip
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return save_figure(fig, path)


def write_index(rows: list[dict], path: Path) -> Path:
    """The index page over runs: one row per run with a link to its report. Each row has
    name, robot, space, optimizer, iterations, best fitness, error, speed, slip, froude."""
    table = Table(
        "Runs",
        [
            "run",
            "robot",
            "space",
            "Hz",
            "optimizer",
            "iterations",
            "best fitness (search)",
            "error",
            "U (BL/s)",
            "U/V",
            "Froude eff.",
        ],
        [
            [
                r["name"],
                r["robot"],
                r["space"],
                r["frequency"],
                r["optimizer"],
                r["iterations"],
                r["best_fitness"],
                r["error"],
                r["speed"],
                r["slip"],
                r["froude"],
            ]
            for r in rows
        ],
    )
    links = [(r["name"], f"{r['name']}/report.html") for r in rows]
    section = Section(
        "All optimisations",
        notes=[
            "Error, speeds and efficiencies come from re-simulating each run's best "
            "parameters at the default step (docs/fitting.md)."
        ],
        tables=[table],
        links=links,
    )
    return write_page(path, "Appendix: all optimisations", [section], f"salamuscle {__version__}")


def index_row(record, metrics: dict) -> dict:
    config = record.config
    return {
        "name": record.name,
        "robot": config["robot"] + ("" if config["tail"] else " (no tail)"),
        "space": config["space"],
        "frequency": float(config["frequency"]),
        "optimizer": config["optimizer"],
        "iterations": record.iterations,
        "best_fitness": record.best_fitness,
        "error": metrics.get("error"),
        "speed": metrics.get("speed_bl_per_s"),
        "slip": metrics.get("efficiency"),
        "froude": metrics.get("froude_efficiency"),
    }
