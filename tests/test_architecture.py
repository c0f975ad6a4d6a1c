"""The package's layers (docs/architecture.md) hold in its code: every import, read from the
syntax tree, runs to the importing module's own layer or below, and no modules import each
other round a cycle."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "salamuscle"
DOC = ROOT / "docs" / "architecture.md"


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def is_module(name: str) -> bool:
    base = PACKAGE.parent / Path(*name.split("."))
    return base.with_suffix(".py").exists() or (base / "__init__.py").exists()


def imports(path: Path) -> set[str]:
    """The package's modules that the file at ``path`` imports (``from X import Y`` counts as
    module X.Y where Y is one, else as X)."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            for alias in node.names:
                child = f"{source}.{alias.name}"
                found.add(child if is_module(child) else source)
    return {m for m in found if m == "salamuscle" or m.startswith("salamuscle.")} - {name}


def graph() -> dict[str, set[str]]:
    return {module_name(p): imports(p) for p in sorted(PACKAGE.rglob("*.py"))}


def part(module: str) -> str:
    """The row of the layer table a module belongs to: its first name below the package."""
    return "salamuscle" if module in ("salamuscle", "salamuscle.__main__") else module.split(".")[1]


def layer_table() -> dict[str, int]:
    """{part: rank} from docs/architecture.md's table."""
    rows = re.findall(r"^\| (\d+) \| `([\w.]+)` \|", DOC.read_text(), flags=re.M)
    assert rows, "docs/architecture.md has no layer table"
    return {name: int(rank) for rank, name in rows}


def test_every_module_has_a_layer_and_every_layer_exists():
    ranks = layer_table()
    parts = {part(m) for m in graph()}
    assert parts - set(ranks) == set(), "modules whose part the layer table lacks"
    assert set(ranks) - parts == set(), "rows of the layer table with no module"


def test_no_import_runs_upwards():
    ranks = layer_table()
    upward = [
        f"{a} (rank {ranks[part(a)]}) imports {b} (rank {ranks[part(b)]})"
        for a, deps in graph().items()
        for b in sorted(deps)
        if ranks[part(b)] > ranks[part(a)]
    ]
    assert upward == []


def test_no_modules_import_each_other():
    deps = graph()
    cycles = []
    state: dict[str, int] = {}  # 1: on the path, 2: done
    path: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        path.append(m)
        for d in sorted(deps.get(m, ())):
            if state.get(d) == 1:
                cycles.append([*path[path.index(d) :], d])
            elif d not in state:
                visit(d)
        path.pop()
        state[m] = 2

    for m in sorted(deps):
        if m not in state:
            visit(m)
    assert cycles == []


def test_the_checker_sees_an_upward_import(tmp_path, monkeypatch):
    """The walker is not blind: an import of the command line from the model is caught."""
    fake = tmp_path / "salamuscle"
    (fake / "model").mkdir(parents=True)
    (fake / "cli").mkdir()
    for f in ("__init__.py", "model/__init__.py", "cli/__init__.py", "cli/app.py"):
        (fake / f).write_text("")
    (fake / "model" / "muscle.py").write_text(
        "def f():\n    from salamuscle.cli.app import app\n    from . import joint\n"
    )
    (fake / "model" / "joint.py").write_text("from salamuscle.model import muscle\n")
    monkeypatch.setattr(f"{__name__}.PACKAGE", fake)
    found = imports(fake / "model" / "muscle.py")
    assert found == {"salamuscle.cli.app", "salamuscle.model.joint"}
    assert imports(fake / "model" / "joint.py") == {"salamuscle.model.muscle"}


def test_old_module_paths_still_import_with_a_warning():
    import warnings

    import salamuscle
    import salamuscle.model.muscle as new

    for old, target in salamuscle.MOVED.items():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            module = __import__(old, fromlist=["_"])
        assert module is __import__(target, fromlist=["_"]), old
        assert any(
            issubclass(w.category, DeprecationWarning) and target in str(w.message) for w in caught
        ), old
        assert module.__spec__.name == target  # the module keeps its own spec
    assert salamuscle.muscle is new
