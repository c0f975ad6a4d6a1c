"""The SIMD width numba compiles the engine for: full AVX-512 vectors where the CPU has them.

LLVM's tuning for recent Intel CPUs prefers 256-bit vectors even where 512-bit ones exist
(older chips lowered their clock for 512-bit work). The engine's lane loops are
arithmetic-bound, and with 512-bit vectors one block-step of the tailed salamander took
18-20 us against 21-27 us, measured alternately on this project's machine (Emerald Rapids).
numba chooses the target features once per process, when it first compiles or decorates a
function, so this runs when `salamuscle` is imported: it has no effect where numba already
made its choice (a function decorated before), and it changes nothing where the user set
``NUMBA_CPU_FEATURES`` or where the CPU has no AVX-512. Vector width does not change the
engine's results: it uses neither fused multiply-adds nor reassociation
(`salamuscle.vecmath.FASTMATH`).
"""

import llvmlite.binding as llvm
from numba.core import config


def prefer_full_vector_width() -> None:
    """Ask numba for 512-bit vectors on AVX-512 CPUs, unless the user chose the features."""
    if config.CPU_FEATURES is not None:
        return
    features = llvm.get_host_cpu_features()
    if features.get("avx512f", False):
        config.CPU_FEATURES = features.flatten() + ",-prefer-256-bit"
