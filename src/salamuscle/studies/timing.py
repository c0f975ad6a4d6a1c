"""The timing study (issue 15, docs/timing.md "The timing study"): does any fitted model
reproduce the animal's timing of activation against bending, at what kinematic error and
what energy?

A model is one fitting run of a campaign (a parameter space and an EMG wave speed, on one
robot at one frequency). Its best set is swum at the default step (`FitConfig.swim_setup`,
the swim `salamuscle report` makes), and the swim's own timing (`salamuscle.analysis.Timing`)
is checked against the animal's pattern by `check_pattern`; `verdict` says in one sentence
what the models show. `run_timing_study` runs the missing fits (the campaign machinery,
resumable) and writes ``report.html`` and ``study.json``.

Units: phases in cycles (after the muscle's longest length, negative = before it, while the
muscle lengthens), positions in BL, wave speeds in BL per cycle, energy in J, power in W.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from salamuscle import analysis
from salamuscle.base.errors import InputError
from salamuscle.base.version import __version__
from salamuscle.fitting.campaign import Campaign, run_campaign
from salamuscle.fitting.run import FitConfig
from salamuscle.fitting.store import RunStore
from salamuscle.fitting.timing_objective import pareto_front, published_reference, timing_distance
from salamuscle.io.output_folder import check_replaceable, write_study
from salamuscle.model import morphology
from salamuscle.simulate import default_step
from salamuscle.swim import simulate_swim

MARKER = "study.json"
# The verdict rule (docs/timing.md, "The verdict rule"). An onset falls during lengthening
# at a joint when it does so in more than half of the cycles (`Timing.onset_during_lengthening`).
NEAR_LONGEST_CYCLES = 0.25  # within a quarter cycle: nearer the longest length than the shortest
MAJORITY = 0.5  # "most" joints of the rear half: a share above this
# An onset counts as during lengthening only this far (cycles) before the longest length:
# closer, it is at the longest length within the timing's resolution (a recorded sample is
# 0.01 cycle at 1 Hz, and the longest instant of a flat-topped length curve moves by a few
# samples from cycle to cycle). The fish's posterior onsets lie 0.17-0.28 cycle before it.
LENGTHENING_MARGIN_CYCLES = 0.05


@dataclass(frozen=True)
class PatternCheck:
    """One swim's timing against the animal's pattern (docs/timing.md, "The verdict rule").

    The joints are split at the middle of their span into a front and a rear half (a joint
    exactly at the middle belongs to neither). ``wave_speed_ratio`` is the EMG wave's speed
    over the curvature wave's; ``front_onset_cycles`` the circular mean of the front half's
    onsets after the longest length (cycles); ``rear_lengthening_share`` and
    ``front_lengthening_share`` the share of each half's joints whose onset falls during
    lengthening; ``onset_slope_cycles_per_bl`` the least-squares slope of the onsets
    (unwrapped along the body) against position, negative where the onset comes earlier in
    the length cycle towards the tail."""

    wave_speed_ratio: float
    front_onset_cycles: float
    front_lengthening_share: float
    rear_lengthening_share: float
    onset_slope_cycles_per_bl: float

    @property
    def emg_faster(self) -> bool:
        """The EMG wave runs faster than the bending wave."""
        return math.isfinite(self.wave_speed_ratio) and self.wave_speed_ratio > 1.0

    @property
    def rear_lengthening(self) -> bool:
        """Most of the rear half's onsets fall while the muscle is still lengthening."""
        return self.rear_lengthening_share > MAJORITY

    @property
    def shifts_towards_tail(self) -> bool:
        """The onset comes earlier in the length cycle from head to tail."""
        return self.onset_slope_cycles_per_bl < 0.0

    @property
    def front_near_longest(self) -> bool:
        """The front half's onsets lie within a quarter cycle of the longest length."""
        return abs(self.front_onset_cycles) < NEAR_LONGEST_CYCLES

    @property
    def reproduces(self) -> bool:
        """All four: the animal's pattern."""
        return (
            self.emg_faster
            and self.rear_lengthening
            and self.shifts_towards_tail
            and self.front_near_longest
        )

    def as_dict(self) -> dict:
        return {
            "wave_speed_ratio": analysis.json_ready(self.wave_speed_ratio),
            "front_onset_after_longest_cycles": analysis.json_ready(self.front_onset_cycles),
            "front_lengthening_share": analysis.json_ready(self.front_lengthening_share),
            "rear_lengthening_share": analysis.json_ready(self.rear_lengthening_share),
            "onset_slope_cycles_per_bl": analysis.json_ready(self.onset_slope_cycles_per_bl),
            "emg_faster": self.emg_faster,
            "rear_lengthening": self.rear_lengthening,
            "shifts_towards_tail": self.shifts_towards_tail,
            "front_near_longest": self.front_near_longest,
            "reproduces": self.reproduces,
        }


