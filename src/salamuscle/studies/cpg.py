"""The CPG's study (thesis 6.4): what the stretch feedback does to the gait's recovery after
a lateral push, under twice the water's drag and to the timing of activation against
bending; the turn a drive difference makes; and the gait across 0.5-2 Hz against the
axolotl's (D'Aout and Aerts 1997: speed linear in tailbeat frequency, wavelength and
tail-tip amplitude independent of it), the open-loop EMG beside the CPG.

Every swim is the salamander robot with its tail and the shipped fitted muscles, its time
lag a phase of the CPG (docs/model.md, "The CPG").
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from salamuscle import analysis
from salamuscle.base.version import __version__
from salamuscle.envs.swimmer import SwimmerBatch
from salamuscle.fitting.timing_objective import published_reference, timing_distance
from salamuscle.io.output_folder import check_replaceable, write_staged
from salamuscle.io.parameter_file import default_set
from salamuscle.model import morphology
from salamuscle.model.cpg import CPG
from salamuscle.model.emg import ReconstructedEMG
from salamuscle.model.target import thesis_target
from salamuscle.model.water import Water
from salamuscle.simulate import simulate

MARKER = "study.json"
# The amplitude feedback's gain per unit of the phase's (rho = this x sigma).
AMPLITUDE_PER_PHASE = 0.05
# A pushed swim has recovered once its joint angles stay within this share of the push's
# peak departure from the unpushed swim's.
RECOVERED = 0.1


@dataclass(frozen=True)
class CPGPlan:
    """The study's runs: frequencies (Hz), turnings, phase feedback gains sigma (rad/s; rho
    = `AMPLITUDE_PER_PHASE` sigma), each swim's length and transient (s), the push's time
    (s) and lateral speed given to the head (m/s), and the drag's factor."""

    frequencies: tuple[float, ...] = (0.5, 0.75, 1.0, 1.5, 2.0)
    turnings: tuple[float, ...] = (-4.0, -2.0, 0.0, 2.0, 4.0)
    gains: tuple[float, ...] = (-5.0, 0.0, 2.0, 5.0)
    duration: float = 14.0
    transient: float = 5.0
    push_at: float = 6.0
    push_speed: float = 0.3
    drag_factor: float = 2.0
    # The lead sweep: the sensed stretch xi + tau dxi/dt, tau (s) at each of these gains.
    lead_gains: tuple[float, ...] = (-5.0, 5.0)
    leads: tuple[float, ...] = (0.0, 0.15, 0.3)

    @classmethod
    def quick(cls) -> CPGPlan:
        return cls((0.5, 1.0, 2.0), (-4.0, 0.0, 4.0), (0.0, 5.0), 9.0, 4.0, 4.0, leads=(0.0, 0.3))


def _setup():
    robot = morphology.salamander()
    return robot, default_set(robot, 1.0).parameters(robot)


def _cpg(
    robot, frequency: float, gain: float = 0.0, turning: float = 0.0, lead: float = 0.0
) -> CPG:
    return CPG.for_robot(
        robot,
        frequency,
        turning=turning,
        feedback_phase=gain,
        feedback_amplitude=AMPLITUDE_PER_PHASE * gain,
        feedback_lead=lead,
    )


def gait(traj, frequency: float, transient: float) -> dict:
    """A swim's gait over its window at ``frequency`` (Hz)."""
    result = analysis.analyse(
        traj, target=thesis_target(), transient=transient, frequency=frequency
    )[0]
    speed = result.speed_bl_per_s
    return {
        "frequency_hz": frequency,
        "speed_bl_per_s": speed,
        "stride_bl_per_cycle": speed / frequency,
        "wavelength_bl": result.wave_speed_bl_per_s / frequency,
        "tail_tip_amplitude_bl": float(result.lateral_displacement_bl[-1]),
        "last_joint_amplitude_rad": float(result.amplitude_rad[-1]),
        "error": result.error,
        "onset_after_longest_cycles": result.timing.onset_phase.tolist(),
    }


def frequency_sweep(plan: CPGPlan, progress=lambda text: None) -> dict:
    """The gait at each of ``plan.frequencies``, driven by the open-loop EMG (refused where
    the set's time lag exceeds a period, as `swim` refuses it) and by the CPG without
    feedback; with a straight-line fit of speed against frequency per drive."""
    robot, params = _setup()
    rows = []
    for f in plan.frequencies:
        progress(f"frequency {f:g} Hz")
        lag = float(params.time_lag[0])
        row = {"frequency_hz": f, "open_loop": None}
        if lag < 1.0 / f:
            emg = ReconstructedEMG.for_robot(robot, frequency=f)
            row["open_loop"] = gait(simulate(robot, params, emg, plan.duration), f, plan.transient)
        traj = simulate(robot, params, _cpg(robot, f), plan.duration)
        row["cpg"] = gait(traj, float(traj.oscillator_frequency[0]), plan.transient)
        rows.append(row)
    return {
        "rows": rows,
        "cpg_fit": speed_fit([r["cpg"] for r in rows]),
        "open_loop_fit": speed_fit([r["open_loop"] for r in rows if r["open_loop"]]),
    }


