"""The studies of thesis chapter 5 on the emulated robot (simulated clock, default
latencies), written as one report: the loop-time ladder (5.3), stability against the
control period and the activation update (fig 5.1, 5.4), faults (5.3.5, 5.5), and the
muscles computed in the head or in the modules (6.6) against the engine.

Every number comes from a run of the controller against the emulated modules; the
thesis' figures stand beside them where it gives some.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from salamuscle import analysis
from salamuscle.base.errors import InputError
from salamuscle.base.version import __version__
from salamuscle.io.output_folder import check_replaceable, write_staged
from salamuscle.io.parameter_file import fitted_emg_wave_speed, load_parameters
from salamuscle.model import morphology
from salamuscle.model.cpg import CPG
from salamuscle.model.emg import ReconstructedEMG
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.target import thesis_target
from salamuscle.robot import defaults
from salamuscle.robot.controller import ARCHITECTURES, LoopSettings
from salamuscle.robot.cyclelog import n_joints, timing
from salamuscle.robot.drive import Drive, joint_inertia
from salamuscle.robot.emulator import Faults, Timing
from salamuscle.robot.session import EmulatedRun, emulate, robot_test_stimulation
from salamuscle.simulate import simulate

MARKER = "study.json"
# Thesis 5.3: the loop time of each step, 8 modules, ms (low, high).
LADDER = (
    ("poll angle, speed, torque; ack", "poll", True, True, (30.0, 30.0)),
    ("poll angle; ack", "poll", False, True, (15.0, 15.0)),
    ("poll angle; no ack", "poll", False, False, (11.5, 11.5)),
    ("broadcast; no ack", "broadcast", False, False, (5.0, 7.0)),
)


@dataclass(frozen=True)
class Plan:
    """How long and how many: the stability sweep's periods (s), frequencies (Hz), run
    length (s), the fault runs' length (s), the architectures' broadcast periods (s) and
    run length (s), and the periods (s) of the modules' oscillator frames with a CPG."""

    periods: tuple[float, ...] = (0.002, 0.005, 0.01, 0.02, 0.03, 0.04)
    frequencies: tuple[float, ...] = (0.5, 1.0)
    sweep_s: float = 10.0
    faults_s: float = 10.0
    broadcast_periods: tuple[float, ...] = (0.005, 0.008, 0.02, 0.05)
    architecture_s: float = 10.0
    state_periods: tuple[float, ...] = (0.003, 0.005, 0.02, 0.05)

    @classmethod
    def quick(cls) -> Plan:
        return cls((0.005, 0.01, 0.03), (0.5,), 6.0, 6.0, (0.008, 0.05), 6.0, (0.005, 0.05))


def _robot_test_drive(
    robot, frequency: float, activation: str = "exact", law: str = "explicit"
) -> Drive:
    # The thesis' law (explicit) unless told: the studies replicate its chapter 5.
    stimulation = robot_test_stimulation(robot, frequency)
    return Drive(
        robot,
        "muscle",
        MuscleParameters.uniform(robot.n_joints),
        stimulation,
        activation=activation,
        law=law,
    )


# The stability sweep's head laws: the thesis' (explicit, with its Euler activation or the
# exact one), and the implicit law `salamuscle robot` runs by default.
UPDATES = (("exact", "explicit"), ("euler", "explicit"), ("exact", "implicit"))


def loop_time_ladder(robot=None, seconds: float = 0.4) -> list[dict]:
    """The mean cycle time of each step of `LADDER`, the loop running back to back (a 1 ms
    period it cannot keep), against the thesis' figures."""
    robot = morphology.preset("salamander") if robot is None else robot
    rows = []
    for step, read, speed_torque, ack, (low, high) in LADDER:
        loop = LoopSettings(
            period_s=1e-3,
            duration_s=seconds,
            read=read,
            read_speed_torque=speed_torque,
            ack=ack,
            read_timeout_s=0.05,
            ack_timeout_s=0.05,
        )
        run = emulate(robot, _robot_test_drive(robot, 0.5), loop)
        mean = timing(run.log).mean_s
        rows.append(
            {
                "step": step,
                "emulated_ms": mean["cycle_s"] * 1e3,
                "read_ms": mean["read_s"] * 1e3,
                "write_ms": mean["write_s"] * 1e3,
                "thesis_low_ms": low,
                "thesis_high_ms": high,
                "within_20_percent": 0.8 * low <= mean["cycle_s"] * 1e3 <= 1.2 * high,
            }
        )
    return rows


