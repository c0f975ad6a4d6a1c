"""What single precision pays in the articulated-body solve: the engine's solve
(`salamuscle.engine.dynamics.accelerations`, its work in float32) against the same solve in
float64 (`accelerations_double`), on one block of 16 lanes in the state of a 3 s swim (the
tailed salamander, robot-test muscles, as `engine_parts.py` sets it up).

Two figures, microseconds per block solve (fastest of ``--repeats`` runs of ``--loops``
solves, the two alternately; one thread for the least noise): ``f32``, the engine's, and
``f64``; and the float32 solve's error against the float64 one: the largest joint
acceleration's and the head's (omega', v_x', v_y') relative to the largest of each. The
last line is exactly:
f64_us=A f32_us=B speedup=A/B joint_error=D head_error=E

    python benchmarks/single_precision.py [--loops 20000] [--repeats 7]
"""

import argparse
import math
import time

import engine_parts
import numpy as np
from numba import njit

from salamuscle.engine import dynamics
from salamuscle.engine.lanes import BASE_ACC, BLOCK, ROWS, THETADD
from salamuscle.model import morphology


@njit(cache=True)
def _solves(solve, links, prescribed, arena, work, n):
    for _ in range(n):
        solve(links, prescribed, arena, work)


def _swum_block():
    """(links, arena, work, work64) of one block after 3 s of the default swim, its forces
    evaluated and linearised for the next step: the solve's inputs, in the engine's work
    array and in a float64 one (the linearisation made into it)."""
    arena, work, lane, fixed, k = engine_parts.swum_block(morphology.preset("salamander"), n_rec=2)
    for part in range(7):  # the next step's parts before the solve
        engine_parts._run(arena, work, lane, *fixed, k, part, 1)
    work64 = np.zeros(work.shape)
    engine_parts._run(arena, work64, lane, *fixed, k, 6, 1)  # _linearise
    return fixed[0], arena, work, work64


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loops", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    links, arena, work, work64 = _swum_block()
    prescribed = np.zeros(links.shape[0] - 1, dtype=np.bool_)
    solves = {
        "f32": (dynamics.accelerations, work),
        "f64": (dynamics.accelerations_double, work64),
    }
    result = {}
    for name, (solve, inputs) in solves.items():
        out = arena.copy()
        _solves(solve, links, prescribed, out, inputs.copy(), 1)
        result[name] = out.reshape(-1, ROWS, BLOCK)
    joints = slice(1, links.shape[0])
    single, exact = result["f32"][joints, THETADD], result["f64"][joints, THETADD]
    joint_error = np.abs(single - exact).max() / np.abs(exact).max()
    head = slice(BASE_ACC, BASE_ACC + 3)
    single, exact = result["f32"][0, head], result["f64"][0, head]
    head_error = np.abs(single - exact).max() / np.abs(exact).max()
    best = dict.fromkeys(solves, math.inf)
    for _ in range(args.repeats):
        for name, (solve, inputs) in solves.items():  # alternately: a slow phase hits both
            # Aligned as the engine aligns a block's arrays: numpy's copies are not.
            out, scratch = engine_parts.aligned_copy(arena), engine_parts.aligned_copy(inputs)
            start = time.perf_counter()
            _solves(solve, links, prescribed, out, scratch, args.loops)
            best[name] = min(best[name], (time.perf_counter() - start) / args.loops * 1e6)
    for name, cost in best.items():
        print(f"{name} {cost:6.3f} us per block solve")
    print(
        f"float32 solve against float64: joint accelerations {joint_error:.1e}, "
        f"head {head_error:.1e}"
    )
    print(
        f"f64_us={best['f64']:.3f} f32_us={best['f32']:.3f} "
        f"speedup={best['f64'] / best['f32']:.2f} "
        f"joint_error={joint_error:.2e} head_error={head_error:.2e}"
    )


if __name__ == "__main__":
    main()
