"""Names a package exports but loads only when first used (PEP 562), so that importing the
package (the command line does at every start) stays fast; and module paths that moved,
kept importable for a release with a DeprecationWarning."""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings
from collections.abc import Callable


def lazy_exports(
    package: str,
    exports: dict[str, tuple[str, ...]],
    namespace: dict,
    moved: dict[str, str] | None = None,
) -> tuple[Callable[[str], object], Callable[[], list[str]], list[str]]:
    """The ``__getattr__`` and ``__dir__`` of ``package`` (whose globals are ``namespace``)
    for ``exports``, {module: names}, and the sorted exported names. A name is imported
    from its module on first use and kept in ``namespace``. A name whose old module path
    ``package.name`` is a key of ``moved`` ({old path: new path}) is that moved module."""
    where = {name: module for module, names in exports.items() for name in names}
    moved = moved or {}

    def getattr_(name: str) -> object:
        if f"{package}.{name}" in moved:
            return importlib.import_module(f"{package}.{name}")
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(where[name]), name)
        namespace[name] = value
        return value

    def dir_() -> list[str]:
        return sorted(set(namespace) | set(where))

    return getattr_, dir_, sorted(where)


class MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """An import hook for modules that moved: importing an old path ({old: new} in
    ``moves``) warns (DeprecationWarning) and binds the new module, the same object, under
    the old name too, so that its names, and anything patched on it, are shared."""

    def __init__(self, moves: dict[str, str]) -> None:
        self.moves = dict(moves)
        self._specs: dict[str, importlib.machinery.ModuleSpec] = {}

    @classmethod
    def install(cls, moves: dict[str, str]) -> MovedModules:
        """Put a hook for ``moves`` on `sys.meta_path` (once per process) and return it."""
        for finder in sys.meta_path:
            if isinstance(finder, cls) and finder.moves == moves:
                return finder
        finder = cls(moves)
        sys.meta_path.insert(0, finder)
        return finder

    def find_spec(self, fullname, path=None, target=None):
        if fullname not in self.moves:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec):
        new = self.moves[spec.name]
        warnings.warn(
            f"{spec.name} has moved to {new}; the old path goes in the next release "
            "(CHANGELOG.md).",
            DeprecationWarning,
            stacklevel=_first_frame_outside_import(),
        )
        module = importlib.import_module(new)
        self._specs[spec.name] = module.__spec__
        return module

    def exec_module(self, module) -> None:
        # The import system gave the module the old path's spec: it keeps its own.
        module.__spec__ = self._specs[module.__spec__.name]


def _first_frame_outside_import() -> int:
    """The ``stacklevel`` that points a warning raised in `MovedModules.create_module` at the
    import statement, past the import system's frames."""
    frame, level = sys._getframe(2), 2
    while frame is not None and (
        frame.f_code.co_filename.startswith("<frozen importlib")
        or frame.f_code.co_filename == __file__
    ):
        frame, level = frame.f_back, level + 1
    return level