def check_pattern(
    positions_bl: np.ndarray,
    onset_after_longest_cycles: np.ndarray,
    onset_lengthening_fraction: np.ndarray,
    wave_speed_ratio: float,
) -> PatternCheck:
    """`PatternCheck` of the per-joint onsets (cycles after the longest length), the share of
    cycles each joint's onset fell during lengthening, and the EMG-to-curvature wave-speed
    ratio; joints are in order from head to tail. A joint's onset counts as during
    lengthening where it does so in most cycles and lies more than
    `LENGTHENING_MARGIN_CYCLES` before the longest length. A joint without an onset (NaN)
    counts as not lengthening and is left out of the slope and the front's mean."""
    positions = np.asarray(positions_bl, dtype=float)
    onset = np.asarray(onset_after_longest_cycles, dtype=float)
    ahead = np.nan_to_num(onset, nan=0.0) < -LENGTHENING_MARGIN_CYCLES
    lengthening = (np.nan_to_num(np.asarray(onset_lengthening_fraction, dtype=float)) > 0.5) & ahead
    middle = 0.5 * (positions[0] + positions[-1])
    front, rear = positions < middle, positions > middle
    unwrapped, _ = analysis.body_wave(positions, onset)
    seen = np.isfinite(unwrapped)
    slope = np.polyfit(positions[seen], unwrapped[seen], 1)[0] if seen.sum() >= 2 else math.nan
    return PatternCheck(
        wave_speed_ratio=float(wave_speed_ratio),
        front_onset_cycles=float(analysis.circular_mean_cycles(onset[front])),
        front_lengthening_share=float(lengthening[front].mean()) if front.any() else math.nan,
        rear_lengthening_share=float(lengthening[rear].mean()) if rear.any() else math.nan,
        onset_slope_cycles_per_bl=float(slope),
    )


