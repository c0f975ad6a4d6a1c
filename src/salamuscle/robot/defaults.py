"""The robot's defaults, written once: the controller, its safety functions, the emulated
robot and the command line read them here. A light module (no numerical imports), so the
command line can show them without loading the engine."""

# The thesis' robot test (5.4): the robot-test muscles at 0.5 Hz, with a constant lag of
# about 54 degrees from joint to joint.
FREQUENCY = 0.5  # Hz
LAG_PER_JOINT_DEG = 54.0
PERIOD_S = 0.008  # the broadcast loop needs about 5.5 ms (docs/robot.md)
TORQUE_LIMIT_NM = 1.5
ANGLE_GUARD_RAD = 1.3
VELOCITY_FILTER_S = 0.0  # a filter delays the velocity the muscles' damping acts on
# kg*m^2: the emulated modules' motors, rotor inertia seen through the gearbox. The thesis
# gives none; a small coreless motor (about 5e-8 kg*m^2) behind a 1:300 gearbox gives a few
# 1e-3. Without it the plant's joints are so light that no period the thesis used is stable
# (docs/robot.md, "The emulated robot").
MOTOR_ARMATURE = 5e-3
# How often a module running a CPG sends its oscillators (s): 8 modules' 135-bit frames
# every 5 ms take a fifth of a 1 Mbit/s bus (docs/robot.md, "The CPG in the modules").
STATE_PERIOD_S = 5e-3
