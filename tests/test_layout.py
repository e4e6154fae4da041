"""The package's layout: no import cycle, the engine room imports nothing above it, data flow down.

The imports of every ``harmonic/**/*.py`` are read with :mod:`ast` (nothing is
imported): those at module level, and those inside functions and classes.
:data:`LAYERS` draws the layers, data flowing down: command lines, reports, figures, files,
studies, the Datasets (sweep, responses, respond), quantities and excitations, the model, the engine
room and the assembly (a module imports only from its own layer or below, at any level; a new module
needs a line here).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "harmonic"

#: Module -> layer, bottom (0) to top. An import goes to the same layer or a lower one.
LAYERS = {
    # foundations: the package itself (lazy: imports only these), errors, limits
    "harmonic": 0, "harmonic._version": 0, "harmonic.errors": 0, "harmonic.limits": 0,
    # arrays in, arrays out: the engine room and the matrix assembly
    "harmonic.engine": 1, "harmonic.engine.steady": 1, "harmonic.engine.elimination": 1,
    "harmonic.engine.compiled": 1, "harmonic.engine.products": 1, "harmonic.engine.window": 1,
    "harmonic.engine.spectral": 1, "harmonic.engine.cost": 1, "harmonic.engine.blas": 1,
    "harmonic.engine.periodic": 1,
    "harmonic.assemble": 1,
    # what a model is: file -> Model
    "harmonic.model": 2, "harmonic.modelfile": 2, "harmonic.catalog": 2, "harmonic.models": 2, "harmonic.glove": 2, "harmonic.modelwriter": 2,
    # quantities and excitations over the engine; xarray with lazy dask checks
    "harmonic.quantities": 3, "harmonic.contract": 3, "harmonic.excitation": 3, "harmonic.weighting": 3, "harmonic._xarray": 3,
    "harmonic.finite": 3,
    # the only place arrays become a Dataset
    "harmonic.sweep": 4, "harmonic.responses": 4, "harmonic.respond": 4,
    "harmonic.glovetr": 4, "harmonic.fitkernel": 4, "harmonic.fitdata": 4,
    "harmonic.samples": 3, "harmonic.recording": 3, "harmonic.recordfiles": 3, "harmonic.digital": 3, "harmonic.spectrum": 3,
    "harmonic.synthetic": 3, "harmonic.engine.whpass": 1, "harmonic.engine.whkernel": 1, "harmonic.exposure": 4, "harmonic.recorded": 4,
    # design studies, parallel at their bottom; the paper's comparison
    "harmonic.parallel": 5, "harmonic.studyquantities": 5,
    "harmonic.study": 6, "harmonic.montecarlo": 6, "harmonic.sensitivity": 6, "harmonic.compare": 6,
    "harmonic.fit": 6,
    # files
    "harmonic.io.model": 7, "harmonic.io": 7, "harmonic.io.netcdf": 7, "harmonic.io.csv": 7, "harmonic.io.target": 7, "harmonic.io.signals": 7,
    "harmonic.io.writer": 7, "harmonic.io.atomic": 7, "harmonic.io.reading": 7, "harmonic.io.inputs": 7, "harmonic.io.contents": 7,
    # figures
    "harmonic.plot": 8, "harmonic.plot.common": 8, "harmonic.plot.sweep": 8, "harmonic.plot.responses": 8,
    "harmonic.plot.respond": 8, "harmonic.plot.fit": 8, "harmonic.plot.exposure": 8, "harmonic.plot.study": 8,
    # reports (files and figures)
    "harmonic.reports": 9, "harmonic.reports.paper": 9, "harmonic.reports.study": 9,
    "harmonic.reports.biodynamics": 9, "harmonic.reports.impact": 9, "harmonic.reports.fitting": 9,
    "harmonic.reports.exposure": 9, "harmonic.reports.common": 9,
    # command lines: what the commands share, then one module per command and the dispatcher
    "harmonic.cli.options": 10, "harmonic.cli.signals": 10, "harmonic.cli.overflow": 10,
    "harmonic.cli": 11, "harmonic.__main__": 11, "harmonic.cli.__main__": 11, "harmonic.cli.models": 11,
    "harmonic.cli.sweep": 11, "harmonic.cli.compare": 11, "harmonic.cli.plot": 11, "harmonic.cli.reproduce": 11,
    "harmonic.cli.validate": 11, "harmonic.cli.study": 11, "harmonic.cli.bench": 11, "harmonic.cli.responses": 11,
    "harmonic.cli.impedance": 11, "harmonic.cli.respond": 11, "harmonic.cli.fit": 11, "harmonic.cli.exposure": 11,
}


def _modules() -> dict[str, Path]:
    """Dotted name -> file of every module of the package."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = ("harmonic", *path.relative_to(PACKAGE).with_suffix("").parts)
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


