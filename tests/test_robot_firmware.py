"""The muscles computed in the modules (salamuscle.robot.firmware): a module computes what the
head would for its joint, falls to zero torque when the broadcasts stop, obeys the head's
torque commands; the broadcast frame; the modules architecture on the emulated robot."""

from pathlib import Path

import numpy as np
import pytest

from salamuscle import analysis
from salamuscle.base.errors import InputError
from salamuscle.io.parameter_file import fitted_emg_wave_speed, load_parameters
from salamuscle.model.emg import ReconstructedEMG
from salamuscle.model.morphology import salamander
from salamuscle.model.target import thesis_target
from salamuscle.robot import defaults
from salamuscle.robot.codec import Codec
from salamuscle.robot.config import RobotConfig
from salamuscle.robot.controller import LoopSettings, check_setup
from salamuscle.robot.drive import Drive, joint_inertia
from salamuscle.robot.emulator import Faults
from salamuscle.robot.firmware import ModuleFirmware
from salamuscle.robot.protocol import DBC_FILE
from salamuscle.robot.session import emulate
from salamuscle.simulate import simulate

ROBOT = salamander()


def fitted_drive() -> Drive:
    params, _ = load_parameters("fitted", ROBOT)
    emg = ReconstructedEMG.for_robot(ROBOT, fitted_emg_wave_speed("fitted"), frequency=1.0)
    inertia = joint_inertia(ROBOT, defaults.MOTOR_ARMATURE)
    return Drive(ROBOT, "muscle", params, emg, inertia=inertia)


def test_a_module_computes_what_the_head_computes_for_its_joint():
    # One source of truth: the head's drive and a module's firmware, fed the same angles
    # at the same period, give the same stimulation, activations and torque.
    head, period = fitted_drive(), 1e-3
    joints = range(ROBOT.n_joints)
    modules = [ModuleFirmware(head, j, torque_limit_nm=1e3, silence_s=10.0) for j in joints]
    for m in modules:
        m.on_broadcast(0.0, 0.0)
    times = np.arange(1, 1500) * period
    phases = 2 * np.pi * times[:, None] - np.linspace(0.0, 3.0, ROBOT.n_joints)
    angles = 0.2 * np.sin(phases)
    previous = angles[0]
    head.step(times[0], period, angles[0], np.zeros(ROBOT.n_joints))
    for j, m in enumerate(modules):
        m.tick(times[0], angles[0, j])  # its first reading: no velocity yet
    for k, t in enumerate(times[1:], start=1):
        if k == 700:  # a later broadcast, on time: nothing changes
            for m in modules:
                m.on_broadcast(t, t * head.stimulation.frequency)
        velocity = (angles[k] - previous) / period
        previous = angles[k]
        expected = head.step(t, period, angles[k], velocity)
        for j, m in enumerate(modules):
            out = m.tick(t, angles[k, j])
            assert out.state == "muscles"
            np.testing.assert_allclose(out.stimulation, expected.stimulation[j], atol=1e-12)
            np.testing.assert_allclose(out.activation, expected.activation[j], atol=1e-12)
            assert out.torque == pytest.approx(expected.torque[j], rel=1e-9, abs=1e-12)


def test_a_module_falls_to_zero_torque_when_the_broadcasts_stop():
    module = ModuleFirmware(fitted_drive(), 3, torque_limit_nm=0.05, silence_s=0.1)
    assert module.tick(0.0, 0.0).state == "idle" and module.tick(0.001, 0.0).torque == 0.0
    module.on_broadcast(0.002, 0.0)
    torques = [module.tick(0.002 + k * 1e-3, 0.3).torque for k in range(1, 99)]
    assert max(abs(t) for t in torques) <= 0.05  # clamped in the module
    assert any(abs(t) > 1e-3 for t in torques)
    silent = module.tick(0.2025, 0.3)
    assert silent.state == "silent" and silent.torque == 0.0
    module.on_broadcast(0.21, 0.21)
    module.on_torque_command(0.0)  # the head's stop: held until the next broadcast
    held = module.tick(0.211, 0.3)
    assert held.state == "head" and held.torque == 0.0
    module.on_broadcast(0.22, 0.22)
    assert module.tick(0.221, 0.3).state == "muscles"


def test_the_modules_architecture_refuses_what_it_cannot_compute():
    drive = Drive(ROBOT, "passive")
    with pytest.raises(InputError, match="reconstructed EMG"):
        ModuleFirmware(drive, 0)


