"""A robot run put together: the bus (a real adapter through python-can, or python-can's
in-process virtual bus with the emulated robot on its other end), the link and its clock,
the controller, and what comes out (the cycle log, and for an emulated run the body's
motion as a `salamuscle.Trajectory`, so that it is analysed and reported as a swim is)."""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import dataclass, replace

import can
import numpy as np
import pandas as pd

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.model.emg import ReconstructedEMG, default_phase_lag_profile
from salamuscle.model.morphology import Robot
from salamuscle.model.parameters import JointLimits
from salamuscle.model.water import Water
from salamuscle.robot import defaults
from salamuscle.robot.codec import Codec
from salamuscle.robot.config import RobotConfig
from salamuscle.robot.controller import Controller, LoopSettings, RunSummary, check_setup
from salamuscle.robot.cyclelog import SIDES, CycleLog
from salamuscle.robot.drive import EXPLICIT_LIMIT, Drive
from salamuscle.robot.emulator import EmulatedRobot, Faults, Timing, frame_bits
from salamuscle.robot.firmware import module_firmware
from salamuscle.robot.link import RealTimeLink, SimulatedLink
from salamuscle.simulate import SimulationInputs, Trajectory

CLOCKS = ("simulated", "real")
RECORD_INTERVAL = 0.01  # s, the trajectory's grid, as `simulate`'s default


def robot_test_stimulation(
    robot: Robot,
    frequency: float = defaults.FREQUENCY,
    lag_per_joint_deg: float = defaults.LAG_PER_JOINT_DEG,
) -> ReconstructedEMG:
    """The reconstructed EMG with a constant lag of ``lag_per_joint_deg`` degrees from
    each joint to the next (the thesis' robot test), at ``frequency`` Hz."""
    lag = float(validation.finite("lag per joint", lag_per_joint_deg, " degrees"))
    spacing = float(np.mean(np.diff(robot.joint_positions_bl))) if robot.n_joints > 1 else 1.0
    profile = default_phase_lag_profile(lag / 360.0 / spacing)
    return ReconstructedEMG.for_robot(robot, frequency=frequency, phase_lag=profile)


def open_bus(config: RobotConfig) -> can.BusABC:
    """The python-can bus of ``config.bus``; an adapter that cannot be opened is an
    InputError naming the interface and channel."""
    bus = config.bus
    try:
        return can.Bus(interface=bus.interface, channel=bus.channel, bitrate=bus.bitrate)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise InputError(
            f"cannot open the CAN interface {bus.interface!r} on channel {bus.channel!r}: {exc}"
        ) from None


def run_robot(
    config: RobotConfig,
    drive: Drive,
    loop: LoopSettings,
    should_stop: Callable[[], bool] = lambda: False,
    notify: Callable[[str], None] = lambda line: None,
) -> RunSummary:
    """Run the loop on the real bus of ``config`` in real time; the configuration is checked
    against the robot and the loop before the bus is opened (`check_setup`). ``notify``
    hears of modules falling silent and answering again."""
    check_setup(config, drive.robot.n_joints, loop, drive)
    bus = open_bus(config)
    try:
        log = CycleLog(drive.robot.n_joints, loop.period_s)
        controller = Controller(RealTimeLink(bus), Codec(config), drive, loop, log, notify)
        return controller.run(should_stop)
    finally:
        bus.shutdown()


@dataclass(frozen=True)
class EmulatedRun:
    """An emulated run: the controller's ``summary``, its cycle ``log``, the body's
    ``trajectory`` and the ``emulator`` (what its modules received and dropped)."""

    summary: RunSummary
    log: pd.DataFrame
    trajectory: Trajectory
    emulator: EmulatedRobot


