"""The head's loop against the robot emulated behind its CAN bus: it swims like the engine
when nothing lies between them, the thesis' loop-time ladder comes out, and the safety
functions do what they promise."""

import math

import can
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from salamuscle import analysis
from salamuscle.model import morphology
from salamuscle.model.parameters import MuscleParameters
from salamuscle.robot import defaults
from salamuscle.robot.codec import Codec
from salamuscle.robot.config import RobotConfig
from salamuscle.robot.controller import Controller, LoopSettings
from salamuscle.robot.cyclelog import CycleLog
from salamuscle.robot.drive import Drive
from salamuscle.robot.emulator import Faults, Timing
from salamuscle.robot.safety import SafetySettings
from salamuscle.robot.session import emulate, robot_test_stimulation
from salamuscle.simulate import simulate
from salamuscle.studies.robot import loop_time_ladder

ROBOT = morphology.preset("salamander")
CONFIG = RobotConfig.default()


def _drive(frequency=0.5, activation="exact"):
    stimulation = robot_test_stimulation(ROBOT, frequency)
    return Drive(ROBOT, "muscle", MuscleParameters.uniform(8), stimulation, activation=activation)


def test_with_nothing_between_them_the_controller_swims_like_the_engine():
    """A 2 ms period, no latency, no motor lag: the explicit controller and the engine's
    own (implicit) muscle mode at 2 ms, on the same body with its motors' inertia."""
    drive = _drive(1.0)
    loop = LoopSettings(period_s=2e-3, duration_s=4.0, torque_pause_s=0.0)
    run = emulate(ROBOT, drive, loop, timing=Timing.ideal(), plant_dt=5e-4)
    ours = analysis.analyse(run.trajectory, transient=2.0, frequency=1.0)[0]
    engine = simulate(
        ROBOT, drive.params, drive.stimulation, 4.0, 2e-3, motor_armature=defaults.MOTOR_ARMATURE
    )
    theirs = analysis.analyse(engine, transient=2.0)[0]
    np.testing.assert_allclose(ours.amplitude_rad, theirs.amplitude_rad, rtol=0.05)
    np.testing.assert_allclose(ours.phase_lag_rad, theirs.phase_lag_rad, atol=0.1)
    assert ours.speed_bl_per_s == pytest.approx(theirs.speed_bl_per_s, rel=0.05)


def test_the_loop_time_ladder_of_the_thesis_comes_out():
    rows = loop_time_ladder(seconds=0.2)
    for row in rows:
        assert row["within_20_percent"], row
    times = [r["emulated_ms"] for r in rows]
    assert times == sorted(times, reverse=True)  # each step of the thesis' gains time


class _Replies:
    """A link whose modules answer every broadcast at once with the given angles and
    acknowledge every torque command that asks for it, and which keeps every frame the
    head sends."""

    def __init__(self, angles):
        self.codec = Codec(CONFIG)
        self.angles = angles
        self.sent: list[can.Message] = []
        self.inbox: list[can.Message] = []
        self.t = 0.0

    def now(self):
        return self.t

    def send(self, message):
        self.sent.append(message)
        frame = self.codec.decode(message)
        if frame.kind == "position_request":
            for j, ident in enumerate(CONFIG.module_ids):
                reply = self.codec.position_reply(ident, self.angles[j], frame.sequence)
                self.inbox.append(reply)
        if frame.kind == "torque_command" and frame.ack:
            self.inbox.append(self.codec.torque_ack(frame.module))

    def recv(self, deadline):
        if self.inbox:
            return self.inbox.pop(0)
        self.t = max(self.t, deadline)
        return None

    def arrival(self, message):
        return self.t

    def sleep_until(self, t):
        self.t = max(self.t, t)

    def computed(self, wall_s):
        pass

    def torques(self):
        frames = [self.codec.decode(m) for m in self.sent]
        return [f.value for f in frames if f.kind == "torque_command"]

    def last_torques(self):
        """{module: the value of the last torque command it was sent}."""
        frames = [self.codec.decode(m) for m in self.sent]
        return {f.module: f.value for f in frames if f.kind == "torque_command"}


