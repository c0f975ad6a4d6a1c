"""salamuscle: salamander swimming with virtual Hill-type muscles.

Units are SI throughout (m, kg, s, N, rad); body lengths (BL) and cycles appear only in
reference tables and reports.
"""

from importlib.metadata import PackageNotFoundError, version

from salamuscle import simd

# Before any of the package's compiled functions is decorated: numba fixes its target then.
simd.configure()

from salamuscle.errors import InputError  # noqa: E402

try:
    __version__ = version("salamuscle")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0.0.0"

__all__ = ["InputError", "__version__"]