def _gait(run: EmulatedRun, frequency: float, transient: float) -> dict:
    """What a run did over its window: amplitude, speed, peak torque, whether an activation
    left [0, 1] (an explicit update overshooting or diverging), and whether the gait was
    stable (no stop, no joint at the guard, torques clamped in under 5 % of the cycles)."""
    log = run.log
    n = n_joints(log)
    window = log["t_start_s"].to_numpy() >= transient
    torque = np.abs(log[[f"torque_{j}" for j in range(1, n + 1)]].to_numpy()[window])
    clamped = log[[f"clamped_{j}" for j in range(1, n + 1)]].to_numpy()[window].any(axis=1)
    guarded = log[[f"guarded_{j}" for j in range(1, n + 1)]].to_numpy()[window].any()
    activation = log[[c for c in log if c.startswith("activation_")]].to_numpy()
    amplitude = speed = math.nan
    if run.trajectory.time[-1] - transient >= 1.0 / frequency:  # a stopped run may be short
        result = analysis.analyse(run.trajectory, transient=transient, frequency=frequency)[0]
        amplitude, speed = float(np.mean(result.amplitude_rad)), result.speed_bl_per_s
    t = timing(log)
    outside = bool(activation.min() < -1e-9 or activation.max() > 1 + 1e-9)
    stable = run.summary.stop_reason is None and not guarded and clamped.mean() < 0.05
    return {
        "amplitude_rad": amplitude,
        "speed_bl_per_s": speed,
        "peak_torque_nm": float(torque.max()) if torque.size else math.nan,
        "clamped_fraction": float(clamped.mean()) if clamped.size else math.nan,
        "guarded": bool(guarded),
        "activation_outside_0_1": outside,
        "mean_cycle_ms": t.mean_s["cycle_s"] * 1e3,
        "mean_period_ms": t.mean_period_s * 1e3,
        "overruns": t.overruns,
        "stop_reason": run.summary.stop_reason,
        "stable": bool(stable),
    }


def stability_sweep(plan: Plan, robot=None, progress=lambda text: None) -> list[dict]:
    """The thesis' robot-test muscles at each frequency and period of ``plan``, with each
    activation update and head law of `UPDATES`."""
    robot = morphology.preset("salamander") if robot is None else robot
    rows = []
    for f in plan.frequencies:
        for period in plan.periods:
            for activation, law in UPDATES:
                progress(f"stability: {f:g} Hz, {period * 1e3:g} ms, {activation}, {law}")
                loop = LoopSettings(period_s=period, duration_s=plan.sweep_s)
                run = emulate(robot, _robot_test_drive(robot, f, activation, law), loop)
                row = {
                    "frequency_hz": f,
                    "period_ms": period * 1e3,
                    "activation": activation,
                    "law": law,
                }
                rows.append(row | _gait(run, f, plan.sweep_s / 2))
    return rows


FAULTS = (
    ("none", Faults()),
    ("20 % of replies lost", Faults(lost_reply_probability=0.2, seed=1)),
    ("every reply 3 ms late", Faults(late_reply_s=3e-3)),
    ("module 4 dies at 3 s", Faults(dead_modules={4: 3.0})),
    ("modules 2, 4, 6 die at 3 s", Faults(dead_modules={2: 3.0, 4: 3.0, 6: 3.0})),
    ("another node fills half the bus, 4000 frames/s", Faults(flood_frames_per_s=4000.0)),
    ("no pause between torque frames, a fast head", None),
)