class _FaultyBus(_Replies):
    """`_Replies` whose sends number ``failing`` (1-based) raise the error socketcan gives
    for a full transmit queue, and whose modules in ``deaf`` take no zero torque (and so
    acknowledge none) the first ``deaf[module]`` times they are sent one."""

    def __init__(self, angles, failing=(), deaf=None):
        super().__init__(angles)
        self.failing, self.deaf, self.tries = set(failing), dict(deaf or {}), 0

    def send(self, message):
        self.tries += 1
        if self.tries in self.failing:
            raise can.CanOperationError("Failed to transmit: No buffer space available [Errno 105]")
        frame = self.codec.decode(message)
        if frame.kind == "torque_command" and frame.value == 0.0 and self.deaf.get(frame.module):
            self.deaf[frame.module] -= 1
            self.sent.append(message)  # sent, then lost: no torque change, no acknowledge
            return
        super().send(message)


def _three_cycles(link):
    drive = Drive(ROBOT, "muscle", MuscleParameters.uniform(8, f_max=80.0), _drive().stimulation)
    drive.activation[:] = 0.5  # torques that are not zero
    loop = LoopSettings(period_s=0.01, duration_s=0.03)
    return Controller(link, link.codec, drive, loop, CycleLog(8, 0.01)).run()


def test_every_module_gets_its_zero_through_bus_errors():
    """Three cycles are 27 sends; sends 30 and 31 (module 3's exit zero, twice) fail as a
    full socketcan queue does: the zero is sent again, and every module gets its own."""
    link = _FaultyBus([0.3] * 8, failing=(30, 31))
    summary = _three_cycles(link)
    assert summary.unconfirmed_zeros == ()
    assert link.last_torques() == dict.fromkeys(CONFIG.module_ids, 0.0)


def test_a_lost_zero_is_sent_again_and_an_unacknowledged_one_is_reported():
    from salamuscle.robot.controller import ZERO_TRIES

    link = _FaultyBus([0.3] * 8, deaf={3: 1, 6: 99})
    summary = _three_cycles(link)
    zeros = [
        f.module
        for f in map(link.codec.decode, link.sent)
        if f.kind == "torque_command" and f.value == 0.0 and f.ack
    ]
    assert zeros.count(3) == 2 and zeros.count(6) == ZERO_TRIES
    assert all(zeros.count(m) == 1 for m in (1, 2, 4, 5, 7, 8))
    assert summary.unconfirmed_zeros == (6,)


@settings(max_examples=60, deadline=None)
@given(
    angles=st.lists(st.floats(-1.5, 1.5), min_size=8, max_size=8),
    f_max=st.floats(1.0, 200.0),
    r=st.floats(0.001, 0.139),
    limit=st.floats(0.05, 3.0),
)
def test_a_torque_above_the_clamp_is_never_sent(angles, f_max, r, limit):
    link = _Replies(angles)
    params = MuscleParameters.uniform(8, f_max=f_max, r=r)
    drive = Drive(ROBOT, "muscle", params, robot_test_stimulation(ROBOT))
    drive.activation[:] = 1.0  # fully active: the largest forces the muscles give
    loop = LoopSettings(period_s=0.01, duration_s=0.03, safety=SafetySettings(torque_limit=limit))
    Controller(link, link.codec, drive, loop, CycleLog(8, 0.01)).run()
    sent = link.torques()
    assert len(sent) == 3 * 8 + 8  # three cycles, then the zeros of the exit
    half_count = 0.5 / CONFIG.protocol.torque_counts_per_nm
    assert max(abs(t) for t in sent) <= limit + half_count
    assert sent[-8:] == [0.0] * 8