def emulate(
    robot: Robot,
    drive: Drive,
    loop: LoopSettings,
    config: RobotConfig | None = None,
    *,
    timing: Timing | None = None,
    faults: Faults | None = None,
    clock: str = "simulated",
    water: Water | None = None,
    motor_armature: float = defaults.MOTOR_ARMATURE,
    plant_dt: float = 1e-3,
    should_stop: Callable[[], bool] = lambda: False,
    on_start: Callable[[EmulatedRobot], None] = lambda emulator: None,
    notify: Callable[[str], None] = lambda line: None,
    state_period_s: float = defaults.STATE_PERIOD_S,
) -> EmulatedRun:
    """Run ``drive`` with ``loop`` against ``robot`` emulated behind a python-can virtual
    bus (the interface of ``config`` is not used; its protocol and bit rate are), on the
    ``"simulated"`` clock (deterministic) or the ``"real"`` one (a thread keeps the
    emulator up with the wall clock). ``on_start`` is called once the emulator runs;
    ``notify`` as in `run_robot`; ``state_period_s``, how often modules running a CPG send
    their oscillators to their neighbours."""
    if clock not in CLOCKS:
        raise InputError(f"clock must be 'simulated' or 'real', got {clock!r}.")
    config = RobotConfig.default() if config is None else config
    check_setup(config, robot.n_joints, loop, drive)
    timing = Timing() if timing is None else timing
    if clock == "real":
        # Two cycles on the simulated clock first, so that whatever the run compiles is
        # compiled (or loaded from the cache) before the robot's thread and the wall clock
        # start: a compile in that thread holds its lock for minutes on a cold cache.
        saved = drive.activation.copy(), drive.activation_fast.copy()
        emulate(
            robot,
            drive,
            replace(loop, duration_s=2 * loop.period_s),
            config,
            timing=timing,
            water=water,
            motor_armature=motor_armature,
            plant_dt=plant_dt,
        )
        drive.activation, drive.activation_fast = saved
    firmware = None
    if loop.architecture == "modules" and drive.cpg is not None:
        check_state_load(config, state_period_s)
    if loop.architecture == "modules":
        firmware = module_firmware(
            drive,
            torque_limits=loop.safety.limits(robot.n_joints),
            velocity_filter_s=loop.velocity_filter_s,
            state_period_s=state_period_s,
        )
    channel = f"salamuscle-{uuid.uuid4()}"  # a bus of its own: runs in one process stay apart
    simulated = clock == "simulated"
    head = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    side = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    try:
        emulator = EmulatedRobot(
            robot,
            config,
            side,
            timing,
            faults,
            water=water,
            dt=plant_dt,
            motor_armature=motor_armature,
            firmware=firmware,
        )
        if simulated:
            link = SimulatedLink(
                head, emulator, timing.head_send_s, timing.head_receive_s, timing.head_compute_s
            )
        else:
            link = RealTimeLink(head)
            emulator.start_realtime()
        on_start(emulator)
        log = CycleLog(robot.n_joints, loop.period_s)
        try:
            controller = Controller(link, Codec(config), drive, loop, log, notify)
            summary = controller.run(lambda: should_stop() or emulator.unstable_at is not None)
        finally:
            emulator.finish(link.now() + 0.02 if simulated else None)
    finally:
        head.shutdown()
        side.shutdown()
    if emulator.unstable_at is not None:
        raise InputError(instability(emulator.unstable_at, drive, loop.period_s))
    frame = log.frame()
    return EmulatedRun(summary, frame, emulated_trajectory(emulator, frame, drive, water), emulator)


# The most of the bus the modules' oscillator frames may take: the head's reads, commands
# and broadcasts need the rest.
STATE_LOAD_LIMIT = 0.5


