"""Sensitivity of swimming and of a fit to the water coefficients nobody measured.

Issue 14, part 4. The salamander robot with its tail at 1 Hz (10 s, analysed over the
whole cycles after 5 s by `salamuscle.analysis.analyse`, the one source of speed, wave
speed and error) in water whose coefficients are swept one at a time over their
plausible ranges, every other coefficient at its default (docs/water-sensitivity.md
gives the ranges and their sources):

- ``C_n``: the side (normal) drag of the head and body modules, 1.2-6.2 (default 2.567);
- ``C_t``: the tangential drag of the head and body modules, 0.02-0.3 (default 0.075);
- ``c_a``: the added-mass factor of every link, 0.5-1.5 (default 1);
- ``C_n tail``: the side drag of the tail plates, 1.2-2.0 (default 2.0).

At each value, with Lighthill's tail-tip reactive force off (``reactive`` 0, the default)
and at its full value (1):

- the **prescribed** swim: the joints follow thesis table 2.1 exactly; speed U (m/s and
  BL/s) and the slip U/V, V the body wave's speed from the joints' phase lags;
- the **shipped fit** (the named set ``fitted``) swimming on its muscles: U, U/V and its
  kinematic error against table 2.1, when only the water changes.

Both come from one `salamuscle.swim.simulate_swim` call (the swim and the target angles
imposed, in the same water), at the default step.

At the low and high end of each range (``reactive`` 0) and at the defaults, a **short
fit**: CMA-ES over the thesis' Full space (F_max, l_opt, r per joint, time lag; 25
dimensions) from the box centre, ``--population`` x ``--iterations``, seed ``--seed``,
at the search step (`salamuscle.fitting.Objective`, whose ``water`` is the swept one).
The defaults are fitted with ``--seeds`` seeds, whose spread is the yardstick for
whether the water moves the fitted parameters more than the optimiser's own noise does.
Each fit's best set is re-swum at the default step in its water (error, U, U/V).

Prints two markdown tables (swims, short fits) and a summary, and writes the figure.

    python benchmarks/water_sensitivity.py [--quick] [--figure PATH] [--json PATH]
        [--population 48] [--iterations 40] [--seeds 3] [--seed 0] [--no-fits]
    python benchmarks/water_sensitivity.py --replot results.json [--figure PATH]

``--json`` keeps every number (per-joint fitted parameters included); ``--replot`` prints
the tables and draws the figure again from such a file without simulating.

``--quick`` (a smoke run, under a minute once the engine is compiled): the ends of the
ranges only, fits of 16 x 4 with one seed, the figure to ./water_sensitivity_quick.png
unless ``--figure`` is given.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from salamuscle.fitting import Objective, ParameterSpace, make_optimizer, thesis_space
from salamuscle.io.parameter_file import load_parameters
from salamuscle.model import morphology
from salamuscle.model.morphology import Robot
from salamuscle.model.target import thesis_target
from salamuscle.model.water import Water
from salamuscle.report.curves import save_figure, subplots
from salamuscle.swim import prepare_swim, simulate_swim

FREQUENCY = 1.0  # Hz, the shipped fit's
DEFAULT_FIGURE = Path(__file__).resolve().parents[1] / "docs" / "images" / "water_sensitivity.png"
QUICK_FIGURE = Path("water_sensitivity_quick.png")
REACTIVE = (0.0, 1.0)  # Lighthill's tail-tip term off, and at the theory's full value


@dataclass(frozen=True)
class Axis:
    """One swept coefficient: ``options`` are the `Water.with_options` names set together
    to each value (dimensionless coefficients), ``values`` the full sweep, ``quick`` the
    sweep of ``--quick``, ``fitted`` the values (besides the default) a short fit is run
    at."""

    key: str
    label: str
    options: tuple[str, ...]
    values: tuple[float, ...]
    quick: tuple[float, ...]
    fitted: tuple[float, ...]

    def default(self, water: Water) -> float:
        """The value of this coefficient in ``water`` (every option holds the same)."""
        found = {
            getattr(getattr(water, o.split("_", 1)[0]), o.split("_", 1)[1]) for o in self.options
        }
        if len(found) != 1:
            raise ValueError(f"{self.key}: the options {self.options} differ in {water}.")
        return float(found.pop())

    def water(self, value: float, reactive: float = 0.0) -> Water:
        """The default water with this coefficient at ``value`` and ``reactive`` (0-1)."""
        return Water().with_options(reactive=reactive, **dict.fromkeys(self.options, value))


AXES = (
    Axis(
        "C_n",
        "side drag C_n (head, body)",
        ("head_normal_drag", "body_normal_drag"),
        (1.2, 2.0, 2.567, 3.5, 4.5, 6.2),
        (1.2, 6.2),
        (1.2, 6.2),
    ),
    Axis(
        "C_t",
        "tangential drag C_t (head, body)",
        ("head_tangential_drag", "body_tangential_drag"),
        (0.02, 0.04, 0.075, 0.15, 0.225, 0.3),
        (0.02, 0.3),
        (0.02, 0.3),
    ),
    Axis(
        "c_a",
        "added-mass factor c_a (all links)",
        ("head_added_mass", "body_added_mass", "tail_added_mass"),
        (0.5, 0.75, 1.0, 1.25, 1.5),
        (0.5, 1.5),
        (0.5, 1.5),
    ),
    Axis(
        "C_n tail",
        "side drag C_n (tail plates)",
        ("tail_normal_drag",),
        (1.2, 1.6, 2.0),
        (1.2,),
        (1.2,),
    ),
)


@dataclass(frozen=True)
class SwimPoint:
    """One water: the prescribed swim's speed (m/s, BL/s) and slip U/V, and the shipped
    fit's speed (BL/s), slip and kinematic error (1) on its muscles."""

    axis: str
    value: float
    reactive: float
    prescribed_speed_m_per_s: float
    prescribed_speed_bl_per_s: float
    prescribed_u_over_v: float
    fitted_speed_bl_per_s: float
    fitted_u_over_v: float
    fitted_error: float
    wall_s: float


