"""The package's layout: no cycle between subpackages, and the deprecated module paths retired.

The import graph is read from the source (the AST of every module under ``ctkit/``): an import at
module level and one inside a function both count, since both run; one under
``if TYPE_CHECKING:`` does not, since it never runs (it names a type for the checker, and cannot
make an import fail or load a package early). A deprecated module (``ctkit._deprecated.MOVED``)
is left out of the graph: it is a leaf that re-exports its new home, and nothing imports it
(checked here too).
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
import textwrap
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

import pytest

from ctkit._deprecated import MOVED, REMOVED_IN

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "ctkit"
Kind = Literal["module", "function", "type_checking"]

TOP_LEVEL_CYCLES = [{"ctkit.model", "ctkit.robots"}]
"""Cycles between top-level modules (not subpackages) that exist today: ``RobotModel`` loads its
meshes through ``ctkit.robots`` inside ``visual_model()``. Listed so that a new one fails."""


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SOURCE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def imports_of(source: str) -> Iterator[tuple[str, Kind, int]]:
    """Each absolute import of ``source``: the imported dotted name, its kind, its line.

    ``from a.b import c`` yields ``a.b.c`` (a name or a submodule: :func:`_unit_of` resolves
    it to the longest known module).
    """

    def walk(node: ast.AST, kind: Kind) -> Iterator[tuple[str, Kind, int]]:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                yield from ((alias.name, kind, child.lineno) for alias in child.names)
            elif isinstance(child, ast.ImportFrom):
                if child.level == 0 and child.module:
                    for alias in child.names:
                        yield f"{child.module}.{alias.name}", kind, child.lineno
            elif isinstance(child, ast.If) and _is_type_checking(child.test):
                for statement in child.body:
                    yield from walk(ast.Module([statement], []), "type_checking")
                for statement in child.orelse:
                    yield from walk(ast.Module([statement], []), kind)
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                yield from walk(child, "function" if kind == "module" else kind)
            else:
                yield from walk(child, kind)

    yield from walk(ast.parse(source), "module")


def _unit(module: str, packages: set[str]) -> str:
    """A module's unit in the graph: its subpackage, or the top-level module itself."""
    head = ".".join(module.split(".")[:2])
    return head if head in packages else module


def _resolve(name: str, modules: set[str]) -> str | None:
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        if ".".join(parts[:cut]) in modules:
            return ".".join(parts[:cut])
    return None


def unit_graph(kinds: set[Kind]) -> dict[str, dict[str, list[str]]]:
    """``graph[a][b]``: the imports (``module:line``) of unit b from unit a, of the given kinds."""
    files = {_module_name(p): p for p in SOURCE.rglob("*.py")}
    files = {name: path for name, path in files.items() if name not in MOVED}
    packages = {_module_name(p.parent / "__init__.py") for p in SOURCE.glob("*/__init__.py")}
    graph: dict[str, dict[str, list[str]]] = defaultdict(lambda: defaultdict(list))
    for name, path in files.items():
        for imported, kind, line in imports_of(path.read_text()):
            target = _resolve(imported, set(files)) if imported.startswith("ctkit") else None
            if kind not in kinds or target is None or target == "ctkit":
                continue  # `import ctkit` (the facade) is the top of the graph, not a unit
            a, b = _unit(name, packages), _unit(target, packages)
            if a != b and f"{name}:{line}" not in graph[a][b]:
                graph[a][b].append(f"{name}:{line}")
    return graph


