"""Where a step of the default engine goes: the cost of each part of one BDF2 step on one
block of 16 lanes (microseconds), from a state swum for 3 s.

The engine's parts are compiled functions of their own (`salamuscle.engine.batch`,
`.forces`, `.dynamics`); here each is called alone, many times, on a copy of the block's
arena, and the fastest of five runs counts. The parts' sum is the step's cost without
records; ``record`` and ``points`` are paid once per record (every 5 steps at the
defaults), ``energy`` at every step when an energy model is on. A profiler cannot tell
them apart: numba's cached code carries no symbols, and `NUMBA_ENABLE_PROFILING` builds
code slower than the cached one.

    python benchmarks/engine_parts.py [--repeats 2000]

Run it with one thread (NUMBA_NUM_THREADS=1) for the least noise. The last line is
exactly: step_us=S record_us=R energy_us=E
"""

import argparse
import importlib
import time
from unittest import mock

import numpy as np
from numba import njit

from salamuscle import engine
from salamuscle.engine import batch, dynamics, forces
from salamuscle.engine.lanes import (
    ACT,
    ACT_EVAL,
    BLOCK,
    L_BETA,
    L_LANE_BETA,
    LANES,
    ROWS,
    START,
    THETA,
    aligned_zeros,
    lane_at,
    new_arena,
    new_lanes,
    new_work,
)
from salamuscle.model import morphology
from salamuscle.model.energy import UMBERGER_2010
from salamuscle.model.parameters import MuscleParameters

PARTS = (
    "bdf2_predict",
    "evaluated_state",
    "stimulate",
    "activate",
    "joint_rotations",
    "joint_torques",
    "linearise",
    "accelerations",
    "update",
    "end_step",
    "watch",
)
RECORD_PARTS = ("record", "points")
STEP = 99  # the part index that runs the whole step
ALL = (*PARTS, *RECORD_PARTS, "energy")


def engine_arguments(robot, n_sets: int) -> tuple:
    """The arguments `simulate` gives the compiled rollout for ``robot`` at its defaults
    (no muscle records, no energy model), caught on their way in."""
    simulate_module = importlib.import_module("salamuscle.simulate")
    caught = []
    real = engine.specialised_rollout

    def catching(tendons, types, cpg=False):
        rollout = real(tendons, types, cpg)

        def run(*args):
            caught.append(args)
            return rollout(*args)

        return run

    params = MuscleParameters.uniform(robot.n_joints, n_sets=n_sets)
    with mock.patch.object(simulate_module.engine, "specialised_rollout", catching):
        simulate_module.simulate(
            robot, params, duration=0.05, record_muscles=False, energy_model=None
        )
    return caught[0]


@njit(cache=True)
def _block(links, joints, muscles, time_lag, wave_in, torque_in, q0, v0, a0, w):
    arena = new_arena(links.shape[0])
    work = new_work(links.shape[0])
    lane = new_lanes()
    n = muscles.shape[0]
    batch._load_block(
        arena, lane, 0, n, joints, muscles, time_lag, wave_in, torque_in, q0, v0, a0, w
    )
    return arena, work, lane


@njit(cache=True)
def aligned_copy(x):
    """A copy of ``x`` aligned as the engine aligns a block's arrays (`lanes.ALIGNMENT`):
    numpy's copies are not, and a misaligned block runs about a tenth slower."""
    out = aligned_zeros(x.size, x.dtype)
    out[:] = x
    return out