@dataclass(frozen=True)
class FitPoint:
    """One short fit: its best set's error at the search step (``search_error``) and
    re-swum at the default step (``error``, with its speed in BL/s and U/V), the best
    point in the unit box (D,), the physical parameters per joint (N, m, m) and the time
    lag (s), and the fit's wall time (s)."""

    axis: str
    value: float
    seed: int
    search_error: float
    error: float
    speed_bl_per_s: float
    u_over_v: float
    unit: list[float]
    f_max_n: list[float]
    l_opt_m: list[float]
    r_m: list[float]
    time_lag_s: float
    wall_s: float


def progress(message: str) -> None:
    """A progress line on stderr, so that stdout holds only the tables."""
    print(message, file=sys.stderr, flush=True)


def swim(robot: Robot, axis: Axis, value: float, reactive: float) -> SwimPoint:
    """The prescribed swim and the shipped fit's swim in ``axis`` at ``value``."""
    began = time.perf_counter()
    setup = prepare_swim(
        robot, frequency=FREQUENCY, water=axis.water(value, reactive), animation=False
    )
    if setup.params_source != "fitted":
        raise RuntimeError(f"expected the shipped fit, got {setup.params_source!r}.")
    _, fitted, prescribed = simulate_swim(setup)
    return SwimPoint(
        axis.key,
        value,
        reactive,
        prescribed.speed_bl_per_s * robot.reference_length,
        prescribed.speed_bl_per_s,
        prescribed.efficiency,
        fitted.speed_bl_per_s,
        fitted.efficiency,
        fitted.error,
        time.perf_counter() - began,
    )