def fault_runs(plan: Plan, robot=None, progress=lambda text: None) -> list[dict]:
    """The robot test at 0.5 Hz, 8 ms, with each fault of `FAULTS`: the gait, and what the
    safety functions did."""
    robot = morphology.preset("salamander") if robot is None else robot
    rows = []
    for name, faults in FAULTS:
        progress(f"faults: {name}")
        loop = LoopSettings(period_s=0.008, duration_s=plan.faults_s)
        timing_ = Timing()
        if faults is None:  # the head hands frames over at once: its buffer overflows
            loop = replace(loop, torque_pause_s=0.0)
            timing_ = replace(timing_, head_send_s=0.0, head_tx_buffer=2)
            faults = Faults()
        run = emulate(robot, _robot_test_drive(robot, 0.5), loop, timing=timing_, faults=faults)
        log = run.log
        n = n_joints(log)
        missing = int((log["answered"] < n).sum())
        silent = log[[f"silent_{j}" for j in range(1, n + 1)]].to_numpy()
        first_silent = float(log["t_start_s"][silent.any(axis=1)].iloc[0]) if silent.any() else None
        rows.append(
            {"fault": name}
            | _gait(run, 0.5, min(plan.faults_s / 2, 4.0))
            | {
                "cycles_missing_answers": missing,
                "first_silent_s": first_silent,
                "dropped_frames": int(sum(run.emulator.dropped.values())),
                "rejected_frames": int(sum(run.summary.rejected.values())),
            }
        )
    return rows


def _fitted_drive(robot, name: str = "fitted") -> Drive:
    """The shipped set ``name`` (``fitted``, or ``fitted-robot``: fitted with the modules'
    armature) with the EMG it was fitted with, at 1 Hz, the implicit law and the modules'
    armature: what `salamuscle robot emulate --params NAME` drives."""
    params, _ = load_parameters(name, robot)
    emg = ReconstructedEMG.for_robot(robot, fitted_emg_wave_speed(name), frequency=1.0)
    inertia = joint_inertia(robot, defaults.MOTOR_ARMATURE)
    return Drive(robot, "muscle", params, emg, inertia=inertia)


def _swum(traj, seconds: float) -> dict:
    """A run's kinematic error against the thesis' target, mean joint amplitude and speed
    over its second half (NaN where it stopped too soon), at 1 Hz or, for a CPG, at the
    frequency its oscillators beat at (`salamuscle.Trajectory.beat_frequency`, as a swim)."""
    transient = seconds / 2
    if traj.time[-1] - transient < 1.0:
        return {"error": math.nan, "amplitude_rad": math.nan, "speed_bl_per_s": math.nan}
    frequency = traj.beat_frequency(1.0)
    result = analysis.analyse(traj, transient=transient, frequency=frequency)[0]
    error = analysis.trajectory_error(traj, thesis_target(), transient, frequency)[0]
    return {
        "error": float(error),
        "amplitude_rad": float(np.mean(result.amplitude_rad)),
        "speed_bl_per_s": result.speed_bl_per_s,
    }


def _architecture_row(run: EmulatedRun, seconds: float, engine_error: float) -> dict:
    log = run.log
    n = n_joints(log)
    guarded = bool(log[[f"guarded_{j}" for j in range(1, n + 1)]].to_numpy().any())
    applied = np.abs(run.trajectory.joint_torque[0, :, :n])
    row = _swum(run.trajectory, seconds)
    return row | {
        "error_ratio": row["error"] / engine_error,
        "peak_torque_nm": float(applied.max()),
        "stop_reason": run.summary.stop_reason,
        "stable": bool(run.summary.stop_reason is None and not guarded),
    }


def _engine_swim(robot, params, stimulation, seconds: float):
    """The engine's swim of ``params`` on ``stimulation`` (an EMG or a CPG) for
    ``seconds`` with the modules' armature: the reference the emulated robot is held to."""
    return simulate(
        robot,
        params,
        stimulation,
        seconds,
        motor_armature=defaults.MOTOR_ARMATURE,
        record_muscles=False,
    )


# The shipped sets the study sets side by side: the plain fit and the fit for the robot.
SETS = ("fitted", "fitted-robot")