@dataclass(frozen=True)
class ModelTiming:
    """One model of the study: run ``run``'s best set swum at the default step.

    ``space`` and ``emg_wave_speed`` (BL per cycle, the EMG's input) name the model;
    ``status``, ``iterations`` of ``iterations_planned`` say how far its fit went;
    ``search_error`` is the search's error of the set (None: not recorded), ``error`` the
    swim's. ``energy_per_cycle_j`` is the metabolic energy of all muscles over the analysis
    window divided by its cycles (J), ``mean_power_w`` that energy over the window's length
    (W). The wave speeds (BL per cycle) are the swim's; per joint (head to tail) at
    ``positions_bl``: onset and offset after the longest length (cycles) and the share of
    cycles whose onset fell during lengthening. ``check`` is `check_pattern` of them.
    ``timing_weight`` is the weight of the fit's timing term (0: none); ``timing_distance``
    the swim's onsets' distance (cycles) from the published onsets, as the fitness's timing
    term measures it (`salamuscle.fitting.timing_objective`), whatever the fit's weight."""

    run: str
    robot: str
    tail: bool
    frequency: float
    space: str
    emg_wave_speed: float
    status: str
    iterations: int
    iterations_planned: int
    search_error: float | None
    error: float
    energy_per_cycle_j: float
    mean_power_w: float
    emg_wave_speed_measured: float
    curvature_wave_speed: float
    positions_bl: np.ndarray
    onset_after_longest: np.ndarray
    offset_after_longest: np.ndarray
    onset_lengthening_fraction: np.ndarray
    timing_weight: float = 0.0
    timing_distance: float = math.nan

    @property
    def check(self) -> PatternCheck:
        """`check_pattern` of the onsets, their lengthening shares and the measured waves."""
        emg, bend = self.emg_wave_speed_measured, self.curvature_wave_speed
        ratio = emg / bend if math.isfinite(emg) and math.isfinite(bend) else math.nan
        return check_pattern(
            self.positions_bl, self.onset_after_longest, self.onset_lengthening_fraction, ratio
        )

    @property
    def label(self) -> str:
        """The model in words: its space and EMG wave speed."""
        return f"{self.space}, EMG wave {self.emg_wave_speed:g} BL/cycle"

    @classmethod
    def from_swim(cls, record, config: FitConfig, swum: analysis.SwimAnalysis) -> ModelTiming:
        """The model of the stored run ``record`` (`RunRecord`) of configuration ``config``,
        from the analysis ``swum`` of its best set's swim."""
        timing = swum.timing
        searched = None if record.best_evaluation is None else record.best_evaluation["error"]
        energy = float(np.sum(swum.energy_j))
        window = swum.window_end_s - swum.window_start_s
        return cls(
            run=record.name,
            robot=config.robot,
            tail=config.tail,
            frequency=config.frequency,
            space=config.space,
            emg_wave_speed=config.emg_wave_speed,
            status=record.status,
            iterations=record.iterations,
            iterations_planned=config.iterations,
            search_error=searched,
            error=swum.error,
            energy_per_cycle_j=energy / swum.n_cycles,
            mean_power_w=energy / window,
            emg_wave_speed_measured=timing.emg_wave_speed_bl_per_cycle,
            curvature_wave_speed=timing.curvature_wave_speed_bl_per_cycle,
            positions_bl=timing.positions_bl,
            onset_after_longest=timing.onset_phase,
            offset_after_longest=timing.offset_phase,
            onset_lengthening_fraction=timing.onset_lengthening_fraction,
            timing_weight=float(config.timing_weight),
            timing_distance=float(
                timing_distance(timing.onset_phase, timing.positions_bl, published_reference())[0]
            ),
        )

    def metrics(self) -> dict:
        """The model's entry in ``study.json`` (docs/formats.md); NaN as null."""
        return {
            "run": self.run,
            "robot": self.robot,
            "tail": self.tail,
            "frequency_hz": self.frequency,
            "space": self.space,
            "emg_wave_speed_bl_per_cycle": self.emg_wave_speed,
            "status": self.status,
            "iterations": self.iterations,
            "iterations_planned": self.iterations_planned,
            "search_error": self.search_error,
            "error": analysis.json_ready(self.error),
            "energy_per_cycle_j": analysis.json_ready(self.energy_per_cycle_j),
            "mean_power_w": analysis.json_ready(self.mean_power_w),
            "emg_wave_speed_measured_bl_per_cycle": analysis.json_ready(
                self.emg_wave_speed_measured
            ),
            "curvature_wave_speed_bl_per_cycle": analysis.json_ready(self.curvature_wave_speed),
            "joint_position_bl": analysis.json_ready(self.positions_bl),
            "activation_onset_after_longest_cycles": analysis.json_ready(self.onset_after_longest),
            "activation_offset_after_longest_cycles": analysis.json_ready(
                self.offset_after_longest
            ),
            "activation_onset_lengthening_fraction": analysis.json_ready(
                self.onset_lengthening_fraction
            ),
            "pattern": self.check.as_dict(),
            "timing_weight": self.timing_weight,
            "timing_distance_cycles": analysis.json_ready(self.timing_distance),
        }


def _by_error(models) -> list:
    return sorted(models, key=lambda m: m.error if math.isfinite(m.error) else math.inf)


def _cost(model: ModelTiming) -> str:
    return (
        f"{model.run} ({model.label}), at kinematic error {model.error:.3g} and "
        f"{model.energy_per_cycle_j:.3g} J per cycle"
    )