def test_a_joint_beyond_its_guard_gets_no_torque_that_bends_it_further():
    angles = [1.45, -1.45, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    link = _Replies(angles)
    params = MuscleParameters.uniform(8, f_max=100.0, r=0.1)
    drive = Drive(ROBOT, "passive", params)  # passive forces pull the joints back
    log = CycleLog(8, 0.01)
    loop = LoopSettings(period_s=0.01, duration_s=0.01, safety=SafetySettings(angle_guard=1.3))
    Controller(link, link.codec, drive, loop, log).run()
    sent = link.torques()[:8]
    assert sent[0] < 0 < sent[1]  # a restoring torque passes
    # With a PD law pushing further, the guard takes it away, and the log says so.
    wave_drive = Drive(ROBOT, "pd", wave=_far_wave(), pd_gains=(5.0, 0.0))
    link = _Replies(angles)
    log = CycleLog(8, 0.01)
    Controller(link, link.codec, wave_drive, loop, log).run()
    assert link.torques()[:2] == [0.0, 0.0]
    assert log.frame()["guarded_1"].iloc[0] and log.frame()["guarded_2"].iloc[0]


def _far_wave():
    from salamuscle.model.wave import JointWave

    # Joint 1 held at +1.55 rad, joint 2 at -1.55: beyond the guard, further than measured.
    return JointWave([1.55, 1.55] + [0.0] * 6, [-math.pi / 2, math.pi / 2] + [0.0] * 6, 1e-6)


def test_a_module_that_dies_gets_zero_torque_and_too_many_stop_the_run():
    loop = LoopSettings(period_s=0.008, duration_s=3.0)
    heard = []
    run = emulate(ROBOT, _drive(), loop, faults=Faults(dead_modules={4: 1.0}), notify=heard.append)
    log = run.log
    assert run.summary.stop_reason is None
    # The operator is told once, when it happens; a dead module acknowledges no zero.
    assert len(heard) == 1 and heard[0].startswith("module 4 (joint 4) silent at 1.0")
    assert run.summary.unconfirmed_zeros == (4,)
    after = log["t_start_s"] > 1.0 + 4 * 0.008
    assert log.loc[after, "silent_4"].all() and (log.loc[after, "torque_4"] == 0).all()
    assert not log.loc[after, "silent_3"].any()
    # Three dead modules (more than the 2 allowed): all torques to zero, run stopped.
    faults = Faults(dead_modules={2: 1.0, 4: 1.0, 6: 1.0})
    run = emulate(ROBOT, _drive(), loop, faults=faults)
    reason = run.summary.stop_reason
    assert reason is not None and "3 modules (joints 2, 4, 6)" in reason
    assert run.summary.unconfirmed_zeros == (2, 4, 6)
    last = run.log.iloc[-1]
    assert last["note"] == reason and 1.0 < last["t_start_s"] < 1.1
    assert all(last[f"torque_{j}"] == 0.0 for j in range(1, 9))
    # ... and every module received a zero torque last.
    last_command = {}
    for frame in run.emulator.received:
        if frame.kind == "torque_command":
            last_command[frame.module] = frame.value
    assert all(last_command[m] == 0.0 for m in (1, 3, 5, 7, 8))


def test_an_euler_activation_above_its_limit_is_warned_of_and_goes_unstable():
    loop = LoopSettings(period_s=0.03, duration_s=4.0)
    run = emulate(ROBOT, _drive(activation="euler"), loop)
    assert any("unstable at a period of 30 ms" in w for w in run.summary.warnings)
    activation = run.log[[c for c in run.log if c.startswith("activation_")]].to_numpy()
    assert activation.max() > 1.0 or activation.min() < 0.0  # diverged (thesis fig 5.1)
    exact = emulate(ROBOT, _drive(activation="exact"), loop)
    assert exact.summary.warnings == []
    activation = exact.log[[c for c in exact.log if c.startswith("activation_")]].to_numpy()
    assert 0.0 <= activation.min() and activation.max() <= 1.0


def test_frames_sent_too_fast_overflow_the_heads_buffer():
    fast = Timing(head_send_s=0.0, head_tx_buffer=2)
    loop = LoopSettings(period_s=0.008, duration_s=0.2, torque_pause_s=0.0)
    run = emulate(ROBOT, _drive(), loop, timing=fast)
    assert run.emulator.dropped["head transmit buffer full"] > 0
    paused = emulate(
        ROBOT,
        _drive(),
        LoopSettings(period_s=0.008, duration_s=0.2, torque_pause_s=1e-4),
        timing=fast,
    )
    assert not paused.emulator.dropped


def test_the_same_controller_runs_on_the_wall_clock():
    loop = LoopSettings(period_s=0.01, duration_s=0.5)
    run = emulate(ROBOT, _drive(), loop, clock="real")
    assert 40 <= run.summary.cycles <= 51
    assert run.log["answered"].iloc[5:].min() == 8  # the modules answered every cycle
    assert run.trajectory.time[-1] >= 0.45


class _Scripted:
    """A link whose modules measure theta_j(t) = A sin(2 pi f t + j) when a position request
    reaches them and answer 0.2 ms later (+0.1 ms per module), each frame read costing the
    head 50 us; ``late`` = {(cycle, module)} replies come one period later, after the next
    request, ``duplicated`` ones come twice, and with ``reordered`` a cycle's replies come
    last module first."""

    AMPLITUDE, FREQUENCY, PERIOD = 0.5, 1.0, 0.008

    def __init__(self, late=(), duplicated=(), reordered=False):
        self.codec = Codec(CONFIG)
        self.late, self.duplicated, self.reordered = set(late), set(duplicated), reordered
        self.inbox: list[tuple[float, can.Message]] = []
        self.t, self.cycle = 0.0, -1

    def angle(self, j, t):
        return self.AMPLITUDE * math.sin(2 * math.pi * self.FREQUENCY * t + j)

    def now(self):
        return self.t

    def send(self, message):
        frame = self.codec.decode(message)
        if frame.kind == "torque_command" and frame.ack:
            self.inbox.append((self.t, self.codec.torque_ack(frame.module)))
        if frame.kind != "position_request":
            return
        self.cycle += 1
        order = list(enumerate(CONFIG.module_ids))
        for j, ident in reversed(order) if self.reordered else order:
            reply = self.codec.position_reply(ident, self.angle(j, self.t), frame.sequence)
            when = self.t + 2e-4 + 1e-4 * j
            if (self.cycle, ident) in self.late:
                when += self.PERIOD
            copies = 2 if (self.cycle, ident) in self.duplicated else 1
            for _ in range(copies):
                stamped = can.Message(
                    arbitration_id=reply.arbitration_id,
                    data=reply.data,
                    is_extended_id=False,
                    timestamp=when,
                )
                self.inbox.append((when, stamped))
        if not self.reordered:
            self.inbox.sort(key=lambda item: item[0])

    def recv(self, deadline):
        if self.inbox and min(w for w, _ in self.inbox) <= deadline:
            k = min(range(len(self.inbox)), key=lambda i: self.inbox[i][0])
            if self.reordered:  # in the order sent, not of arrival
                k = next(i for i, (w, _) in enumerate(self.inbox) if w <= deadline)
            when, message = self.inbox.pop(k)
            self.t = max(self.t, when) + 5e-5
            return message
        self.t = max(self.t, deadline)
        return None

    def arrival(self, message):
        return message.timestamp

    def sleep_until(self, t):
        self.t = max(self.t, t)

    def computed(self, wall_s):
        self.t += 3e-4


@pytest.mark.parametrize(
    "faults",
    [
        {"late": {(100, 5)}},  # module 5's reply of cycle 100 comes at the start of cycle 101
        {"late": {(c, m) for c in range(20, 200, 7) for m in (2, 5, 8)}},
        {"duplicated": {(c, 3) for c in range(0, 200, 3)}},
        {"late": {(50, 1), (51, 1), (52, 1)}, "reordered": True},
    ],
)
def test_no_velocity_beyond_what_the_angles_and_their_true_times_allow(faults):
    """Issue 22: a reply that came after its cycle's read deadline was read as the next
    cycle's angle and differenced against the fresh one microseconds later (velocity_5 from
    0.42 to 13.42 rad/s). Each reply now answers its own request, and velocities use the
    arrival stamps: no joint moves faster than A 2 pi f = 3.14 rad/s, but for the finite
    difference's error."""
    link = _Scripted(**faults)
    drive = Drive(ROBOT, "passive", MuscleParameters.uniform(8))
    loop = LoopSettings(period_s=_Scripted.PERIOD, duration_s=200 * _Scripted.PERIOD)
    log = CycleLog(8, loop.period_s)
    summary = Controller(link, link.codec, drive, loop, log).run()
    frame = log.frame()
    fastest = 2 * math.pi * _Scripted.FREQUENCY * _Scripted.AMPLITUDE
    velocities = frame[[f"velocity_{j}" for j in range(1, 9)]].to_numpy()
    assert np.abs(velocities).max() <= 1.01 * fastest
    # Each late reply is dropped (a late reply's cycle leaves its module unanswered once).
    assert summary.stale_replies == len(faults.get("late", ()))
    if "late" in faults:
        cycle, module = min(faults["late"])
        assert not frame.loc[cycle, f"answered_{module}"]
