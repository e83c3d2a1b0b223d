"""The API reference lists every public name, once: a check of docs/api/ that needs no Sphinx.

A name is public when a public module or package (no ``_private`` part of its path) lists it in
its ``__all__``. The pages under docs/api/ document it when

* a directive names it where it lives (``autodata``, ``autoclass``, ``py:type`` with
  ``:module:``, ...), or
* an ``automodule`` of the module that defines it (a class or function: its ``__module__``; a
  constant or alias: the module that assigns it) lists it in that module's ``__all__``, does not
  exclude it, and the name has a docstring (for a constant, a docstring after the assignment or
  a ``#:`` comment before it, as autodoc reads them).

The documentation build (``make docs``, ``_check_exports`` in docs/conf.py) makes the same check
on the built reference; this one runs with the test suite.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import re
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from types import ModuleType

import pytest

import ctkit

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "api"
DIRECTIVE = re.compile(r"^\.\. (auto\w+|py:\w+):: (\S+)\n((?:   .*\n|\n)*)", flags=re.MULTILINE)
OPTION = re.compile(r"^   :([\w-]+):(.*)$", flags=re.MULTILINE)


@dataclass
class Reference:
    """What docs/api/ documents: whole modules (minus exclusions) and single names."""

    automodules: dict[str, set[str]] = field(default_factory=dict)  # all members -> excluded
    names: set[str] = field(default_factory=set)  # dotted names documented one by one


def read_reference(text: str) -> Reference:
    """The directives of one or more docs/api/ pages."""
    ref = Reference()
    for kind, target, body in DIRECTIVE.findall(text):
        options = {key: value.strip() for key, value in OPTION.findall(body)}
        if kind == "automodule":
            listed = {n.strip() for n in options.get("members", "").split(",") if n.strip()}
            ref.names |= {f"{target}.{name}" for name in listed}  # ":members: a, b": just those
            if listed or "no-members" in options:
                continue
            excluded = options.get("exclude-members", "")
            ref.automodules[target] = {n.strip() for n in excluded.split(",") if n.strip()}
        elif kind.startswith("py:") and "module" in options:
            ref.names.add(f"{options['module']}.{target}")
        else:
            ref.names.add(target)
    return ref


@cache
def reference() -> Reference:
    """The directives of every page under docs/api/."""
    return read_reference("\n".join(p.read_text() for p in sorted(API.glob("*.md"))))


@cache
def public_modules() -> list[ModuleType]:
    """ctkit and its public modules, less the deprecated module paths (shims).

    A path of ``ctkit._deprecated.MOVED`` is left out before it is imported (importing it warns).
    """
    try:
        moved = set(getattr(importlib.import_module("ctkit._deprecated"), "MOVED", ()))
    except ImportError:
        moved = set()
    names = ["ctkit"]
    for info in pkgutil.walk_packages(ctkit.__path__, "ctkit."):
        private = any(part.startswith("_") for part in info.name.split("."))
        if not private and info.name not in moved:
            names.append(info.name)
    modules = [importlib.import_module(name) for name in names]
    return [m for m in modules if not (m.__doc__ or "").startswith("Deprecated")]


@cache
def assignments(module_name: str) -> dict[str, bool]:
    """The module-level names ``module_name`` assigns, each with whether autodoc finds its doc."""
    module = importlib.import_module(module_name)
    source = inspect.getsource(module)
    lines = source.splitlines()
    found: dict[str, bool] = {}
    body = ast.parse(source).body
    for i, node in enumerate(body):
        if isinstance(node, ast.Assign):
            targets = [t.id for t in node.targets if isinstance(t, ast.Name)]
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            targets = [node.target.id]
        else:
            continue
        after = body[i + 1] if i + 1 < len(body) else None
        docstring = (
            isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        )
        comment = node.lineno >= 2 and lines[node.lineno - 2].lstrip().startswith("#:")
        for target in targets:
            found[target] = docstring or comment
    return found


def home(module: ModuleType, name: str, obj: object) -> str:
    """The module that defines ``obj``, exported as ``module.name``."""
    if inspect.isclass(obj) or inspect.isfunction(obj):
        return str(obj.__module__)
    if name in assignments(module.__name__):
        return module.__name__
    for other in public_modules():
        if name in assignments(other.__name__) and getattr(other, name, None) is obj:
            return other.__name__
    return module.__name__


def documented(ref: Reference, module_name: str, name: str, obj: object) -> bool:
    """Whether ``ref`` documents ``obj``, defined in ``module_name`` as ``name``."""
    qualname = getattr(obj, "__qualname__", name) if inspect.isclass(obj) else name
    if f"{module_name}.{qualname}" in ref.names or f"{module_name}.{name}" in ref.names:
        return True
    if module_name not in ref.automodules or name in ref.automodules[module_name]:
        return False
    module = importlib.import_module(module_name)
    public = getattr(module, "__all__", None)
    if public is not None and name not in public:
        return False
    if inspect.isclass(obj) or inspect.isfunction(obj):
        return bool(inspect.getdoc(obj))
    return assignments(module_name).get(name, False)


def test_every_public_name_is_in_the_api_reference() -> None:
    ref = reference()
    missing = []
    for module in public_modules():
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if inspect.ismodule(obj):
                continue
            where = home(module, name, obj)
            if not documented(ref, where, name, obj):
                missing.append(f"{module.__name__}.{name} (defined in {where})")
    assert not missing, (
        "public names missing from docs/api/ (give each a docstring where it is assigned, or an "
        "autodata / py:type entry on its module's page):\n  " + "\n  ".join(sorted(missing))
    )


def test_no_public_name_is_documented_twice() -> None:
    """An automodule documents what its module defines; a re-export is excluded from it."""
    ref = reference()
    twice = []
    for module_name, excluded in ref.automodules.items():
        module = importlib.import_module(module_name)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if not (inspect.isclass(obj) or inspect.isfunction(obj)) or name in excluded:
                continue
            if obj.__module__ != module_name and obj.__module__ in ref.automodules:
                twice.append(f"{module_name}.{name} (defined in {obj.__module__})")
    assert not twice, (
        "documented twice (add them to the automodule's :exclude-members:):\n  "
        + "\n  ".join(sorted(twice))
    )


def test_every_single_entry_names_an_existing_object() -> None:
    stale = []
    for target in sorted(reference().names):
        module_name, _, name = target.rpartition(".")
        try:
            module = importlib.import_module(module_name)
        except ImportError:
            stale.append(target)
            continue
        if not hasattr(module, name):
            stale.append(target)
    assert not stale, f"docs/api/ documents names that do not exist: {stale}"


def test_the_rules_on_a_module_of_their_own(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A bare constant, an excluded class or a name outside ``__all__`` is not documented."""
    (tmp_path / "docs_api_probe.py").write_text(
        '__all__ = ["WITH_DOCSTRING", "WITH_COMMENT", "BARE", "Thing", "bare_function"]\n'
        "WITH_DOCSTRING = 1\n"
        '"""A docstring after the assignment."""\n'
        "#: A doc comment before it.\n"
        "WITH_COMMENT = 2\n"
        "BARE = 3\n"
        "HIDDEN = 4\n"
        '"""Documented, but not in __all__."""\n'
        "class Thing:\n"
        '    """A class."""\n'
        "def bare_function():\n"
        "    pass\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    probe = importlib.import_module("docs_api_probe")
    whole = read_reference("```{eval-rst}\n.. automodule:: docs_api_probe\n```\n")
    assert documented(whole, "docs_api_probe", "WITH_DOCSTRING", probe.WITH_DOCSTRING)
    assert documented(whole, "docs_api_probe", "WITH_COMMENT", probe.WITH_COMMENT)
    assert documented(whole, "docs_api_probe", "Thing", probe.Thing)
    assert not documented(whole, "docs_api_probe", "BARE", probe.BARE)
    assert not documented(whole, "docs_api_probe", "HIDDEN", probe.HIDDEN)
    assert not documented(whole, "docs_api_probe", "bare_function", probe.bare_function)
    page = (
        "```{eval-rst}\n.. automodule:: docs_api_probe\n   :exclude-members: Thing\n\n"
        ".. py:data:: BARE\n   :module: docs_api_probe\n\n   Documented here.\n```\n"
    )
    partial = read_reference(page)
    assert not documented(partial, "docs_api_probe", "Thing", probe.Thing)
    assert documented(partial, "docs_api_probe", "BARE", probe.BARE)
    listed = read_reference(".. automodule:: docs_api_probe\n   :no-members:\n   :members: BARE\n")
    assert documented(listed, "docs_api_probe", "BARE", probe.BARE)
    assert not documented(listed, "docs_api_probe", "WITH_DOCSTRING", probe.WITH_DOCSTRING)