@njit(cache=True)
def _run(
    arena, work, lane, links, joints, gains, stimulation, dt, w, v_rel, na, outputs, k, part, n
):
    """``n`` times part ``part`` (an index of `ALL`, or `STEP` for the whole step) from
    step ``k``; returns the step reached."""
    nj = joints.shape[0]
    prescribed = np.zeros(nj, dtype=np.bool_)
    ok = np.ones(BLOCK, dtype=np.bool_)
    failed_at = np.zeros(BLOCK, dtype=np.int64)
    stage = batch.STAGES_BDF2[0]
    ev, hat = int(stage[batch.S_EVAL]), int(stage[batch.S_HAT])
    dst, src_act = int(stage[batch.S_DST]), int(stage[batch.S_ACT])
    whole = part == STEP
    for repeat in range(n):
        t = (k + 1.0) * dt
        if whole or part == 0:
            batch._bdf2_predict(arena, lane, nj, na, dt, False)
        if whole or part == 1:
            for b in range(LANES):
                lane[lane_at(L_BETA) + b] = lane[lane_at(L_LANE_BETA) + b]
            batch._evaluated_state(arena, nj, na, ev, False, 0.0, t)
            batch._copy_rows(arena, 1, na + 1, ACT + 2 * src_act, ACT_EVAL, 2)
        if whole or part == 2:
            forces.stimulate(arena, lane, na, stimulation, t - 0.5 * dt)
        if whole or part == 3:
            forces.activate(arena, na, False, dt, False)
            batch._copy_rows(arena, 1, na + 1, ACT_EVAL, ACT + 2 * dst, 2)
        if whole or part == 4:
            dynamics.joint_rotations(arena, nj)
        if whole or part == 5:
            forces.joint_torques(
                0, joints, gains, na, arena, lane, w, v_rel, 0.0, t, False, False, False, False
            )
        if whole or part == 6:
            batch._linearise(arena, work, lane, joints, nj, hat)
        if whole or part == 7:
            dynamics.accelerations(links, prescribed, arena, work)
        if whole or part == 8:
            batch._update(arena, lane, nj, hat, dst, 1.0, prescribed, 0.0, t)
        if whole or part == 9:
            batch._end_step(arena, lane, nj, na, 2, 1, ok, failed_at, 0, False, False)
        if whole or part == 10:
            batch._watch(arena, lane, joints, nj, dt)
        if part == 11:
            batch._record(
                0, BLOCK, repeat % outputs[0].shape[1], links, arena, lane, outputs, False
            )
        if part == 12:
            batch._points(links, arena, lane)
        if part == 13:
            forces.energy_rates(UMBERGER_2010, na, arena, w, v_rel, 0.5, True, dt, False, False)
        if whole:
            k += 1
    return k


def swum_block(robot, n_rec: int = 1001) -> tuple:
    """(arena, work, lane, fixed, k): one block of ``robot`` at its defaults swum for 3 s (step k),
    with `_run`'s fixed arguments; its records hold ``n_rec`` records (a 10 s swim's)."""
    caught = engine_arguments(robot, BLOCK)
    links, joints, muscles, time_lag, wave_in, torque_in = caught[:6]
    onsets, duty, table, gains, q0, v0, a0, iset, fset = caught[6:15]
    stimulation = (
        iset[batch.I_STIM],
        onsets,
        duty,
        fset[batch.F_FREQUENCY],
        fset[batch.F_AMPLITUDE],
        table,
        fset[batch.F_TABLE_T0],
        fset[batch.F_TABLE_DT],
    )
    dt, w, v_rel = fset[batch.F_DT], fset[batch.F_W], fset[batch.F_V_REL]
    na, nj = muscles.shape[1], joints.shape[0]

    def zeros(*shape):
        return np.zeros(shape) + 0.0  # touched: no page faults inside the timing

    kinematics = [zeros(BLOCK, n_rec, 3), zeros(BLOCK, n_rec, 3)]
    kinematics += [zeros(BLOCK, n_rec, nj), zeros(BLOCK, n_rec, nj)]
    kinematics += [zeros(BLOCK, n_rec, links.shape[0] + 1, 2)]
    muscles_none = [zeros(BLOCK, 0, na, 2) for _ in range(5)]
    outputs = (*kinematics, *muscles_none, zeros(BLOCK, n_rec, nj), zeros(BLOCK, 0, na, 2))
    arena, work, lane = _block(links, joints, muscles, time_lag, wave_in, torque_in, q0, v0, a0, w)
    fixed = (links, joints, gains, stimulation, dt, w, v_rel, na, outputs)
    k = _run(arena, work, lane, *fixed, 0, STEP, round(3.0 / dt))
    angles = arena.reshape(-1, ROWS, BLOCK)[1 : nj + 1, THETA + START]
    if not (np.isfinite(angles).all() and np.abs(angles).max() < np.pi / 2):
        raise SystemExit("the block's joints are not swimming after 3 s: no figures")
    return arena, work, lane, fixed, k


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=2000)
    args = parser.parse_args()
    arena, work, lane, fixed, k = swum_block(morphology.preset("salamander"))
    cost = {}
    for part, name in [(STEP, "step"), *enumerate(ALL)]:
        _run(aligned_copy(arena), aligned_copy(work), aligned_copy(lane), *fixed, k, part, 10)
        best = np.inf
        for _ in range(5):
            copies = aligned_copy(arena), aligned_copy(work), aligned_copy(lane)
            start = time.perf_counter()
            _run(*copies, *fixed, k, part, args.repeats)
            best = min(best, time.perf_counter() - start)
        cost[name] = best / args.repeats * 1e6
        print(f"{name:16s} {cost[name]:6.2f} us")
    print(f"parts' sum       {sum(cost[p] for p in PARTS):6.2f} us")
    print(
        f"step_us={cost['step']:.2f} record_us={cost['record'] + cost['points']:.2f} "
        f"energy_us={cost['energy']:.2f}"
    )


if __name__ == "__main__":
    main()
