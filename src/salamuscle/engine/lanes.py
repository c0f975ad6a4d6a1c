"""The block arena: the whole state of a block of `BLOCK` particles in one flat array (numba).

The engine simulates `BLOCK` particles ("lanes") at once: they share the robot but not the
state, and the innermost loops run over lanes so that LLVM turns them into SIMD
instructions. Record i of the arena (one per link, and one more for the tail tip) holds
`ROWS` rows of `BLOCK` lanes: element (i, row, b) lies at ``at(i, row) + b``. Joint j and
its two muscles live in record j + 1 (the link behind the joint), the head in record 0.
Per-lane values that are not per link (the step's beta, flags) lie in a second, small
array of rows: element (row, b) at ``lane_at(row) + b``.
The articulated-body solve works in a third array, in single precision (`SOLVE_REAL`):
record i holds `WORK_ROWS` rows of `BLOCK` lanes, element (i, row, b) at
``work_at(i, row) + b`` (docs/engine.md, "The solve in single precision").

Why one flat array whose row length is a constant: LLVM vectorises a loop only when it
can prove that the loop's stores do not overlap its other accesses. numba's arrays carry
their strides as run-time values, so each pair of arrays (or of rows of one array) touched
by a loop needs a run-time overlap check; past a handful LLVM gives up and the loop stays
scalar, and the checks it hoists out of the loop over links fail even where the rows do
not overlap. In one array with constant strides, all accesses of one iteration lie at
distances known at compile time and need no check. Indices are unsigned: numba wraps
negative indices around, and that select hides the affine index from LLVM. Measured on
the 16-lane muscle loop: 2.9 us against 11-12 us with separate arrays.
"""

import numpy as np
from numba import njit

# Lanes per block. LLVM vectorises a loop with fewer than 16 iterations only if it needs no
# run-time check that its arrays do not overlap.
BLOCK = 16
LANES = np.uint64(BLOCK)

# The rotation of link i relative to its parent at the evaluated angle: cos and sin of
# -theta (`joint_rotations`), read by the muscles' geometry, the points and (as copies in
# the solve's precision, `W_COS` and `W_SIN`) the articulated-body solve.
ROT_COS, ROT_SIN = 0, 1
# Joint j (record j + 1): angle and rate in each state slot (+ slot), the evaluated angle
# and rate of the current stage, and the stage's torques and implicit terms.
THETA = 2
THETAD = 7
# State slots (rows `THETA`, `THETAD`, `ACT`, `BASE`, `VB` + slot). START holds y_n and
# PREV y_{n-1}; a stage writes NEW. Extrapolation: the full step lands in NEW, the half
# steps in MID then END. BDF2: MID holds the extrapolated state y*, END the history
# combination (q_hat, v_hat).
START, NEW, MID, END, PREV = range(5)
TH_EVAL, THD_EVAL = 12, 13
TAU_PHYS, STIFF, DAMP, THETADD, TAU_OUT, QDD_PRESCRIBED = range(14, 20)
# Joint j's muscles, left (s = 0) and right (s = 1): activation in each slot (+ 2 slot + s),
# the stage's activation, and the quantities of a force evaluation (+ s).
ACT = 20
ACT_EVAL = 30
STIM, ACT_USED, LENGTH, LENGTH_PREV, VELOCITY, FORCE, F_ACTIVE = range(32, 46, 2)
ENERGY_RATE, ENERGY = 46, 48
# The particle's muscle parameters and prescribed wave (amplitude, phase) of joint j.
F_MAX, L_OPT, ARM_R, WAVE_AMP, WAVE_PHASE = range(50, 55)
# World position of point i: the snout tip (i = 0), the joints, the tail tip (i = n_links).
POINT_X, POINT_Y = 55, 56
# The head (record 0): snout-tip pose (x, y, heading) in each slot (+ 3 slot + r), its
# velocity in its own frame (omega, v_x, v_y) likewise, the stage's evaluated velocity and
# the head's acceleration from the solve.
BASE = 57
VB = 72
VB_EVAL = 87
BASE_ACC = 90
# Joint j over the whole run: the time spent beyond its stop (s) and the smallest and
# largest angle of the steps' states (rad).
STOP_TIME, THETA_MIN, THETA_MAX = 93, 94, 95
# The torque mode (the stepping entry), joint j: the motor's commanded torque, the command
# that replaces it from time T_SWITCH (s from the call's start), the torque the motor
# applies (its first-order lag's state) and the step's mean applied torque (N*m).
TAU_CMD, TAU_NEXT, T_SWITCH, TAU_APPLIED, TAU_STEP = range(96, 101)
# The particle's parallel tissue of joint j: a linear spring (N*m/rad) and damper
# (N*m*s/rad) beside the muscles (thesis fig. 6.2).
TISSUE_K, TISSUE_C = 101, 102
# Joint j's muscle-tendon units (`salamuscle.model.tendon`), left (s = 0) and right (s = 1): the
# fibre's length and shortening velocity in each slot (+ 2 slot + s), the stage's evaluated
# ones and the fibre length its update starts from (+ s), the fibre's update coefficients
# and the unit's length at evaluation (+ s), the tendon's slack length (0: rigid), and
# the torque the units' relaxation over the step adds (N*m).
FIBRE = 103
FIBRE_V = 113
FIBRE_EV, FIBRE_V_EV, FIBRE_HAT, MTU_A, MTU_B, MTU_L_EV = range(123, 135, 2)
TENDON_SLACK, TAU_SHIFT = 135, 136
# Joint j's fast fibres (`salamuscle.model.fibres`), left and right: their activation in each slot
# (+ 2 slot + s), the stage's, and the one a force evaluation used (+ s), and the share of
# F_max they hold; `ACT`, `ACT_EVAL` and `ACT_USED` are then the slow fibres'.
ACT_FAST = 137
ACT_FAST_EVAL, ACT_FAST_USED = 147, 149
FAST_FRACTION = 151
# Joint j's watch for a step-rate oscillation: its rate at the last step's end and the
# change over that step (rad/s).
ZIG_V, ZIG_D = 152, 153
# Joint j's muscles' force-length factor f_l at the last force evaluation, left and right
# (+ s), for the energy model (written without tendons; with them it is the fibre's own).
F_LENGTH = 154
ROWS = 156
ROWS_U = np.uint64(ROWS)