def speed_fit(gaits: list[dict]) -> dict:
    """Speed against frequency, least squares: slope (BL per cycle), intercept (BL/s), r^2;
    and how much stride, wavelength and tail-tip amplitude vary ((max - min) / mean)."""
    if len(gaits) < 2:
        return {}
    f = np.array([g["frequency_hz"] for g in gaits])
    u = np.array([g["speed_bl_per_s"] for g in gaits])
    slope, intercept = np.polyfit(f, u, 1)
    residual = u - (slope * f + intercept)
    r2 = 1.0 - residual.var() / u.var() if u.var() > 0 else float("nan")

    def spread(key: str) -> float:
        v = np.array([g[key] for g in gaits])
        return float((v.max() - v.min()) / abs(v.mean()))

    return {
        "slope_bl_per_cycle": float(slope),
        "intercept_bl_per_s": float(intercept),
        "r2": float(r2),
        "stride_spread": spread("stride_bl_per_cycle"),
        "wavelength_spread": spread("wavelength_bl"),
        "tail_tip_amplitude_spread": spread("tail_tip_amplitude_bl"),
    }


def turning_sweep(plan: CPGPlan, progress=lambda text: None) -> list[dict]:
    """Heading rate, speed along the path and turning radius (BL) at each turning."""
    robot, params = _setup()
    rows = []
    for turning in plan.turnings:
        progress(f"turning {turning:g}")
        traj = simulate(
            robot, params, _cpg(robot, 1.0, turning=turning), plan.duration, record_muscles=False
        )
        late = traj.time >= plan.transient
        t = traj.time[late]
        rate = float(np.polyfit(t, traj.head_pose[0, late, 2], 1)[0])
        centroid = traj.points[0, late].mean(axis=1)
        # cycle-averaged, so that the path is the body's, not its wiggle
        per_cycle = max(1, round(1.0 / (t[1] - t[0])))
        kernel = np.ones(per_cycle) / per_cycle
        smooth = np.stack([np.convolve(centroid[:, k], kernel, "valid") for k in range(2)], 1)
        path = float(np.linalg.norm(np.diff(smooth, axis=0), axis=1).sum())
        span = (smooth.shape[0] - 1) * (t[1] - t[0])
        speed = path / span / robot.reference_length
        radius = speed / abs(rate) if abs(rate) > 1e-9 else None
        rows.append(
            {
                "turning": turning,
                "heading_rate_rad_s": rate,
                "path_speed_bl_per_s": speed,
                "radius_bl": radius,
            }
        )
    return rows


def feedback_study(plan: CPGPlan, progress=lambda text: None) -> dict:
    """For each feedback gain: the steady gait and its timing against the published one,
    the same gait in ``drag_factor`` times the drag, and the recovery from a push."""
    robot, params = _setup()
    reference = published_reference()
    positions = robot.joint_positions_bl
    steady, drag = [], []
    base_water = Water()
    scale = {
        f"{kind}_{name}": getattr(getattr(base_water, kind), name) * plan.drag_factor
        for kind in ("head", "body", "tail")
        for name in ("normal_drag", "tangential_drag")
    }
    heavy = base_water.with_options(**scale)
    for gain in plan.gains:
        progress(f"feedback {gain:g} rad/s")
        for water, rows in ((base_water, steady), (heavy, drag)):
            traj = simulate(robot, params, _cpg(robot, 1.0, gain), plan.duration, water=water)
            rows.append(_timed_gait(traj, plan, positions, reference) | {"gain_rad_s": gain})
    for light, dense in zip(steady, drag, strict=True):
        dense["speed_change"] = dense["speed_bl_per_s"] / light["speed_bl_per_s"] - 1.0
        dense["frequency_change"] = dense["frequency_hz"] / light["frequency_hz"] - 1.0
        dense["amplitude_change"] = (
            dense["last_joint_amplitude_rad"] / light["last_joint_amplitude_rad"] - 1.0
        )
    leads = []
    for gain in plan.lead_gains:
        for lead in plan.leads:
            progress(f"feedback {gain:g} rad/s, lead {lead:g} s")
            traj = simulate(robot, params, _cpg(robot, 1.0, gain, lead=lead), plan.duration)
            timed = _timed_gait(traj, plan, positions, reference)
            leads.append(timed | {"gain_rad_s": gain, "lead_s": lead})
    progress("the pushes")
    return {
        "steady": steady,
        "leads": leads,
        "drag": drag,
        "push": push_recovery(plan, robot, params),
        "timing_reference": {
            "position_bl": reference.position_bl.tolist(),
            "onset_after_longest_cycles": reference.onset_after_longest_cycles.tolist(),
            "source": reference.source,
        },
    }