def verdict(models: list[ModelTiming]) -> str:
    """One plain sentence or two on what ``models`` show: which reproduce the animal's
    pattern (`PatternCheck.reproduces`) and at what error and energy, or, if none does, why
    not, and where the best kinematic fit stands."""
    if not models:
        raise InputError("the timing study needs at least one model.")
    n = len(models)
    passing = _by_error(m for m in models if m.check.reproduces)
    best = _by_error(models)[0]
    if passing:
        first = passing[0]
        text = (
            f"{len(passing)} of {n} models reproduce the animal's pattern (EMG wave faster "
            "than the bending wave, onsets near the longest length in front and moving into "
            f"lengthening towards the tail); the best of them is {_cost(first)}"
        )
        if first is best:
            return text + ", also the best kinematic fit of all."
        return text + f"; the best kinematic fit, {_cost(best)}, does not reproduce it."
    reasons: list[str] = []
    failures = [
        (
            lambda c: not c.rear_lengthening,
            "most rear-half onsets do not fall clearly during lengthening (more than "
            f"{LENGTHENING_MARGIN_CYCLES:g} cycle before the longest length)",
        ),
        (lambda c: not c.emg_faster, "the EMG wave is not faster than the bending wave"),
        (
            lambda c: not c.shifts_towards_tail,
            "the onset does not move earlier in the length cycle towards the tail",
        ),
        (
            lambda c: not c.front_near_longest,
            "the front half's onsets lie more than a quarter cycle from the longest length",
        ),
    ]
    lengthening = np.concatenate([m.onset_lengthening_fraction for m in models])
    if not np.any(np.nan_to_num(lengthening) > 0.5):  # says more than the rear half's reason
        reasons.append(f"onsets fall during shortening at every joint of {_every(n)}")
        failures = failures[1:]
    for failed, words in failures:
        count = sum(failed(m.check) for m in models)
        if count:
            reasons.append(f"{words} in {count} of {n}")
    onsets = best.onset_after_longest
    return (
        f"No model reproduces the animal's pattern: {'; '.join(reasons)}. The best kinematic "
        f"fit is {_cost(best)}; its onsets come {onsets[0]:+.2f} cycle after the longest "
        f"length at joint 1 and {onsets[-1]:+.2f} at joint {onsets.size}."
    )


def _every(n: int) -> str:
    return "the one model" if n == 1 else f"every one of the {n} models"


# Timing distances (cycles from the published onsets, RMS along the body) at which the
# study states the least kinematic error found: the fish's onsets themselves scatter by
# about 0.05 cycle between species and studies (docs/timing.md, "Published onset and offset
# phases"), and 0.25 is the distance of a pattern a quarter cycle off everywhere.
COST_DISTANCES = (0.05, 0.1, 0.15, 0.2, 0.25)


@dataclass(frozen=True)
class FrontPoint:
    """One set on the front of kinematic error against timing distance (cycles), from run
    ``run``: ``source`` "search" (a set the fit evaluated and kept on its front) or "swim"
    (the run's best set). A study swims every set it puts on its front, step check
    included, and gives the swim's numbers; ``reproduces`` says whether the swim passes
    the verdict rule."""

    run: str
    error: float
    timing_distance: float
    source: str
    reproduces: bool = False  # the swim passes the verdict rule (`check_pattern`)