# Rows of the lane array: beta of the current stage and of the lane's next step (s), the
# weight of the BDF2 history (1, or 0 for a restart), the EMG time lag (s), the head's
# heading cos and sin while composing points, and 1.0/0.0 flags.
L_BETA, L_LANE_BETA, L_WEIGHT, L_LAG, L_HEAD_COS, L_HEAD_SIN = range(6)
L_SMOOTH, L_WAS_SMOOTH, L_COMBINE, L_FINITE = range(6, 10)
# Whether a joint rate zigzagged in this step, and the current and the longest run of
# consecutive steps in which one did.
L_ZIGGED, L_ZIG_RUN, L_ZIG_LONGEST = 10, 11, 12
L_BASE_VX, L_BASE_VY = 13, 14  # a record's head velocity in the world frame (m/s)
LANE_ROWS = 15

# The articulated-body solve's work (`salamuscle.engine.dynamics`), link i: spatial velocity
# v, the velocity-product acceleration c = v x (S qd) (its components 1 and 2: the first
# is zero), articulated bias force pA, U = IA S and the acceleration a (3 rows each),
# u = tau - S^T pA, D = S^T U (+ armature), the rotation's cos and sin (`ROT_COS` and
# `ROT_SIN` rounded by the velocity pass, for the other two), the symmetric articulated
# inertia IA (6 rows: 00, 01, 02, 11, 12, 22), and the joint's torque and armature from
# the step's linearisation.
W_V, W_C, W_PA, W_U, W_A = 0, 3, 5, 8, 11
W_SMALL_U, W_D, W_COS, W_SIN = 14, 15, 16, 17
W_IA = 18
W_TAU, W_ARMATURE = 24, 25
WORK_ROWS = 26
WORK_ROWS_U = np.uint64(WORK_ROWS)
# The engine's solve in float32: twice the lanes per instruction, and its accelerations
# within about 1e-5 of the largest of the float64 solve's (`tests/test_solve_precision.py`).
SOLVE_REAL = np.float32


@njit(inline="always")
def at(record, row):
    """Offset of lane 0 of ``row`` in ``record`` of the arena."""
    return (np.uint64(record) * ROWS_U + np.uint64(row)) * LANES


@njit(inline="always")
def work_at(record, row):
    """Offset of lane 0 of ``row`` in ``record`` of the solve's work array."""
    return (np.uint64(record) * WORK_ROWS_U + np.uint64(row)) * LANES


@njit(inline="always")
def lane_at(row):
    """Offset of lane 0 of ``row`` in the lane array."""
    return np.uint64(row) * LANES


# Bytes a block's arrays are aligned to: a 512-bit vector of lanes that straddles two cache
# lines costs two accesses, and numba aligns arrays to 32 bytes (docs/engine.md, "The solve
# in single precision"; one block-step 2.74 against 2.46 us).
ALIGNMENT = np.uint64(64)


@njit(cache=True)
def aligned_zeros(size, dtype):
    """``size`` zeros of ``dtype`` whose first lies at a multiple of `ALIGNMENT` bytes."""
    buffer = np.zeros(size + int(ALIGNMENT), dtype=dtype)  # a line to spare for any type
    item = np.uint64(buffer.itemsize)
    skip = int((ALIGNMENT - np.uint64(buffer.ctypes.data) % ALIGNMENT) % ALIGNMENT // item)
    return buffer[skip : skip + size]


@njit(cache=True)
def new_arena(n_links):
    """A zeroed arena for a chain of ``n_links`` links."""
    return aligned_zeros((n_links + 1) * ROWS * BLOCK, np.float64)


@njit(cache=True)
def new_lanes():
    """A zeroed lane array."""
    return aligned_zeros(LANE_ROWS * BLOCK, np.float64)


@njit(cache=True)
def new_work(n_links):
    """A zeroed work array of the engine's solve (`SOLVE_REAL`) for ``n_links`` links."""
    return aligned_zeros(n_links * WORK_ROWS * BLOCK, SOLVE_REAL)
