"""The block arena's layout: numpy's C order, and named rows that do not overlap."""

import numpy as np

from salamuscle.engine import lanes

# Every named field of a record with the number of rows it spans.
FIELDS = {
    "W_V": 3, "W_C": 3, "W_PA": 3, "W_U": 3, "W_A": 3, "W_SMALL_U": 1, "W_D": 1,
    "W_COS": 1, "W_SIN": 1, "W_IA": 6, "THETA": 5, "THETAD": 5, "TH_EVAL": 1, "THD_EVAL": 1,
    "TAU": 1, "TAU_PHYS": 1, "ARMATURE": 1, "STIFF": 1, "DAMP": 1, "THETADD": 1,
    "TAU_OUT": 1, "QDD_PRESCRIBED": 1, "ACT": 10, "ACT_EVAL": 2, "STIM": 2, "ACT_USED": 2,
    "LENGTH": 2, "LENGTH_PREV": 2, "VELOCITY": 2, "FORCE": 2, "F_ACTIVE": 2,
    "ENERGY_RATE": 2, "ENERGY": 2, "F_MAX": 1, "L_OPT": 1, "ARM_R": 1, "WAVE_AMP": 1,
    "WAVE_PHASE": 1, "POINT_X": 1, "POINT_Y": 1, "BASE": 15, "VB": 15, "VB_EVAL": 3,
    "BASE_ACC": 3, "STOP_TIME": 1, "THETA_MIN": 1, "THETA_MAX": 1,
    "TAU_CMD": 1, "TAU_NEXT": 1, "T_SWITCH": 1, "TAU_APPLIED": 1, "TAU_STEP": 1,
    "TISSUE_K": 1, "TISSUE_C": 1, "FIBRE": 10, "FIBRE_V": 10, "FIBRE_EV": 2,
    "FIBRE_V_EV": 2, "FIBRE_HAT": 2, "MTU_A": 2, "MTU_B": 2, "MTU_L_EV": 2,
    "TENDON_SLACK": 1, "TAU_SHIFT": 1, "ACT_FAST": 10, "ACT_FAST_EVAL": 2,
    "ACT_FAST_USED": 2, "FAST_FRACTION": 1, "ZIG_V": 1, "ZIG_D": 1, "F_LENGTH": 2,
}  # fmt: skip


def test_offsets_follow_numpy_c_order():
    shape = (20, lanes.ROWS, lanes.BLOCK)
    for record, row, lane in [(0, 0, 0), (1, 5, 3), (19, lanes.ROWS - 1, lanes.BLOCK - 1)]:
        offset = int(lanes.at(record, row)) + lane
        assert offset == np.ravel_multi_index((record, row, lane), shape)
    assert lanes.new_arena(19).size == np.prod(shape)
    assert int(lanes.lane_at(3)) == 3 * lanes.BLOCK


def test_named_rows_tile_a_record_without_overlap():
    taken = np.zeros(lanes.ROWS, dtype=int)
    for name, size in FIELDS.items():
        start = getattr(lanes, name)
        assert 0 <= start and start + size <= lanes.ROWS, name
        taken[start : start + size] += 1
    assert np.all(taken == 1)