@dataclass(frozen=True)
class TimingCost:
    """What the published timing costs in kinematic error (docs/timing.md, "What the
    timing costs"): the front, over every set the study's runs kept, of the kinematic error
    against the timing distance from the published onsets, by error. ``runs`` are the
    study's runs. Their points: each best set, and the search fronts of the runs fitted
    with a timing term against the published onsets at the swim's own step (a run pulled
    towards another reference keeps a front of distances from that one, and one searched at
    another step a front of other errors: of those only the best set joins). ``refused``
    counts the search's sets the study's swim refused (they depend on the step, or did not
    stay finite) and left off."""

    points: tuple[FrontPoint, ...]
    runs: tuple[str, ...]
    refused: int = 0

    def least_error_within(self, distance: float) -> FrontPoint | None:
        """The front's set of least error whose timing distance is at most ``distance``
        (cycles); None where no set comes that close."""
        for point in self.points:  # by error, so the first within reach is the least
            if point.timing_distance <= distance:
                return point
        return None

    def least_error_reproducing(self) -> FrontPoint | None:
        """The front's set of least error whose swim reproduces the animal's pattern (the
        verdict rule); None where none does."""
        return next((p for p in self.points if p.reproduces), None)

    def least_errors(self) -> list[tuple[float, FrontPoint | None]]:
        """(distance, `least_error_within` it) for each of `COST_DISTANCES`."""
        return [(d, self.least_error_within(d)) for d in COST_DISTANCES]

    def sentence(self) -> str:
        """The front in words: the least error found at each of `COST_DISTANCES`."""
        if not self.points:
            return "No set of the study has a finite error and timing distance."
        parts = []
        for d, point in self.least_errors():
            if point is None:
                parts.append(f"no set within {d:g} cycle")
                break
            parts.append(f"within {d:g} cycle, error {point.error:.3g} ({point.run})")
        closest = self.points[-1]
        text = (
            f"What the published timing costs in kinematic error, over the {len(self.runs)} "
            f"runs' fronts: {'; '.join(parts)}. The closest set found lies "
            f"{closest.timing_distance:.3g} cycle from the published onsets, at error "
            f"{closest.error:.3g} ({closest.run})."
        )
        passing = self.least_error_reproducing()
        text += (
            " No set on the front reproduces the animal's pattern (the verdict rule)."
            if passing is None
            else f" The front's set of least error that reproduces the animal's pattern "
            f"swims at error {passing.error:.3g}, {passing.timing_distance:.3g} cycle from "
            f"the published onsets ({passing.run})."
        )
        if self.refused:
            text += (
                f" {self.refused} of the searches' sets were left off the front: their "
                "swims depend on the step or did not stay finite."
            )
        return text

    def metrics(self) -> dict:
        """The ``timing_cost`` entry of ``study.json`` (docs/formats.md)."""
        within = {}
        for d, point in self.least_errors():
            within[f"{d:g}"] = None if point is None else {"error": point.error, "run": point.run}
        return {
            "reference": "published_emg_timing.csv",
            "runs": list(self.runs),
            "refused_search_sets": self.refused,
            "least_error_within_cycles": within,
            "least_error_reproducing_pattern": _point_summary(self.least_error_reproducing()),
            "front": [
                {
                    "run": p.run,
                    "error": p.error,
                    "timing_distance_cycles": p.timing_distance,
                    "source": p.source,
                    "reproduces": p.reproduces,
                }
                for p in self.points
            ],
        }


def _point_summary(point: FrontPoint | None) -> dict | None:
    if point is None:
        return None
    return {"error": point.error, "timing_distance_cycles": point.timing_distance, "run": point.run}


