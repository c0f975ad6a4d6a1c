"""What the engine's elementary functions cost per 256 lanes: `salamuscle.base.vecmath`'s
exp, sin/cos, ln and x^0.6 against libm's (`math.exp`, ...), each in the same loop over a
lane array, as the engine's loops call them.

libm's calls keep a loop scalar; vecmath's polynomials vectorise. Each figure is the
fastest of ``--repeats`` runs of ``--loops`` passes (microseconds per pass of 256 lanes).
Run it with one thread for the least noise. The last line is exactly:
exp_us=A sin_cos_us=B log_us=C power_us=D exp_vs_libm=E sin_cos_vs_libm=F log_vs_libm=G

    python benchmarks/vecmath.py [--loops 20000] [--repeats 7]
"""

import argparse
import math
import time

import numpy as np
from numba import njit

from salamuscle.base.vecmath import (
    ERROR_MODEL,
    FASTMATH,
    exp_nonpositive,
    log_positive,
    power_unit,
    sin_cos,
)

LANES = 256


def _loop(function, pair: bool):
    # One compiled pass per function, the same shape for vecmath's and libm's.
    if pair:

        @njit(fastmath=FASTMATH, error_model=ERROR_MODEL)
        def run(x, out, loops):
            for _ in range(loops):
                for i in range(x.size):
                    s, c = function(x[i])
                    out[i] += s + c

    else:

        @njit(fastmath=FASTMATH, error_model=ERROR_MODEL)
        def run(x, out, loops):
            for _ in range(loops):
                for i in range(x.size):
                    out[i] += function(x[i])

    return run


@njit(inline="always")
def _libm_sin_cos(x):
    return math.sin(x), math.cos(x)


@njit(inline="always")
def _libm_exp(x):
    return math.exp(x)


@njit(inline="always")
def _libm_log(x):
    return math.log(x)


@njit(inline="always")
def _libm_power(x):
    return x**0.6


@njit(inline="always")
def _power(x):
    return power_unit(x, 0.6)


def _cost(function, pair: bool, x: np.ndarray, loops: int, repeats: int) -> float:
    run = _loop(function, pair)
    out = np.zeros_like(x)
    run(x, out, 1)
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        run(x, out, loops)
        best = min(best, (time.perf_counter() - start) / loops)
    return best * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--loops", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    nonpositive = -rng.uniform(0.0, 20.0, LANES)
    angles = rng.uniform(-math.pi, math.pi, LANES)
    unit = rng.uniform(0.0, 1.0, LANES)
    rows = (
        ("exp", exp_nonpositive, _libm_exp, False, nonpositive),
        ("sin_cos", sin_cos, _libm_sin_cos, True, angles),
        ("log", log_positive, _libm_log, False, unit),
        ("power", _power, _libm_power, False, unit),
    )
    costs, ratios = {}, {}
    print(f"{'function':10s} {'vecmath us':>11s} {'libm us':>9s} {'libm/vecmath':>13s}")
    for name, ours, libm, pair, x in rows:
        costs[name] = _cost(ours, pair, x, args.loops, args.repeats)
        reference = _cost(libm, pair, x, args.loops, args.repeats)
        ratios[name] = reference / costs[name]
        print(f"{name:10s} {costs[name]:11.3f} {reference:9.3f} {ratios[name]:13.2f}")
    print(
        " ".join(f"{k}_us={v:.3f}" for k, v in costs.items())
        + " "
        + " ".join(f"{k}_vs_libm={ratios[k]:.2f}" for k in ("exp", "sin_cos", "log"))
    )


if __name__ == "__main__":
    main()
