"""The block arena's and the solve's work array's layouts: numpy's C order, and named rows
that do not overlap."""

import numpy as np
import pytest

from salamuscle.engine import lanes

# Every named field of a record with the number of rows it spans.
FIELDS = {
    "ROT_COS": 1, "ROT_SIN": 1, "THETA": 5, "THETAD": 5, "TH_EVAL": 1, "THD_EVAL": 1,
    "TAU_PHYS": 1, "STIFF": 1, "DAMP": 1, "THETADD": 1,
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
# The solve's work rows (`work_at`).
WORK_FIELDS = {
    "W_V": 3, "W_C": 2, "W_PA": 3, "W_U": 3, "W_A": 3, "W_SMALL_U": 1, "W_D": 1,
    "W_COS": 1, "W_SIN": 1, "W_IA": 6, "W_TAU": 1, "W_ARMATURE": 1,
}  # fmt: skip


def test_offsets_follow_numpy_c_order():
    shape = (20, lanes.ROWS, lanes.BLOCK)
    for record, row, lane in [(0, 0, 0), (1, 5, 3), (19, lanes.ROWS - 1, lanes.BLOCK - 1)]:
        offset = int(lanes.at(record, row)) + lane
        assert offset == np.ravel_multi_index((record, row, lane), shape)
    assert lanes.new_arena(19).size == np.prod(shape)
    assert int(lanes.lane_at(3)) == 3 * lanes.BLOCK
    work_shape = (19, lanes.WORK_ROWS, lanes.BLOCK)
    for record, row, lane in [(0, 0, 0), (1, 5, 3), (18, lanes.WORK_ROWS - 1, lanes.BLOCK - 1)]:
        offset = int(lanes.work_at(record, row)) + lane
        assert offset == np.ravel_multi_index((record, row, lane), work_shape)
    work = lanes.new_work(19)
    assert work.size == np.prod(work_shape) and work.dtype == lanes.SOLVE_REAL


def test_a_block_s_arrays_start_on_a_cache_line():
    for _ in range(20):  # numba's allocator aligns to 32 bytes: either half of a line
        arrays = lanes.new_arena(19), lanes.new_work(19), lanes.new_lanes()
        assert [a.ctypes.data % 64 for a in arrays] == [0, 0, 0]
        assert [a.flags.c_contiguous for a in arrays] == [True, True, True]
        assert np.all(arrays[0] == 0.0) and np.all(arrays[1] == 0.0)


@pytest.mark.parametrize("fields, rows", [(FIELDS, "ROWS"), (WORK_FIELDS, "WORK_ROWS")])
def test_named_rows_tile_a_record_without_overlap(fields, rows):
    taken = np.zeros(getattr(lanes, rows), dtype=int)
    for name, size in fields.items():
        start = getattr(lanes, name)
        assert 0 <= start and start + size <= taken.size, name
        taken[start : start + size] += 1
    assert np.all(taken == 1)