def check_state_load(config: RobotConfig, state_period_s: float) -> None:
    """Refuse, in one sentence, oscillator frames every ``state_period_s`` (s) from every
    module of ``config`` that would take more than `STATE_LOAD_LIMIT` of its bus."""
    period = float(validation.positive("oscillator state period", state_period_s, " s"))
    length = Codec(config).frame_bytes("oscillator_state") or 8
    busy = len(config.module_ids) * frame_bits(length) / config.bus.bitrate
    if busy > STATE_LOAD_LIMIT * period:
        raise InputError(
            f"oscillator frames every {period * 1e3:g} ms from {len(config.module_ids)} "
            f"modules would take {busy / period:.0%} of the {config.bus.bitrate / 1e3:g} kbit/s "
            f"bus (at most {STATE_LOAD_LIMIT:.0%}): give a period of at least "
            f"{busy / STATE_LOAD_LIMIT * 1e3:.2g} ms."
        )


def instability(when: float, drive: Drive, period: float) -> str:
    """Why an emulated body went unstable, in one sentence: when, and the largest c T / I
    the head's muscles reached (c their damping, T the period, I the joint's inertia as
    the law sees it)."""
    ratio, joint = drive.largest_damping_ratio
    reason = (
        "an explicit damper held over a period diverges once c T / I exceeds "
        f"{EXPLICIT_LIMIT:g}; try --head-law implicit"
        if drive.law == "explicit"
        else "the implicit law holds a joint of that inertia, but the loop's delays and the "
        "chain outran it"
    )
    return (
        f"the emulated body went unstable by t = {when:.3f} s (its state stopped being finite): "
        f"the head's {drive.law} muscle law reached c T / I = {ratio:.3g} at joint {joint + 1} "
        f"(T = {period * 1e3:g} ms, I = {drive.inertia[joint]:.3g} kg*m^2); {reason}, or a "
        "shorter --period, a larger --motor-armature or a lower --torque-limit "
        "(docs/robot.md, 'The head's muscle law')."
    )


def module_records(emulator: EmulatedRobot, grid: np.ndarray, name: str) -> np.ndarray:
    """(T, n, 2) of the modules' muscle quantity ``name`` (a field of
    `salamuscle.robot.firmware.ModuleOutput`) on ``grid`` (s), each module's last tick at or
    before each instant (zero before its first)."""
    out = np.zeros((grid.size, len(emulator.firmware), 2))
    for j, ident in enumerate(emulator.firmware):
        ticks = emulator.module_log[ident]
        if not ticks:
            continue
        times = np.array([t for t, _ in ticks])
        values = np.array([getattr(o, name) for _, o in ticks])
        index = np.searchsorted(times, grid, side="right") - 1
        out[index >= 0, j] = values[index[index >= 0]]
    return out