def timing_cost(
    models: list[ModelTiming],
    records,
    swim_set: Callable[[object, list[float]], tuple[float, float, bool] | None] | None = None,
) -> TimingCost:
    """The `TimingCost` of ``models`` and the stored ``records`` (`RunRecord`) of the
    study's runs. ``swim_set(record, unit)`` swims a set of a run's search front, giving
    (error, timing distance, whether it reproduces the pattern) or None where the swim
    refuses it; the front is then built from swims only: its search sets are swum, the
    refused ones left off, until every set on it is swum. Without ``swim_set`` the
    searches' own numbers are taken. A run's best set, which lies on its own front, joins
    once, as its model."""
    swum = [
        FrontPoint(m.run, float(m.error), float(m.timing_distance), "swim", m.check.reproduces)
        for m in models
    ]
    modelled = {m.run for m in models}
    searched = []  # (point, record, unit)
    for record in records:
        config = FitConfig.from_dict(record.config)
        if (
            config.timing_weight > 0
            and config.timing_reference in (None, "published")
            and _searched_as_swum(config)
        ):
            best = list(record.best_unit) if record.name in modelled else None
            for p in (record.best_evaluation or {}).get("front", []):
                if p["unit"] == best:  # swum already, as the run's model
                    continue
                point = FrontPoint(record.name, p["error"], p["timing_distance"], "search")
                searched.append((point, record, p["unit"]))
    checked = [swim_set is None] * len(searched)
    refused = 0
    while True:
        points = swum + [point for point, _, _ in searched]
        error = np.array([p.error for p in points], dtype=float)
        distance = np.array([p.timing_distance for p in points], dtype=float)
        front = pareto_front(error, distance)
        unchecked = [i - len(swum) for i in front if i >= len(swum) and not checked[i - len(swum)]]
        if not unchecked:
            runs = tuple(dict.fromkeys([m.run for m in models] + [r.name for r in records]))
            return TimingCost(tuple(points[i] for i in front), runs, refused)
        for k in sorted(unchecked, reverse=True):
            point, record, unit = searched[k]
            result = swim_set(record, unit)
            if result is None:
                del searched[k], checked[k]
                refused += 1
            else:
                error, distance, reproduces = result
                searched[k] = (
                    FrontPoint(point.run, error, distance, "search", reproduces),
                    record,
                    unit,
                )
                checked[k] = True


def _searched_as_swum(config: FitConfig) -> bool:
    """The run searched at the step and with the integrator its best set is swum at, so
    that its front's errors are the swim's."""
    robot = morphology.load_robot(config.robot, config.tail)
    return config.integrator == "bdf2" and config.dt == default_step(robot)


@dataclass(frozen=True)
class TimingStudy:
    """The study's models (in the order of the campaign or the store), its verdict, what
    the published timing costs in kinematic error, and the runs whose best set the swim
    refused, each (run, the swim's reason): they are left out of the verdict."""

    models: tuple[ModelTiming, ...]
    verdict: str
    cost: TimingCost
    refused: tuple[tuple[str, str], ...] = ()

    def metrics(self) -> dict:
        """``study.json`` (docs/formats.md)."""
        return {
            "salamuscle_version": __version__,
            "verdict": self.verdict,
            "rule": {
                "emg_faster": "EMG wave speed / curvature wave speed > 1",
                "rear_lengthening": f"share of rear-half joints with onsets during "
                f"lengthening > {MAJORITY:g}",
                "shifts_towards_tail": "least-squares slope of the onset after the longest "
                "length against position < 0 cycles/BL",
                "front_near_longest": f"|circular mean of the front half's onsets| < "
                f"{NEAR_LONGEST_CYCLES:g} cycle",
            },
            "models": [m.metrics() for m in self.models],
            "timing_cost": self.cost.metrics(),
            "refused_runs": [{"run": run, "reason": reason} for run, reason in self.refused],
        }


def study_runs(
    store: RunStore, names: list[str], progress: Callable[[str], None] = lambda text: None
) -> TimingStudy:
    """Swim the best set of each run ``names`` of ``store`` at the default step and judge
    the models. A run without a finished iteration is refused, naming it; a run whose best
    set the swim refuses (it depends on the step, or does not stay finite) is left out of
    the verdict, with the reason, unless every run's is."""
    records = [store.run(name) for name in names]  # unknown names fail before any swim
    for record in records:
        if record.best_unit is None:
            raise InputError(f"run {record.name!r} has no finished iteration to study.")
    models, refusals = [], []
    for record in records:
        progress(f"{record.name}: swimming the best set at the default step")
        config = FitConfig.from_dict(record.config)
        swum = _swim(config, record.best_unit, f"the best of {record.name}")
        if isinstance(swum, str):
            refusals.append((record.name, swum))
        else:
            models.append(ModelTiming.from_swim(record, config, swum))
    if not models:
        run, reason = refusals[0]
        raise InputError(f"no run's best set swims: run {run!r}: {reason}")
    progress("swimming the sets on the searches' fronts")
    cost = timing_cost(models, records, _swim_front_set)
    return TimingStudy(tuple(models), verdict(models), cost, tuple(refusals))


