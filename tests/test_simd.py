"""Importing salamuscle sets numba up for 512-bit vectors on AVX-512, and only there."""

import os
import subprocess
import sys

import llvmlite.binding as llvm

PROBE = "import salamuscle; from numba.core import config; print(config.CPU_FEATURES)"


def _features_after_import(**env) -> str:
    environment = {k: v for k, v in os.environ.items() if k != "NUMBA_CPU_FEATURES"}
    environment.update(env)
    result = subprocess.run(
        [sys.executable, "-c", PROBE], env=environment, capture_output=True, text=True, check=True
    )
    return result.stdout.strip()


def test_full_vectors_only_on_avx512():
    features = _features_after_import()
    if llvm.get_host_cpu_features().get("avx512f", False):
        assert features.endswith(",-prefer-256-bit")
        assert "+avx512f" in features
    else:
        assert features == "None"


def test_the_users_choice_of_features_stands():
    assert _features_after_import(NUMBA_CPU_FEATURES="+sse2") == "+sse2"