def _timed_gait(traj, plan: CPGPlan, positions, reference) -> dict:
    """A CPG swim's gait at the frequency it beat at, with its timing distance (cycles) from
    ``reference`` (`salamuscle.fitting.timing_objective`)."""
    timed = gait(traj, float(traj.oscillator_frequency[0]), plan.transient)
    onsets = np.array([timed["onset_after_longest_cycles"]])
    timed["timing_distance_cycles"] = float(timing_distance(onsets, positions, reference)[0])
    return timed


def push_recovery(plan: CPGPlan, robot, params) -> dict:
    """Pairs of swims, one pushed sideways at ``plan.push_at`` and one not, per gain, stepped
    together (`salamuscle.envs.SwimmerBatch`): the departure of the pushed body's joint angles
    from the unpushed one's, the time until it stays below `RECOVERED` of its peak, and the
    heading and speed it ends with."""
    gains = np.repeat(np.array(plan.gains, dtype=float), 2)
    n = gains.size
    batch = SwimmerBatch(n, robot, params, control="cpg")
    feedback = np.zeros((n, batch.cpg.n_oscillators, 3))
    feedback[:, :, 0] = gains[:, None]
    feedback[:, :, 1] = AMPLITUDE_PER_PHASE * gains[:, None]
    batch.feedback[:] = feedback
    rngs = [np.random.default_rng(0) for _ in range(n)]  # every copy the same start
    batch.reset(np.arange(n), rngs)
    steps = round(plan.duration / batch.period)
    at = round(plan.push_at / batch.period)
    drive = np.tile([batch.cpg.drive, 0.0], (n, 1))
    pushed = np.arange(0, n, 2)
    angles, headings, x = [], [], []
    for k in range(steps):
        if k == at:
            batch.v[pushed, 1] += plan.push_speed  # the head's world y velocity, m/s
        batch.step(drive)
        angles.append(batch.q[:, 3 : 3 + batch.n_joints].copy())
        headings.append(batch.q[:, 2].copy())
        x.append(batch.q[:, :2].copy())
    angles, headings, x = np.array(angles), np.array(headings), np.array(x)
    time = (np.arange(steps) + 1) * batch.period
    rows, departures = [], []
    for i, gain in enumerate(plan.gains):
        p, r = 2 * i, 2 * i + 1
        departure = np.linalg.norm(angles[:, p] - angles[:, r], axis=1)
        after = time > plan.push_at
        peak = float(departure[after].max())
        above = np.flatnonzero(after & (departure > RECOVERED * peak))
        recovered_at = time[above[-1]] if above.size else plan.push_at
        still = above.size and above[-1] == steps - 1
        last = time > plan.duration - 2.0
        travel = np.linalg.norm(x[-1] - x[np.flatnonzero(last)[0]], axis=1)
        rows.append(
            {
                "gain_rad_s": gain,
                "peak_departure_rad": peak,
                "recovery_s": None if still else float(recovered_at - plan.push_at),
                "heading_error_rad": float(headings[-1, p] - headings[-1, r]),
                "speed_ratio": float(travel[p] / travel[r]),
            }
        )
        departures.append(departure.tolist())
    return {"time_s": time.tolist(), "departure_rad": departures, "rows": rows}


def run_cpg_study(
    out: Path,
    plan: CPGPlan | None = None,
    overwrite: bool = False,
    progress: Callable[[str], None] = lambda text: None,
) -> dict:
    """Run the study of ``plan`` (default: the full one) and write ``out/report.html`` and
    ``out/study.json``; returns the study's numbers. An earlier study is only replaced with
    ``overwrite``."""
    out = Path(out)
    check_replaceable(out, MARKER, overwrite, "a CPG study")
    plan = CPGPlan() if plan is None else plan
    study = {
        "version": __version__,
        "plan": asdict(plan),
        "joint_positions_bl": morphology.salamander().joint_positions_bl.tolist(),
        "frequency": frequency_sweep(plan, progress),
        "turning": turning_sweep(plan, progress),
        "feedback": feedback_study(plan, progress),
    }
    progress("writing the report")

    def write(folder: Path) -> list[Path]:
        from salamuscle.report.cpg_study_page import write_cpg_study_page

        (folder / MARKER).write_text(json.dumps(study, indent=2) + "\n", encoding="utf-8")
        return [folder / MARKER, *write_cpg_study_page(study, folder)]

    write_staged(out, write)
    return study