def architecture_study(
    plan: Plan,
    robot=None,
    progress=lambda text: None,
    with_faults: bool = True,
    with_sets: bool = True,
) -> dict:
    """The fitted set on the emulated robot with the muscles in the head and in the modules
    (issue 23, thesis 6.6), at each broadcast period of ``plan``, against the engine's
    muscle mode with the modules' armature; then (``with_sets``) each of `SETS` in the
    engine and on both architectures at the default period, and (``with_faults``) the
    modules architecture with faults."""
    robot = morphology.preset("salamander") if robot is None else robot
    seconds = plan.architecture_s
    reference = _fitted_drive(robot)
    progress("architectures: the engine's muscle mode")
    engine = _engine_swim(robot, reference.params, reference.stimulation, seconds)
    engine_row = _swum(engine, seconds)
    rows = []
    for architecture in ARCHITECTURES:
        for period in plan.broadcast_periods:
            progress(f"architectures: {architecture}, {period * 1e3:g} ms")
            loop = LoopSettings(period_s=period, duration_s=seconds, architecture=architecture)
            try:
                run = emulate(robot, _fitted_drive(robot), loop)
            except InputError as exc:  # the emulated body went unstable
                rows.append(
                    {"architecture": architecture, "period_ms": period * 1e3, "error": math.nan,
                     "error_ratio": math.nan, "amplitude_rad": math.nan,
                     "speed_bl_per_s": math.nan, "peak_torque_nm": math.nan,
                     "stop_reason": str(exc), "stable": False}
                )  # fmt: skip
                continue
            row = {"architecture": architecture, "period_ms": period * 1e3}
            rows.append(row | _architecture_row(run, seconds, engine_row["error"]))
    sets = []
    for name in SETS if with_sets else ():
        progress(f"architectures: the set {name}")
        drive = _fitted_drive(robot, name)
        row = {"set": name} | (
            engine_row
            if name == "fitted"
            else _swum(_engine_swim(robot, drive.params, drive.stimulation, seconds), seconds)
        )
        for architecture in ARCHITECTURES:
            # The plain fit at the default period is one of the runs above already.
            done = [
                r["error"]
                for r in rows
                if name == "fitted"
                and r["architecture"] == architecture
                and r["period_ms"] == defaults.PERIOD_S * 1e3
            ]
            if done:
                error = done[0]
            else:
                loop = LoopSettings(duration_s=seconds, architecture=architecture)
                error = _swum(emulate(robot, drive, loop).trajectory, seconds)["error"]
            row[f"{architecture}_error"] = error
            row[f"{architecture}_ratio"] = error / row["error"]
        sets.append(row)
    faults = []
    for name, fault in MODULE_FAULTS if with_faults else ():
        progress(f"architectures: modules, {name}")
        loop = LoopSettings(period_s=0.008, duration_s=seconds, architecture="modules")
        run = emulate(robot, _fitted_drive(robot), loop, faults=fault)
        silent = sum(
            out.state == "silent" for ticks in run.emulator.module_log.values() for _, out in ticks
        )
        faults.append(
            {"fault": name}
            | _architecture_row(run, seconds, engine_row["error"])
            | {"silent_module_ticks": int(silent)}
        )
    return {"engine": engine_row, "runs": rows, "sets": sets, "faults": faults}


# The CPG of the CPG study: the chain at 1 Hz with the stretch feedback on, so that the
# modules' oscillators depend on their bodies and on each other's frames.
MODULE_CPG_FEEDBACK = 3.0  # rad/s per unit stretch

CPG_FAULTS = (
    ("30 % of oscillator frames lost", Faults(lost_state_probability=0.3, seed=1)),
    ("90 % of oscillator frames lost", Faults(lost_state_probability=0.9, seed=1)),
    ("module 4 dies at 3 s", Faults(dead_modules={4: 3.0})),
)


def _cpg_row(run: EmulatedRun, cpg: CPG, seconds: float, engine_error: float) -> dict:
    """An architecture row, with the CPG's beat frequency and how far its neighbours'
    phase differences sit from their biases over the second half (cycles, the largest
    mean of the couplings between living modules)."""
    traj = run.trajectory
    dead = {run.emulator.modules[i].joint for i in run.emulator.faults.dead_modules}
    return _architecture_row(run, seconds, engine_error) | {
        "frequency_hz": float(traj.oscillator_frequency[0]),
        "locking_error_cycles": _locking_error(traj, cpg, seconds, dead),
    }