def short_fit(
    robot: Robot, axis: Axis, value: float, population: int, iterations: int, seed: int
) -> FitPoint:
    """A CMA-ES fit of the Full space in ``axis`` at ``value`` (``reactive`` 0), its best
    set re-swum at the default step."""
    began = time.perf_counter()
    water = axis.water(value)
    space = thesis_space("full", robot, FREQUENCY)
    objective = Objective(robot, space, thesis_target(), water=water)
    optimizer = make_optimizer("cmaes", space.dimension, population, seed)
    for _ in range(iterations):
        unit = optimizer.ask()
        optimizer.tell(unit, -objective.evaluate(unit).fitness)
    best = np.asarray(optimizer.best_x, dtype=float)
    search_error = 1.0 / -optimizer.best_cost if optimizer.best_cost < 0 else math.inf
    params = space.decode(best[None])
    error = speed = slip = math.nan
    setup = prepare_swim(robot, params, FREQUENCY, water=water, animation=False)
    traj, result, _ = simulate_swim(setup)
    if traj.ok[0]:
        error, speed, slip = result.error, result.speed_bl_per_s, result.efficiency
    return FitPoint(
        axis.key,
        value,
        seed,
        search_error,
        error,
        speed,
        slip,
        best.tolist(),
        params.f_max[0].tolist(),
        params.l_opt[0].tolist(),
        params.r[0].tolist(),
        float(params.time_lag[0]),
        time.perf_counter() - began,
    )


def shipped_unit(robot: Robot, space: ParameterSpace) -> list[float]:
    """The shipped fit (the named set ``fitted``) as a point of the Full space's unit box
    (its time lag in periods)."""
    params, _ = load_parameters("fitted", robot)
    low, high = space.bounds
    physical = np.concatenate([params.f_max[0], params.l_opt[0], params.r[0], params.time_lag])
    return ((physical - low) / (high - low)).tolist()


def unit_shift(a: Sequence[float], b: Sequence[float], space: ParameterSpace) -> float:
    """RMS difference of two unit-box points over the space's dimensions; the time lag
    wraps (a lag of 0.95 periods is 0.1 from one of 0.05)."""
    d = np.abs(np.asarray(a) - np.asarray(b))
    lag = space.names.index("time_lag")
    d[lag] = min(d[lag], 1.0 - d[lag])
    return float(np.sqrt(np.mean(d**2)))


GROUPS = ("F_max", "l_opt", "r", "time lag")


def group_means(unit: Sequence[float], space: ParameterSpace) -> dict[str, float]:
    """Mean position of each parameter group of a unit-box point in its range (0 low end,
    1 high end): F_max, l_opt and r over the joints, and the time lag in periods."""
    unit = np.asarray(unit, dtype=float)
    n = space.n_joints
    return {
        "F_max": float(unit[:n].mean()),
        "l_opt": float(unit[n : 2 * n].mean()),
        "r": float(unit[2 * n : 3 * n].mean()),
        "time lag": float(unit[-1]),
    }


def fmt(value: float, digits: int = 3) -> str:
    """A number for a table: ``digits`` significant digits, a dash if not finite."""
    return f"{value:.{digits}g}" if math.isfinite(value) else "-"


