"""The installed package's version, written into reports and run records."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("salamuscle")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0.0.0"