def _locking_error(traj, cpg: CPG, seconds: float, dead: set[int] = frozenset()) -> float:
    """How far the coupled pairs' phase differences sit from their biases over the second
    half (cycles): the largest circular mean over the couplings between living joints."""
    late = traj.time >= seconds / 2
    phase = traj.oscillators[0, late, :, 0]
    pairs, values = cpg.edges()
    alive = [e for e, (i, k) in enumerate(pairs) if i // 2 not in dead and k // 2 not in dead]
    offset = phase[:, pairs[alive, 0]] - phase[:, pairs[alive, 1]] + values[alive, 1]
    return float(np.abs(np.angle(np.exp(1j * offset).mean(axis=0))).max() / (2 * np.pi))


def module_cpg_study(plan: Plan, robot=None, progress=lambda text: None) -> dict:
    """The CPG in the modules (issue 25, thesis 6.4 and 6.6): the fitted set on the chain
    at 1 Hz with stretch feedback, its oscillators run in the modules and coupled over the
    bus, at each oscillator-frame period of ``plan`` and with faults, against the engine's
    CPG with the modules' armature and against the head running the CPG."""
    robot = morphology.preset("salamander") if robot is None else robot
    seconds = plan.architecture_s
    reference = _fitted_drive(robot)
    cpg = CPG.for_robot(
        robot, 1.0, emg_wave_speed=fitted_emg_wave_speed("fitted"),
        feedback_phase=MODULE_CPG_FEEDBACK,
    )  # fmt: skip
    progress("CPG in the modules: the engine")
    engine = _engine_swim(robot, reference.params, cpg, seconds)
    engine_row = _swum(engine, seconds) | {
        "frequency_hz": float(engine.oscillator_frequency[0]),
        "locking_error_cycles": _locking_error(engine, cpg, seconds),
    }

    def drive() -> Drive:
        return Drive(robot, "muscle", reference.params, cpg, inertia=reference.inertia)

    progress("CPG in the modules: the head runs it")
    loop = LoopSettings(duration_s=seconds)
    head = _cpg_row(emulate(robot, drive(), loop), cpg, seconds, engine_row["error"])
    rows, faults = [], []
    loop = LoopSettings(duration_s=seconds, architecture="modules")
    for period in plan.state_periods:
        progress(f"CPG in the modules: frames every {period * 1e3:g} ms")
        run = emulate(robot, drive(), loop, state_period_s=period)
        row = _cpg_row(run, cpg, seconds, engine_row["error"])
        rows.append({"state_period_ms": period * 1e3} | row)
    for name, fault in CPG_FAULTS:
        progress(f"CPG in the modules: {name}")
        run = emulate(robot, drive(), loop, faults=fault)
        faults.append({"fault": name} | _cpg_row(run, cpg, seconds, engine_row["error"]))
    return {"engine": engine_row, "head": head, "runs": rows, "faults": faults}


MODULE_FAULTS = (
    ("none", Faults()),
    ("20 % of broadcasts lost", Faults(lost_broadcast_probability=0.2, seed=1)),
    ("90 % of broadcasts lost", Faults(lost_broadcast_probability=0.9, seed=1)),
    ("module 4 dies at 3 s", Faults(dead_modules={4: 3.0})),
)


def write_studies(
    out: Path,
    plan: Plan | None = None,
    overwrite: bool = False,
    progress: Callable[[str], None] = lambda text: None,
) -> Path:
    """Run the three studies of ``plan`` (default: the full one) and write
    ``out/index.html`` (tables, figures) and ``out/study.json`` (every number); returns the
    page's path. A folder holding an earlier study is only replaced with ``overwrite``."""
    from salamuscle.report.html import Figure, Section, Table, write_page
    from salamuscle.robot.figures import (
        architecture_figure,
        faults_figure,
        ladder_figure,
        stability_figure,
    )

    out = Path(out)
    check_replaceable(out, MARKER, overwrite, "a robot study")
    plan = Plan() if plan is None else plan
    progress("the loop-time ladder")
    ladder = loop_time_ladder()
    sweep = stability_sweep(plan, progress=progress)
    faults = fault_runs(plan, progress=progress)
    architectures = architecture_study(plan, progress=progress)
    module_cpg = module_cpg_study(plan, progress=progress)

    def write(folder: Path) -> list[Path]:
        files = [folder / MARKER]
        (folder / MARKER).write_text(
            json.dumps(
                {
                    "version": __version__,
                    "ladder": ladder,
                    "stability": sweep,
                    "faults": faults,
                    "architectures": architectures,
                    "module_cpg": module_cpg,
                },
                indent=2,
            )
            + "\n",
            encoding="utf-8",
        )
        ladder_png = ladder_figure(ladder, folder / "ladder.png")
        stability_png = stability_figure(sweep, folder / "stability.png")
        faults_png = faults_figure(faults, folder / "faults.png")
        architecture_png = architecture_figure(architectures, folder / "architectures.png")
        files += [ladder_png, stability_png, faults_png, architecture_png]
        sections = [
            Section(
                "The loop-time ladder (thesis 5.3)",
                notes=[
                    "Eight modules; the loop runs back to back. The emulator's latencies "
                    "(docs/robot.md) were chosen so that this ladder comes out: the head's "
                    "0.44 ms per frame sent, 0.05 ms per frame taken in, 0.3 ms of "
                    "computation, a module's I2C transaction of 0.33 ms, 1 Mbit/s."
                ],
                tables=[
                    Table(
                        "Loop time per step (ms)",
                        ["step", "emulated", "read", "write", "thesis", "within 20 %"],
                        [
                            [
                                r["step"],
                                r["emulated_ms"],
                                r["read_ms"],
                                r["write_ms"],
                                f"{r['thesis_low_ms']:g}-{r['thesis_high_ms']:g}",
                                "yes" if r["within_20_percent"] else "no",
                            ]
                            for r in ladder
                        ],
                    )
                ],
                figures=[Figure(ladder_png, "Emulated loop time against the thesis'.")],
            ),
            Section(
                "Stability against the control period (thesis fig 5.1, 5.4)",
                notes=[
                    "The thesis' robot-test muscles (F_max 30 N, l_opt 0.090 m, r 0.095 m, "
                    "a 54 degree lag per joint), broadcast reads without acknowledge. A "
                    "period shorter than the loop (about 5.5 ms) runs back to back. Unstable: "
                    "a watchdog stop, a joint at its guard, or torques clamped in 5 % of the "
                    "cycles or more. An activation outside [0, 1] (explicit Euler overshooting "
                    "or diverging) has a column of its own."
                ],
                tables=[
                    Table(
                        "Stability",
                        [
                            "Hz",
                            "period (ms)",
                            "activation",
                            "law",
                            "actual period (ms)",
                            "amplitude (rad)",
                            "U (BL/s)",
                            "peak torque (N*m)",
                            "clamped",
                            "activation outside [0, 1]",
                            "stable",
                        ],
                        [
                            [
                                r["frequency_hz"],
                                r["period_ms"],
                                r["activation"],
                                r["law"],
                                r["mean_period_ms"],
                                r["amplitude_rad"],
                                r["speed_bl_per_s"],
                                r["peak_torque_nm"],
                                r["clamped_fraction"],
                                "yes" if r["activation_outside_0_1"] else "no",
                                "yes" if r["stable"] else "no",
                            ]
                            for r in sweep
                        ],
                    )
                ],
                figures=[Figure(stability_png, "Gait and peak torque against the period.")],
            ),
            Section(
                "Faults (thesis 5.3.5, 5.5)",
                notes=[
                    "0.5 Hz, an 8 ms period. The watchdog gives a module silent for 3 cycles "
                    "zero torque, and stops the run when more than 2 are silent."
                ],
                tables=[
                    Table(
                        "Faults",
                        [
                            "fault",
                            "amplitude (rad)",
                            "U (BL/s)",
                            "cycles missing answers",
                            "first silent (s)",
                            "dropped frames",
                            "stop",
                            "stable",
                        ],
                        [
                            [
                                r["fault"],
                                r["amplitude_rad"],
                                r["speed_bl_per_s"],
                                r["cycles_missing_answers"],
                                r["first_silent_s"],
                                r["dropped_frames"],
                                r["stop_reason"] or "",
                                "yes" if r["stable"] else "no",
                            ]
                            for r in faults
                        ],
                    )
                ],
                figures=[Figure(faults_png, "The gait, and the answers missed, with each fault.")],
            ),
            _architecture_section(architectures, architecture_png),
            _module_cpg_section(module_cpg),
        ]
        files.append(
            write_page(
                folder / "index.html",
                "The robot emulated: studies",
                sections,
                f"salamuscle {__version__}",
            )
        )
        return files

    progress("writing the report")
    write_staged(out, write)
    return out / "index.html"


def _architecture_section(study: dict, figure: Path):
    """The report's section on the two architectures."""
    from salamuscle.report.html import Figure, Section, Table

    engine = study["engine"]
    columns = ["period (ms)", "error", "x engine", "amplitude (rad)", "U (BL/s)", "peak (N*m)"]
    return Section(
        "The muscles in the head or in the modules (thesis 6.6)",
        notes=[
            "The shipped fitted set with the EMG it was fitted with, at 1 Hz, default latencies. "
            "Head: the head reads the angles, computes every muscle with the implicit law and "
            "sends each module its torque, once a period. Modules: the head sends the "
            "stimulation's phase once a period and reads the angles to supervise; each module "
            "computes its own muscles at 1 kHz from its own angle, clamps its torque and "
            "falls to zero without a broadcast for 0.1 s (docs/robot.md). The engine's "
            f"muscle mode with the modules' armature scores {engine['error']:.3f} "
            f"(U = {engine['speed_bl_per_s']:.3f} BL/s). 'fitted-robot' is the same fit "
            "made with the modules' armature in the engine (fit --motor-armature 0.005): "
            "what is fitted is what the robot can swim.",
        ],
        tables=[
            Table(
                "Gait against the period",
                ["architecture", *columns, "stable"],
                [
                    [
                        r["architecture"],
                        r["period_ms"],
                        r["error"],
                        r["error_ratio"],
                        r["amplitude_rad"],
                        r["speed_bl_per_s"],
                        r["peak_torque_nm"],
                        "yes" if r["stable"] else "no",
                    ]
                    for r in study["runs"]
                ],
            ),
            Table(
                "What is fitted against what the robot swims (8 ms)",
                ["set", "engine, armature", "head", "x engine", "modules", "x engine"],
                [
                    [
                        r["set"],
                        r["error"],
                        r["head_error"],
                        r["head_ratio"],
                        r["modules_error"],
                        r["modules_ratio"],
                    ]
                    for r in study["sets"]
                ],
            ),
            Table(
                "The modules architecture with faults (8 ms)",
                ["fault", "error", "x engine", "U (BL/s)", "silent module ticks", "stable"],
                [
                    [
                        r["fault"],
                        r["error"],
                        r["error_ratio"],
                        r["speed_bl_per_s"],
                        r["silent_module_ticks"],
                        "yes" if r["stable"] else "no",
                    ]
                    for r in study["faults"]
                ],
            ),
        ],
        figures=[Figure(figure, "Kinematic error against the period, and the engine's.")],
    )


def _module_cpg_section(study: dict):
    """The report's section on the CPG run in the modules."""
    from salamuscle.report.html import Section, Table

    engine, head = study["engine"], study["head"]
    columns = ["error", "x engine", "beat (Hz)", "locking error (cycles)", "U (BL/s)", "stable"]

    def cells(r: dict) -> list:
        return [
            r["error"],
            r["error_ratio"],
            r["frequency_hz"],
            r["locking_error_cycles"],
            r["speed_bl_per_s"],
            "yes" if r["stable"] else "no",
        ]

    return Section(
        "The CPG in the modules (thesis 6.4, 6.6)",
        notes=[
            "The fitted set on the CPG chain at 1 Hz with stretch feedback "
            f"(sigma = {MODULE_CPG_FEEDBACK:g} rad/s), default latencies, 8 ms periods. The "
            "head broadcasts the drive and turning once a period; each module runs its "
            "joint's two oscillators at 1 kHz from its own angle, sends them every few ms "
            "in its own slot, and couples them to its neighbours' last frames, advanced at "
            "the intrinsic frequency (docs/robot.md, 'The CPG in the modules'). Locking "
            "error: the largest mean offset of a coupled pair's phase difference from its "
            "bias over the second half. The engine's CPG with the modules' armature scores "
            f"{engine['error']:.3f} at {engine['frequency_hz']:.4f} Hz (locking error "
            f"{engine['locking_error_cycles']:.4f} cycles: the feedback's own); the head "
            f"running the CPG every 8 ms {head['error']:.3f} at {head['frequency_hz']:.4f} Hz.",
        ],
        tables=[
            Table(
                "Against the oscillator frames' period",
                ["frame period (ms)", *columns],
                [[r["state_period_ms"], *cells(r)] for r in study["runs"]],
            ),
            Table(
                "With faults (5 ms frames)",
                ["fault", *columns],
                [[r["fault"], *cells(r)] for r in study["faults"]],
            ),
        ],
    )