MODULES = _modules()


def _targets(module: str, node: ast.Import | ast.ImportFrom, is_package: bool) -> set[str]:
    """The harmonic modules an import statement of ``module`` loads (``from .a import b``: ``a.b`` if a module)."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        base = node.module or ""
        if node.level:
            parts = module.split(".") if is_package else module.split(".")[:-1]
            parts = parts[:len(parts) - node.level + 1]
            base = ".".join([*parts, *([node.module] if node.module else [])])
        names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
    return {n for n in names if n == "harmonic" or n.startswith("harmonic.")}


def _is_type_checking(node: ast.AST) -> bool:
    test = getattr(node, "test", None)
    return isinstance(node, ast.If) and (getattr(test, "id", None) == "TYPE_CHECKING"
                                         or getattr(test, "attr", None) == "TYPE_CHECKING")


def imports(module: str) -> tuple[set[str], set[str]]:
    """(module-level, function- or class-level) harmonic imports of ``module``; ``if TYPE_CHECKING:`` left out."""
    path = MODULES[module]
    top: set[str] = set()
    inner: set[str] = set()

    def visit(body, nested: bool) -> None:
        for node in body:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                (inner if nested else top).update(_targets(module, node, path.name == "__init__.py"))
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                visit(node.body, True)
            elif not _is_type_checking(node):
                for field in ("body", "orelse", "finalbody", "handlers", "cases"):
                    visit(getattr(node, field, None) or [], nested)

    visit(ast.parse(path.read_text(encoding="utf-8")).body, False)
    return top - {module}, inner - {module}


GRAPH = {m: imports(m) for m in MODULES}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (``[a, b, ..., a]``), or None (depth-first search).

    Examples
    --------
    >>> find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}})
    ['a', 'b', 'c', 'a']
    >>> find_cycle({"a": {"b"}, "b": set()}) is None
    True
    """
    state: dict[str, int] = {}               # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (found := visit(start)):
            return found
    return None


def test_the_reader_sees_relative_and_absolute_imports():
    top, inner = GRAPH["harmonic.sweep"]
    assert {"harmonic.errors", "harmonic.engine.steady", "harmonic.catalog"} <= top
    top, inner = GRAPH["harmonic.cli.sweep"]
    assert "harmonic.sweep" in inner and "harmonic.sweep" not in top
    assert GRAPH["harmonic"][0] <= {"harmonic._version", "harmonic.errors"}


def test_no_import_cycle_at_module_level():
    assert find_cycle({m: top for m, (top, _) in GRAPH.items()}) is None


def test_no_import_cycle_at_any_level():
    """Imports inside functions included: no two modules need each other (the shared piece lives below both)."""
    assert find_cycle({m: top | inner for m, (top, inner) in GRAPH.items()}) is None


def test_every_module_has_a_layer():
    missing = sorted(set(MODULES) - set(LAYERS))
    assert not missing, f"add {missing} to LAYERS in tests/test_layout.py (bottom 0 to top; data flow down)"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_data_flow_down(module):
    """A module imports (at any level, functions included) only from its own layer or below."""
    top, inner = GRAPH[module]
    up = sorted(t for t in top | inner if t in LAYERS and module in LAYERS and LAYERS[t] > LAYERS[module])
    assert not up, f"{module} (layer {LAYERS.get(module)}) imports from above: " + ", ".join(
        f"{t} (layer {LAYERS[t]})" for t in up)


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("harmonic.engine")))
def test_the_engine_room_imports_only_itself_and_the_errors(module):
    top, inner = GRAPH[module]
    outside = sorted(t for t in top | inner if not t.startswith("harmonic.engine") and t != "harmonic.errors")
    assert not outside, f"{module} imports {outside}"


def test_the_package_itself_imports_nothing_heavy_at_module_level():
    """``harmonic/__init__.py`` is lazy: everything else loads on first access."""
    assert GRAPH["harmonic"][0] <= {"harmonic._version", "harmonic.errors"}