def _swim(config: FitConfig, unit, source: str) -> analysis.SwimAnalysis | str:
    """The analysis of the swim of ``unit`` under ``config`` at the default step (with the
    swim's step check), or why the swim refused it. A configuration that cannot be set up
    (a space file gone) is an error, not a refusal."""
    try:
        setup = config.swim_setup(unit, params_source=source)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None
    try:
        _, swum, _ = simulate_swim(setup)
    except InputError as exc:
        return str(exc)
    return swum


def _swim_front_set(record, unit) -> tuple[float, float, bool] | None:
    """`timing_cost`'s ``swim_set``: the swum error and distance of a set of ``record``'s
    front, and whether it reproduces the pattern, measured as the study's models are;
    None where the swim refuses it."""
    config = FitConfig.from_dict(record.config)
    swum = _swim(config, unit, f"a set of {record.name}'s front")
    if isinstance(swum, str):
        return None
    model = ModelTiming.from_swim(record, config, swum)
    return float(swum.error), float(model.timing_distance), model.check.reproduces


def write_timing_study(study: TimingStudy, out: Path, overwrite: bool = False) -> list[Path]:
    """Write ``out/report.html`` (the verdict, the tables and figures) and ``out/study.json``
    (every number), staged, so that an error leaves ``out`` as it was; a folder holding an
    earlier study is only replaced with ``overwrite``. Returns the files written."""
    from salamuscle.report.timing_study_page import write_timing_study_page

    return write_study(
        out,
        study.metrics(),
        lambda folder: write_timing_study_page(study, folder),
        overwrite,
        "a timing study",
        MARKER,
    )


@dataclass(frozen=True)
class StudyResult:
    """How `run_timing_study` ended: ``status`` done (``study`` and ``files`` written) or
    stopped (the campaign was asked to stop; nothing written, run it again to resume)."""

    status: str
    study: TimingStudy | None
    files: list[Path]


def run_timing_study(
    store: str | Path,
    out: Path,
    campaign: Campaign | None = None,
    names: list[str] | None = None,
    overwrite: bool = False,
    *,
    executor=None,
    on_run: Callable[[str, str], None] = lambda name, action: None,
    fit_progress: Callable = lambda report: None,
    should_stop: Callable[[], bool] = lambda: False,
    progress: Callable[[str], None] = lambda text: None,
) -> StudyResult:
    """The whole study (`salamuscle study timing`): with a ``campaign``, do its missing runs
    in the run store at ``store`` first (`salamuscle.fitting.campaign.run_campaign`: done
    runs skipped, unfinished ones resumed; ``executor``, ``on_run``, ``fit_progress`` and
    ``should_stop`` pass to it), then study ``names`` (default: the campaign's runs, or
    without a campaign every run of the store with a finished iteration) and write the
    report into ``out``. Every input is checked before the store is opened or a run starts;
    without a campaign the store must exist."""
    out, store = Path(out), Path(store)
    check_replaceable(out, MARKER, overwrite, "a timing study")
    if campaign is None and not store.is_file():
        raise InputError(f"no run store at {store}; give a campaign to run, or pass --store.")
    if campaign is not None and names is not None:
        planned = [name for name, _ in campaign.runs]
        unknown = [name for name in names if name not in planned]
        if unknown:
            raise InputError(
                f"run {unknown[0]!r} is not in the campaign (runs: {', '.join(planned)})."
            )
    with RunStore(store) as runs:
        if campaign is not None:
            results = run_campaign(
                campaign,
                runs,
                executor=executor,
                on_run=on_run,
                progress=fit_progress,
                should_stop=should_stop,
            )
            if any(r.status == "stopped" for r in results):
                return StudyResult("stopped", None, [])
        if names is None:
            if campaign is not None:
                names = [name for name, _ in campaign.runs]
            else:
                names = [r.name for r in runs.runs() if r.best_unit is not None]
        if not names:
            raise InputError(f"the store {store} holds no run with a finished iteration.")
        study = study_runs(runs, names, progress)
    progress("writing the report")
    return StudyResult("done", study, write_timing_study(study, out, overwrite))