def emulated_trajectory(
    emulator: EmulatedRobot, log: pd.DataFrame, drive: Drive, water: Water | None = None
) -> Trajectory:
    """The emulated body's motion on a 10 ms grid, as a batch of one: the plant's states
    interpolated linearly, the torques its motors applied, and the head's muscle records
    (stimulation, activation, lengths, velocities, forces, metabolic rates) held from each
    cycle to the next. ``inputs`` names the robot, the drive's parameters and stimulation;
    its mode is the drive's."""
    states = emulator.record
    times = np.array([s.time for s in states])
    end = times[-1]
    grid = np.arange(0.0, end + 1e-9, RECORD_INTERVAL)
    robot = emulator.robot
    na = robot.n_joints

    def along(values: np.ndarray) -> np.ndarray:
        flat = values.reshape(values.shape[0], -1)
        out = np.stack([np.interp(grid, times, flat[:, c]) for c in range(flat.shape[1])], 1)
        return out.reshape(grid.size, *values.shape[1:])[None]

    pose = np.array([s.head_pose[0] for s in states])
    pose[:, 2] = np.unwrap(pose[:, 2])
    angles = np.array([s.joint_angles[0] for s in states])
    applied = np.zeros((len(states), angles.shape[1]))
    applied[:, :na] = np.array([s.applied[0] for s in states])
    cycles = log["t_start_s"].to_numpy() if len(log) else np.zeros(1)
    held = np.clip(np.searchsorted(cycles, grid, side="right") - 1, 0, None)

    def muscles(name: str, unit: str = "") -> np.ndarray:
        if emulator.firmware:  # the modules computed them: each module's ticks, held
            return module_records(emulator, grid, name)[None]
        if not len(log):
            return np.zeros((1, grid.size, na, 2))
        columns = [[f"{name}_{side}_{j + 1}{unit}" for side in SIDES] for j in range(na)]
        values = np.stack([log[c].to_numpy() for c in np.array(columns).ravel()], axis=1)
        return values.reshape(len(log), na, 2)[held][None]

    # Time beyond the stops, from the plant's states (they come at least once a cycle).
    beyond = np.abs(angles) > JointLimits().angle
    energy_rate = muscles("energy_rate", "_w")
    energy = (
        np.trapezoid(energy_rate[0], grid, axis=0)[None] if grid.size > 1 else energy_rate[0, :1]
    )
    ok = np.array([bool(states[-1].ok[0])])
    inputs = SimulationInputs(
        robot,
        drive.params,
        drive.stimulation,
        drive.mode,
        drive.wave,
        Water() if water is None else water,
        float(end),
        emulator.plant.dt,
        "bdf2",
        drive.w,
        "analytic",
        drive.activation_update,
        "umberger2010",
        JointLimits(),
    )
    return Trajectory(
        time=grid,
        head_pose=along(pose),
        head_velocity=along(np.array([s.head_velocity[0] for s in states])),
        joint_angles=along(angles),
        joint_velocities=along(np.array([s.joint_velocities[0] for s in states])),
        points=along(np.array([s.points[0] for s in states])),
        stimulation=muscles("stimulation"),
        activation=muscles("activation"),
        muscle_length=muscles("length", "_m"),
        muscle_velocity=muscles("velocity", "_m_s"),
        muscle_force=muscles("force", "_n"),
        joint_torque=along(applied),
        energy_rate=energy_rate,
        energy=energy,
        stop_time=(beyond[1:] * np.diff(times)[:, None]).sum(axis=0)[None],
        angle_range=np.stack([angles.min(axis=0), angles.max(axis=0)], axis=-1)[None],
        ok=ok,
        # Not watched: the plant starts its integrator afresh at every control period.
        step_oscillation=np.full(ok.shape, np.nan),
        inputs=inputs,
        oscillators=_oscillators(drive, emulator, grid),
    )


def _oscillators(drive: Drive, emulator: EmulatedRobot, grid: np.ndarray) -> np.ndarray | None:
    """The CPG's phases and amplitudes (1, T, N, 2) on ``grid``: the head's cycles, or each
    module's ticks where the modules ran it (a dead module's from its last tick on), each
    interpolated linearly and on from its last two states (the oscillators beat on); None
    without a CPG or with fewer than two states."""
    if drive.cpg is None:
        return None
    if emulator.firmware:
        histories = [
            [(t, out.oscillators) for t, out in ticks if out.oscillators is not None]
            for ticks in emulator.module_log.values()
        ]
    else:
        histories = [drive.cpg.history]
    if min(len(h) for h in histories) < 2:
        return None
    parts = [_along_history(history, grid) for history in histories]
    return np.concatenate(parts, axis=1)[None]


def _along_history(history: list, grid: np.ndarray) -> np.ndarray:
    """(T, n, 2) of a history of (time, state (n, 2)) on ``grid``."""
    times = np.array([t for t, _ in history])
    flat = np.array([state for _, state in history]).reshape(times.size, -1)
    out = np.stack([np.interp(grid, times, flat[:, c]) for c in range(flat.shape[1])], 1)
    late = grid > times[-1]
    rate = (flat[-1] - flat[-2]) / (times[-1] - times[-2])
    out[late] = flat[-1] + (grid[late, None] - times[-1]) * rate
    return out.reshape(grid.size, -1, 2)
