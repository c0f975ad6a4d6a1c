"""How numba and LLVM compile the engine's lane loops: set once, when `salamuscle` is imported.

Two settings, each measured alternately with and without on this project's machine (Emerald
Rapids, one block-step of the tailed salamander, one thread):

- LLVM hoists a loop's run-time overlap checks out of the loop around it. Over the loop
  across links the hoisted ranges of two rows overlap even where one iteration's rows do
  not, so the check fails and the scalar copy of the loop runs: the engine's loops whose
  rows are chosen at run time (the state slots) stayed scalar. Without hoisting: 21 us
  against 27 us. This is a process-wide LLVM option; it only moves where checks are made.
- LLVM's tuning for recent Intel CPUs prefers 256-bit vectors even where 512-bit ones exist
  (older chips lowered their clock for 512-bit work). The lane loops are arithmetic-bound:
  with 512-bit vectors, 18-20 us against 21-27 us. numba fixes its target features once
  per process, when it first decorates a function, so this has no effect where numba was
  used before `salamuscle` was imported, and it changes nothing where the user set
  ``NUMBA_CPU_FEATURES`` or where the CPU has no AVX-512.

Neither changes the engine's results: it uses neither fused multiply-adds nor reassociation
(`salamuscle.base.vecmath.FASTMATH`), so vector and scalar code round alike.
"""

import llvmlite.binding as llvm
from numba.core import config

# The hoisting of run-time checks, and its option, came with LLVM 17 (2023). Older LLVMs do
# not hoist, and an option they do not know could stop the process in the llvmlite of the
# time (its parser exited on errors), so it is set only from 17 on.
HOISTING_LLVM = (17,)


def configure() -> None:
    """Apply both settings (see the module docstring)."""
    if llvm.llvm_version_info >= HOISTING_LLVM:
        llvm.set_option("", "--hoist-runtime-checks=false")
    if config.CPU_FEATURES is not None:
        return
    features = llvm.get_host_cpu_features()
    if features.get("avx512f", False):
        config.CPU_FEATURES = features.flatten() + ",-prefer-256-bit"