def swim_table(points: list[SwimPoint], defaults: dict[str, float]) -> str:
    """The markdown table of the swims, one row per axis and value, both reactive
    settings side by side."""
    by = {(p.axis, p.value, p.reactive): p for p in points}
    lines = [
        "| coefficient | value | prescribed U (m/s) | U (BL/s) | U/V | shipped fit U (BL/s) "
        "| U/V | error | reactive 1: prescribed U (BL/s) | U/V | shipped fit U (BL/s) | error |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for axis in AXES:
        for value in sorted({p.value for p in points if p.axis == axis.key}):
            off, on = by[(axis.key, value, 0.0)], by.get((axis.key, value, 1.0))
            mark = " (default)" if value == defaults[axis.key] else ""
            cells = [
                axis.key,
                f"{value:g}{mark}",
                fmt(off.prescribed_speed_m_per_s),
                fmt(off.prescribed_speed_bl_per_s),
                fmt(off.prescribed_u_over_v),
                fmt(off.fitted_speed_bl_per_s),
                fmt(off.fitted_u_over_v),
                fmt(off.fitted_error),
            ]
            if on is not None:
                cells += [
                    fmt(on.prescribed_speed_bl_per_s),
                    fmt(on.prescribed_u_over_v),
                    fmt(on.fitted_speed_bl_per_s),
                    fmt(on.fitted_error),
                ]
            else:
                cells += ["-"] * 4
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def fit_table(fits: list[FitPoint], space: ParameterSpace, reference: FitPoint) -> str:
    """The markdown table of the short fits: errors, the re-swum speed and slip, the mean
    fitted parameters and the shift from ``reference`` (the default water's first seed)."""
    lines = [
        "| coefficient | value | seed | error (search) | error (default step) | U (BL/s) "
        "| U/V | mean F_max (N) | mean l_opt (m) | mean r (m) | time lag (s) "
        "| shift from default (unit-box RMS) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for f in fits:
        shift = unit_shift(f.unit, reference.unit, space)
        cells = [
            f.axis,
            f"{f.value:g}",
            str(f.seed),
            fmt(f.search_error),
            fmt(f.error),
            fmt(f.speed_bl_per_s),
            fmt(f.u_over_v),
            f"{np.mean(f.f_max_n):.0f}",
            f"{np.mean(f.l_opt_m):.3f}",
            f"{np.mean(f.r_m):.3f}",
            f"{f.time_lag_s:.2f}",
            "0 (reference)" if f is reference else f"{shift:.3f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def relative_range(values: list[float], baseline: float) -> str:
    """(max - min) / baseline in percent, as text."""
    finite = [v for v in values if math.isfinite(v)]
    if not finite or not baseline:
        return "-"
    return f"{100 * (max(finite) - min(finite)) / abs(baseline):.0f} %"


def summary(
    points: list[SwimPoint],
    fits: list[FitPoint],
    defaults: dict[str, float],
    space: ParameterSpace,
) -> str:
    """One line per axis: how much speed, slip and error change over its range (reactive 0),
    against the default; and the seed-to-seed shift of the fitted parameters."""
    lines = ["Over each range (reactive 0), (max - min) / default:"]
    for axis in AXES:
        row = [p for p in points if p.axis == axis.key and p.reactive == 0.0]
        base = next(p for p in row if p.value == defaults[axis.key])
        prescribed = [p.prescribed_speed_bl_per_s for p in row]
        speed = [p.fitted_speed_bl_per_s for p in row]
        slip = [p.fitted_u_over_v for p in row]
        error = [p.fitted_error for p in row]
        lines.append(
            f"- {axis.key} {min(p.value for p in row):g}-{max(p.value for p in row):g}: "
            f"prescribed U {relative_range(prescribed, base.prescribed_speed_bl_per_s)}, "
            f"shipped-fit U {relative_range(speed, base.fitted_speed_bl_per_s)}, "
            f"shipped-fit U/V {relative_range(slip, base.fitted_u_over_v)}, "
            f"shipped-fit error {min(error):.3f}-{max(error):.3f}"
        )
    base_fits = [f for f in fits if f.axis == "default"]
    if len(base_fits) > 1:
        shifts = [
            unit_shift(a.unit, b.unit, space)
            for i, a in enumerate(base_fits)
            for b in base_fits[i + 1 :]
        ]
        lines.append(
            f"Seed-to-seed shift of the fitted parameters in the default water (unit-box RMS): "
            f"{min(shifts):.3f}-{max(shifts):.3f} over {len(base_fits)} seeds."
        )
    others = [f for f in fits if f.axis != "default"]
    if base_fits and others:
        reference = base_fits[0]
        water_shifts = [unit_shift(f.unit, reference.unit, space) for f in others]
        lines.append(
            f"Shift of the other waters' fits from the default's seed {reference.seed}: "
            f"{min(water_shifts):.3f}-{max(water_shifts):.3f}."
        )
        for group in GROUPS:
            seeds = [group_means(f.unit, space)[group] for f in base_fits]
            waters = [group_means(f.unit, space)[group] for f in others]
            lines.append(
                f"- mean {group} (position in its range): seeds {min(seeds):.2f}-"
                f"{max(seeds):.2f}, other waters {min(waters):.2f}-{max(waters):.2f}"
            )
    return "\n".join(lines)


def figure(
    points: list[SwimPoint],
    fits: list[FitPoint],
    defaults: dict[str, float],
    space: ParameterSpace,
    path: Path,
    shipped: Sequence[float] | None = None,
) -> Path:
    """Speed, U/V, error and the short fits' parameters against each coefficient, one
    column per coefficient; ``shipped`` (the shipped fit's unit-box point) is drawn as a
    reference in the parameter row."""
    fig, axes = subplots(4, len(AXES), figsize=(3.6 * len(AXES), 11.0), sharex="col", squeeze=False)
    styles = {0.0: "-", 1.0: "--"}
    base_fits = [f for f in fits if f.axis == "default"]
    for c, axis in enumerate(AXES):
        col = axes[:, c]
        for reactive, style in styles.items():
            row = sorted(
                (p for p in points if p.axis == axis.key and p.reactive == reactive),
                key=lambda p: p.value,
            )
            if not row:
                continue
            x = [p.value for p in row]
            tag = "" if reactive == 0.0 else ", reactive 1"
            col[0].plot(
                x,
                [p.prescribed_speed_bl_per_s for p in row],
                style,
                color="C0",
                marker="o",
                ms=3,
                label=f"prescribed{tag}",
            )
            col[0].plot(
                x,
                [p.fitted_speed_bl_per_s for p in row],
                style,
                color="C1",
                marker="o",
                ms=3,
                label=f"shipped fit{tag}",
            )
            col[1].plot(
                x, [p.prescribed_u_over_v for p in row], style, color="C0", marker="o", ms=3
            )
            col[1].plot(x, [p.fitted_u_over_v for p in row], style, color="C1", marker="o", ms=3)
            col[2].plot(
                x,
                [p.fitted_error for p in row],
                style,
                color="C1",
                marker="o",
                ms=3,
                label=f"shipped fit{tag}",
            )
        mine = [f for f in fits if f.axis == axis.key] + [
            FitPoint(**{**asdict(f), "value": defaults[axis.key]}) for f in base_fits
        ]
        mine.sort(key=lambda f: (f.value, f.seed))
        if mine:
            x = [f.value for f in mine]
            col[0].plot(
                x, [f.speed_bl_per_s for f in mine], "s", color="C2", ms=4, label="short fits"
            )
            col[1].plot(x, [f.u_over_v for f in mine], "s", color="C2", ms=4)
            col[2].plot(
                x, [f.error for f in mine], "s", color="C2", ms=4, label="short fits (default step)"
            )
            for g, group in enumerate(GROUPS):
                col[3].plot(
                    x,
                    [group_means(f.unit, space)[group] for f in mine],
                    "s",
                    color=f"C{g + 3}",
                    ms=4,
                    label=group,
                )
                first = [f for f in mine if f.seed == mine[0].seed]
                col[3].plot(
                    [f.value for f in first],
                    [group_means(f.unit, space)[group] for f in first],
                    ":",
                    color=f"C{g + 3}",
                    lw=1,
                )
        if shipped is not None:
            for g, group in enumerate(GROUPS):
                col[3].axhline(
                    group_means(shipped, space)[group],
                    color=f"C{g + 3}",
                    lw=0.8,
                    ls="--",
                    alpha=0.6,
                    label="shipped fit" if g == 0 else None,
                )
        for ax in col:
            ax.axvline(defaults[axis.key], color="0.6", lw=0.8, ls=":")
            ax.grid(alpha=0.3)
        col[0].set_title(axis.label, fontsize=10)
        col[3].set_xlabel(axis.key)
        col[3].set_ylim(-0.05, 1.05)
    axes[0, 0].set_ylabel("speed U (BL/s)")
    axes[1, 0].set_ylabel("U/V")
    axes[2, 0].set_ylabel("kinematic error")
    axes[3, 0].set_ylabel("fitted: mean position\nin the Full box (0-1)")
    axes[0, 0].legend(fontsize=7)
    axes[2, 0].legend(fontsize=7)
    axes[3, 0].legend(fontsize=7, ncol=2)
    fig.suptitle(
        "Salamander robot with tail, 1 Hz: one water coefficient at a time "
        "(dotted: default; dashed: reactive 1)",
        fontsize=10,
    )
    return save_figure(fig, path)


def run(args: argparse.Namespace, robot: Robot) -> dict:
    """Run the swims and the short fits that ``args`` ask for; the results as the JSON
    document ``--json`` writes (settings, swims, fits, wall times in s)."""
    population = args.population or (16 if args.quick else 48)
    iterations = args.iterations or (4 if args.quick else 40)
    n_seeds = args.seeds or (1 if args.quick else 3)
    defaults = {axis.key: axis.default(Water()) for axis in AXES}
    began = time.perf_counter()
    points: list[SwimPoint] = []
    for axis in AXES:
        values = sorted({*(axis.quick if args.quick else axis.values), defaults[axis.key]})
        for value in values:
            for reactive in REACTIVE:
                point = swim(robot, axis, value, reactive)
                points.append(point)
                progress(
                    f"swim {axis.key}={value:g} reactive={reactive:g}: prescribed "
                    f"{point.prescribed_speed_bl_per_s:.3f} BL/s, shipped fit "
                    f"{point.fitted_speed_bl_per_s:.3f} BL/s error {point.fitted_error:.3f} "
                    f"({point.wall_s:.1f} s)"
                )
    swims_s = time.perf_counter() - began

    fits: list[FitPoint] = []
    if not args.no_fits:
        default_axis = Axis("default", "defaults", AXES[0].options, (), (), ())
        runs = [(default_axis, defaults["C_n"], args.seed + k) for k in range(n_seeds)]
        runs += [(axis, v, args.seed) for axis in AXES for v in axis.fitted]
        for axis, value, seed in runs:
            point = short_fit(robot, axis, value, population, iterations, seed)
            fits.append(point)
            progress(
                f"fit {axis.key}={value:g} seed {seed}: error {point.search_error:.3f} "
                f"(search), {point.error:.3f} (default step), {point.wall_s:.1f} s"
            )
    return {
        "settings": {
            "population": population,
            "iterations": iterations,
            "seeds": n_seeds,
            "seed": args.seed,
            "quick": args.quick,
            "defaults": defaults,
        },
        "swims": [asdict(p) for p in points],
        "fits": [asdict(f) for f in fits],
        "swims_s": swims_s,
        "fits_s": time.perf_counter() - began - swims_s,
    }


def main(argv: Sequence[str] | None = None) -> None:
    """Parse the options, run the sweeps and fits (or read them back with ``--replot``),
    print the tables and write the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a smoke run (under a minute)")
    parser.add_argument("--figure", type=Path, default=None, help="where the PNG goes")
    parser.add_argument("--json", type=Path, default=None, help="write every number here")
    parser.add_argument(
        "--replot",
        type=Path,
        default=None,
        help="tables and figure from a --json file, no simulation",
    )
    parser.add_argument("--population", type=int, default=None, help="CMA-ES population")
    parser.add_argument("--iterations", type=int, default=None, help="CMA-ES iterations")
    parser.add_argument("--seeds", type=int, default=None, help="seeds of the default fit")
    parser.add_argument("--seed", type=int, default=0, help="the first seed")
    parser.add_argument("--no-fits", action="store_true", help="swims only")
    args = parser.parse_args(argv)

    began = time.perf_counter()
    robot = morphology.salamander()
    space = thesis_space("full", robot, FREQUENCY)
    if args.replot is not None:
        data = json.loads(args.replot.read_text())
    else:
        data = run(args, robot)
    settings = data["settings"]
    defaults = settings["defaults"]
    points = [SwimPoint(**p) for p in data["swims"]]
    fits = [FitPoint(**f) for f in data["fits"]]
    path = args.figure or (QUICK_FIGURE if settings["quick"] else DEFAULT_FIGURE)

    print("## Swims\n")
    print(swim_table(points, defaults))
    if fits:
        print(
            f"\n## Short fits (CMA-ES {settings['population']} x {settings['iterations']}, "
            "Full space)\n"
        )
        print(fit_table(fits, space, fits[0]))
    print()
    print(summary(points, fits, defaults, space))
    written = figure(points, fits, defaults, space, path, shipped_unit(robot, space))
    print(f"\nfigure: {written}")
    if args.replot is None:
        data["runtime_s"] = time.perf_counter() - began
        print(
            f"runtime: {data['runtime_s']:.0f} s (swims {data['swims_s']:.0f} s, "
            f"fits {data['fits_s']:.0f} s)"
        )
        if args.json is not None:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(data, indent=1))


if __name__ == "__main__":
    main()
