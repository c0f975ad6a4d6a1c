"""The virtual muscles on the modular robot (thesis chapter 5): the CAN protocol between
the head and its joint modules (`protocol`: a DBC file's frame layout; `codec`: values to
frames and back, cantools), the bus configuration (`config`), the head's loop
(`controller`, with `drive`: the muscles' torques, `safety`, `link`: bus and clock,
`cyclelog` and its `figures`), the robot emulated behind the same bus (`emulator`: modules
with the firmware's timing, the engine's body in water behind them) and runs put together
(`session`). The chapter's studies are `salamuscle.studies.robot`. docs/robot.md explains
each; the names a user needs are exported here."""

from salamuscle.base.lazy import lazy_exports

_EXPORTS = {
    "salamuscle.robot.config": ("RobotConfig", "load_robot_config"),
    "salamuscle.robot.codec": ("Codec", "Frame"),
    "salamuscle.robot.controller": ("Controller", "LoopSettings", "RunSummary"),
    "salamuscle.robot.drive": ("Drive",),
    "salamuscle.robot.safety": ("SafetySettings",),
    "salamuscle.robot.emulator": ("EmulatedRobot", "Faults", "Timing"),
    "salamuscle.robot.link": ("RealTimeLink", "SimulatedLink"),
    "salamuscle.robot.cyclelog": ("CycleLog", "read_log"),
    "salamuscle.robot.session": (
        "EmulatedRun",
        "emulate",
        "open_bus",
        "robot_test_stimulation",
        "run_robot",
    ),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS, globals())