def test_the_broadcast_phase_crosses_the_bus(tmp_path):
    codec = Codec(RobotConfig.default())
    for phase in (0.0, 0.25, 0.7, 1.3, -0.1):
        frame = codec.decode(codec.stimulation_broadcast(phase, 9))
        assert frame.kind == "stimulation_broadcast" and frame.sequence == 9
        assert frame.module == codec.broadcast
        assert frame.value == pytest.approx(phase % 1.0, abs=1 / 65536)
    # A lab's DBC without the frame still serves the head architecture, not the modules'.
    builtin = Path(__file__).parents[1] / "src/salamuscle/robot/data" / DBC_FILE
    text = builtin.read_text()
    start = text.index("BO_ 48 StimulationBroadcast")
    end = text.index("\n\n", start)
    lines = [line for line in text.splitlines() if not line.startswith("CM_ SG_ 48")]
    lines = [line for line in lines if not line.startswith("CM_ BO_ 48")]
    trimmed = "\n".join(lines).replace(text[start:end], "")
    dbc = tmp_path / "old.dbc"
    dbc.write_text(trimmed)
    config = RobotConfig.default().with_protocol(dbc=dbc)
    check_setup(config, ROBOT.n_joints, LoopSettings())
    with pytest.raises(InputError, match="StimulationBroadcast"):
        check_setup(config, ROBOT.n_joints, LoopSettings(architecture="modules"))
    with pytest.raises(InputError, match="StimulationBroadcast"):
        Codec(config).stimulation_broadcast(0.5)


def test_the_fitted_set_swims_on_the_modules_as_in_simulation():
    # The fitted set on the emulated robot (default latencies, 8 ms broadcasts, 1 kHz
    # modules) against the engine with the modules' armature: the modules' loop is fast
    # enough that the body swims as simulated (issue 23 asked for 1.25x of its error).
    drive = fitted_drive()
    duration, transient = 6.0, 3.0
    loop = LoopSettings(duration_s=duration, architecture="modules")
    run = emulate(ROBOT, drive, loop)
    target = thesis_target()
    emulated = analysis.trajectory_error(run.trajectory, target, transient, 1.0)[0]
    engine = simulate(
        ROBOT,
        drive.params,
        drive.stimulation,
        duration,
        motor_armature=defaults.MOTOR_ARMATURE,
        record_muscles=False,
    )
    simulated = analysis.trajectory_error(engine, target, transient, 1.0)[0]
    assert emulated < 1.25 * simulated
    # The head computed no torque: the modules did, and they end at zero.
    assert np.isnan(run.log["torque_1"]).all()
    for ticks in run.emulator.module_log.values():
        states = {out.state for _, out in ticks}
        assert "muscles" in states
        assert ticks[-1][1].torque == 0.0 and ticks[-1][1].state in ("head", "silent")
    assert run.summary.unconfirmed_zeros == ()


def test_a_dead_module_leaves_the_others_swimming():
    # A module's loop holds its I2C: the head's requests wait in its buffer and are served
    # after the tick's torque reaches the motor, so the living modules keep answering.
    loop = LoopSettings(duration_s=4.0, architecture="modules")
    run = emulate(ROBOT, fitted_drive(), loop, faults=Faults(dead_modules={4: 2.0}))
    assert run.summary.stop_reason is None
    late = run.log[run.log["t_start_s"] > 2.1]
    assert late["silent_4"].all()
    assert not late[[f"silent_{j}" for j in (1, 2, 3, 5, 6, 7, 8)]].to_numpy().any()
    assert sum(run.emulator.dropped.values()) == 0


def test_the_set_fitted_for_the_robot_swims_on_the_modules_as_fitted():
    # `fitted-robot` was fitted with the modules' armature in the engine: on the emulated
    # modules (default latencies, 1 kHz) it swims close to the error the engine gives it
    # with that armature, and that error beats the plain fit's there.
    duration, transient = 6.0, 3.0
    target = thesis_target()

    def engine_error(name: str) -> float:
        params, _ = load_parameters(name, ROBOT)
        emg = ReconstructedEMG.for_robot(ROBOT, fitted_emg_wave_speed(name), frequency=1.0)
        traj = simulate(
            ROBOT, params, emg, duration, motor_armature=defaults.MOTOR_ARMATURE,
            record_muscles=False,
        )  # fmt: skip
        return analysis.trajectory_error(traj, target, transient, 1.0)[0]

    simulated = engine_error("fitted-robot")
    assert simulated < engine_error("fitted")
    params, _ = load_parameters("fitted-robot", ROBOT)
    emg = ReconstructedEMG.for_robot(ROBOT, fitted_emg_wave_speed("fitted-robot"), frequency=1.0)
    drive = Drive(ROBOT, "muscle", params, emg, inertia=joint_inertia(ROBOT))
    run = emulate(ROBOT, drive, LoopSettings(duration_s=duration, architecture="modules"))
    emulated = analysis.trajectory_error(run.trajectory, target, transient, 1.0)[0]
    assert emulated < 1.15 * simulated