def cycles(graph: dict[str, dict[str, list[str]]]) -> list[set[str]]:
    """The strongly connected components of more than one unit (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(component)

    for v in list(graph):
        if v not in index:
            visit(v)
    return found


def test_the_scanner_tells_module_function_and_type_checking_imports_apart() -> None:
    source = textwrap.dedent(
        """
        import ctkit.a
        from ctkit.b import name
        from typing import TYPE_CHECKING
        if TYPE_CHECKING:
            from ctkit.c import Type
        def f():
            from ctkit.d import g
            if TYPE_CHECKING:
                import ctkit.e
        class K:
            def m(self):
                import ctkit.f
        """
    )
    found = {name: kind for name, kind, _ in imports_of(source)}
    assert found == {
        "ctkit.a": "module",
        "ctkit.b.name": "module",
        "typing.TYPE_CHECKING": "module",
        "ctkit.c.Type": "type_checking",
        "ctkit.d.g": "function",
        "ctkit.e": "type_checking",  # never runs, in a function or not
        "ctkit.f": "function",
    }
    assert cycles({"a": {"b": []}, "b": {"c": []}, "c": {"a": []}, "d": {"a": []}}) == [
        {"a", "b", "c"}
    ]


def test_no_cycle_between_subpackages() -> None:
    graph = unit_graph({"module", "function"})
    assert graph["ctkit.sim"]["ctkit.controllers"], "the scan finds no import: it is broken"
    found = cycles(graph)
    for component in found:
        if component in TOP_LEVEL_CYCLES:
            continue
        edges = {
            f"{a} -> {b}": graph[a][b] for a in component for b in component if graph[a].get(b)
        }
        pytest.fail(f"a cycle between {sorted(component)}: {edges}")
    assert all(known in found for known in TOP_LEVEL_CYCLES), (
        "a known top-level cycle is gone: remove it from TOP_LEVEL_CYCLES"
    )


def _python_sources() -> Iterator[tuple[str, str]]:
    """Every Python source of the project that should use the new paths, with a name."""
    for folder in ("ctkit", "examples", "benchmarks", "tests", "docs"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            name = str(path.relative_to(ROOT))
            if "_build" in path.parts or path.name == "test_layout.py":
                continue
            if path.is_relative_to(SOURCE) and _module_name(path) in MOVED:
                continue
            yield name, path.read_text()
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]:
        if "_build" in page.parts:
            continue
        for i, block in enumerate(page.read_text().split("```python\n")[1:]):
            yield f"{page.relative_to(ROOT)}#{i}", block.split("```", 1)[0]


def test_nothing_imports_a_deprecated_module_path() -> None:
    offenders = []
    for name, source in _python_sources():
        for imported, _, line in imports_of(source):
            module, _, attribute = imported.rpartition(".")
            if imported in MOVED and module not in MOVED:
                # `from ctkit import simulate` is the function the package exports, not the module
                package = importlib.import_module(module) if module else None
                if package is not None and attribute in getattr(package, "__all__", ()):
                    continue
                offenders.append(f"{name}:{line} {imported}")
            elif module in MOVED:
                offenders.append(f"{name}:{line} {module}")
    assert not offenders, f"deprecated module paths imported: {offenders}"


def _subpackages() -> list[str]:
    return sorted(_module_name(p) for p in SOURCE.glob("*/__init__.py"))


def _modules_of(package: str) -> list[str]:
    folder = SOURCE / package.split(".", 1)[1]
    return sorted(m for m in map(_module_name, folder.glob("[!_]*.py")) if m not in MOVED)


def test_importing_the_package_and_every_subpackage_warns_nothing() -> None:
    top_level = sorted(_module_name(p) for p in SOURCE.glob("[!_]*.py"))
    modules = [m for m in [*_subpackages(), *top_level] if m not in MOVED]
    assert {"ctkit.sim", "ctkit.controllers", "ctkit.taskspace", "ctkit.cli"} <= set(modules)
    code = "import " + ", ".join(["ctkit", *modules, *_modules_of("ctkit.sim")])
    run = subprocess.run(
        [sys.executable, "-W", "error::DeprecationWarning", "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr[-3000:]


def test_each_deprecated_module_warns_once_at_the_importing_line_and_reexports(
    tmp_path: Path,
) -> None:
    lines = [
        "import json, sys, warnings",
        "import ctkit",
        "function = ctkit.simulate",
        "caught = {}",
    ]
    where = {}
    for old in sorted(MOVED):
        lines += [
            "with warnings.catch_warnings(record=True) as seen:",
            "    warnings.simplefilter('always')",
        ]
        where[old] = len(lines) + 1
        lines += [
            f"    from {old} import *",
            f"    import {old}",  # a second import of the module warns no more
            f"caught[{old!r}] = [(str(w.message), w.category.__name__, w.filename, w.lineno)"
            " for w in seen]",
        ]
    lines += [
        "same = {}",
        "for old, new in " + repr(sorted(MOVED.items())) + ":",
        "    a, b = sys.modules[old], sys.modules[new]",
        "    same[old] = [n for n in a.__all__ if getattr(a, n) is not getattr(b, n)]",
        "print(json.dumps({'caught': caught, 'same': same,",
        "                  'function': ctkit.simulate is function}))",
    ]
    script = tmp_path / "importer.py"
    script.write_text("\n".join(lines) + "\n")
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-3000:]
    import json

    report = json.loads(run.stdout)
    assert report["function"], "importing ctkit.simulate replaced the function ctkit.simulate"
    for old, new in MOVED.items():
        assert report["same"][old] == [], f"{old} re-exports other objects than {new}"
        (message, category, filename, line), *more = report["caught"][old]
        assert not more, f"{old} warned more than once: {report['caught'][old]}"
        assert category == "DeprecationWarning"
        assert f"{old} is deprecated" in message
        assert f"removed in ctkit {REMOVED_IN}: import from {new} instead" in message
        assert (Path(filename), line) == (script, where[old]), f"{old} warns at the wrong line"


def test_every_subpackage_is_installed() -> None:
    """pyproject's explicit package list names every package of the source tree (an editable
    install hides a missing one: the installed wheel then lacks it)."""
    import tomllib

    root = Path(__file__).resolve().parents[1]
    listed = set(
        tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = {
        ".".join(init.parent.relative_to(root).parts)
        for init in (root / "ctkit").rglob("__init__.py")
        if "__pycache__" not in init.parts
    }
    assert found <= listed, f"add to [tool.setuptools] packages: {sorted(found - listed)}"
