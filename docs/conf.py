"""Sphinx configuration of ctkit's documentation (built offline: ``make docs``)."""

from __future__ import annotations

import sys
from pathlib import Path

import ctkit
from ctkit._deprecated import MOVED  # the deprecated module paths: never imported here

sys.path.insert(0, str(Path(__file__).parent))  # docs/mathsvg.py, the offline math renderer

project = "ctkit"
author = "the ctkit developers"
copyright = "2026, the ctkit developers"
release = ctkit.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
    "mathsvg",
]
# Formulas are SVG images rendered at build time (docs/mathsvg.py): the site loads no script from
# a CDN and reads offline (``_check_site`` refuses a remote script, stylesheet or image).
html_math_renderer = "mathsvg"
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build"]
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_format = "short"
autodoc_preserve_defaults = True
# Keep the names the signatures use for array types and ctkit's type aliases instead of their
# expansions (numpy's ArrayLike is five lines of its internals); a ctkit alias links to its entry
# in the reference. Literal aliases (Integrator, Switching, ...) stay expanded: their values are
# the useful part. (``setup`` fixes how Sphinx prints an alias inside a union.)
autodoc_type_aliases = {
    "FloatArray": "FloatArray",
    "ArrayLike": "ArrayLike",
    "ComplexArray": "ComplexArray",
    "IntArray": "IntArray",
    "BoolArray": "BoolArray",
    "IndexArray": "IndexArray",
    "Disturbance": "~ctkit.sim.spec.Disturbance",
    "DisturbanceFunction": "~ctkit.sim.spec.DisturbanceFunction",
    "DisturbanceInput": "~ctkit.sim.spec.Disturbance",  # the same union, in ctkit.sim.task_run
    "TorqueLimit": "~ctkit.sim.spec.TorqueLimit",
    "FrictionOption": "~ctkit.sim.friction.FrictionOption",
    "SampleCallback": "~ctkit.sim.progress.SampleCallback",
    "PostureInput": "~ctkit.controllers.task_feedback.PostureInput",
    "ControllerFactory": "~ctkit.study.spec.ControllerFactory",
    "Logs": "tuple[FloatArray, FloatArray, FloatArray]",
}
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_attr_annotations = True
napoleon_use_ivar = True
# Every cross-reference must resolve (``-n -W``): references into the dependencies' documentation
# (no intersphinx: the build is offline) and typing aliases are ignored; ctkit's own names resolve
# through their re-exports (see ``_resolve_reexport``).
nitpicky = True
_EXTERNAL = (
    "numpy|np|collections|typing|os|pathlib|abc|enum|pinocchio|pin|meshcat|matplotlib|scipy|dask"
    "|distributed|concurrent|threading|multiprocessing|subprocess|json|io|types|tracemalloc"
    "|pickle|zipfile|functools|dataclasses|argparse|warnings|contextlib|hypothesis|trimesh"
)
_ALIASES = (
    "ArrayLike|NDArray|FloatArray|IntArray|BoolArray|ComplexArray|Path|PathLike|Sequence|Mapping"
    "|Callable|Iterable|Iterator|Any|Self|Literal|TypeVar|T|Generator|Visualizer|Animation|SE3"
    "|Model|Data|GeometryModel|Figure|Axes|Client|Future|TypeAliasForwardRef"
    "|open|int|float|complex|str|bytes|bool|list|dict|tuple|set|frozenset|object|type|slice|range"
)
nitpick_ignore_regex = [(r"py:.*", rf"({_EXTERNAL})(\..*)?"), (r"py:.*", rf"'?({_ALIASES})'?")]

html_theme = "furo"
html_title = f"ctkit {release}"

# ---------------------------------------------------------------------------------------------
# Docstrings are written for readers of the source (Google style, plain-text maths such as |e|
# or Σ|Δτ|); docutils would read |…| as a substitution. Escape the bars before parsing, and
# refuse an undocumented public name: with ``-W`` a missing docstring fails the build.
import re  # noqa: E402

from sphinx.application import Sphinx  # noqa: E402
from sphinx.util import logging  # noqa: E402

_LOGGER = logging.getLogger("ctkit.docs")
_BARS = re.compile(r"(?<![\\|])\|(?=[^\s|])([^|`\n]*?[^\s|\\])\|(?![|_])")


def _prose_not_type(
    app: Sphinx, what: str, name: str, obj: object, options: object, lines: list[str]
) -> None:
    """Undo napoleon's reading of a data docstring's ``Prose text: more`` as ``type: text``."""
    if what not in ("data", "attribute"):
        return
    for i, line in enumerate(lines):
        if line.startswith(":type: ") and " " in line[7:].strip() and "[" not in line:
            prose = line[7:].strip()
            del lines[i]
            first = next((j for j, text in enumerate(lines) if text.strip()), None)
            if first is None:
                lines.insert(0, prose)
            else:
                lines[first] = f"{prose}: {lines[first]}"
            return


def _drop_type_docstring(
    app: Sphinx, what: str, name: str, obj: object, options: object, lines: list[str]
) -> None:
    """Drop the docstring a constant only inherits from its type (``tuple``'s, ``dict``'s).

    An ``autodata`` in docs/api/ documents such a constant by its directive's content instead.
    """
    doc = type(obj).__doc__
    if what not in ("data", "attribute") or not isinstance(doc, str) or not doc.strip():
        return
    if " ".join(" ".join(lines).split()) == " ".join(doc.split()):
        lines.clear()


def _escape_bars(
    app: Sphinx, what: str, name: str, obj: object, options: object, lines: list[str]
) -> None:
    for i, line in enumerate(lines):
        if line.lstrip().startswith(("+", "|")) and line.rstrip().endswith(("+", "|")):
            continue  # a grid or line-block table: leave it to docutils
        lines[i] = _BARS.sub(r"\\|\1\\|", line)


def _require_docstring(
    app: Sphinx, what: str, name: str, obj: object, options: object, lines: list[str]
) -> None:
    short = name.rsplit(".", 1)[-1]
    if short.startswith("_") or what in ("attribute", "data", "property"):
        return
    if not any(line.strip() for line in lines):
        _LOGGER.warning("%s %s has no docstring", what, name, type="ctkit", subtype="docstring")


_NAME_INDEX: dict[str, list[str]] = {}


def _modules_defining(name: str) -> list[str]:
    """The ctkit modules with a module-level attribute ``name`` (for bare names in type hints)."""
    import importlib
    import pkgutil

    if not _NAME_INDEX:
        for info in pkgutil.walk_packages(ctkit.__path__, "ctkit."):
            if info.name.endswith("__main__") or info.name in MOVED:
                continue  # importing it would run the command line, or warn
            try:
                module = importlib.import_module(info.name)
            except ImportError:
                continue
            for attr in vars(module):
                _NAME_INDEX.setdefault(attr, []).append(info.name)
    return _NAME_INDEX.get(name, [])


def _lookup(path: str) -> tuple[object, str] | None:
    """Import the object at a dotted ``path``; return it and the path of what holds it."""
    import importlib

    parts = path.split(".")
    for cut in range(len(parts) - 1, 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        holder = ".".join(parts[:cut])
        try:
            for attr in parts[cut:]:
                holder, obj = f"{holder}.{attr}", getattr(obj, attr)
        except AttributeError:
            return None
        return obj, holder
    return None


def _canonical(obj: object, path: str) -> str:
    """Where autodoc documents ``obj``: its ``__module__.__qualname__``, else ``path``."""
    import inspect

    if inspect.isclass(obj) or inspect.isfunction(obj) or inspect.ismethod(obj):
        return f"{obj.__module__}.{obj.__qualname__}"
    return path


def _resolve_reexport(app: Sphinx, env: object, node: object, contnode: object) -> object:
    """Resolve ``ctkit.X`` (a re-export), a short name or a class attribute to its documentation.

    Docstrings write the names users import (``ctkit.RobotModel``, ``ctkit.simulate``), type
    hints name types by the short name the module imported, and ``:attr:`` names an attribute of
    the class being documented; the API reference documents each object once, in its defining
    module. Import the target, and retry the reference at the object's own
    ``__module__.__qualname__``; an instance attribute (documented in its class's
    ``Attributes:``) links to its class; a type alias is written out as text. What does not
    import stays unresolved, and ``-W`` fails the build.
    """
    import inspect

    if getattr(node, "get", lambda _k: None)("refdomain") != "py":
        return None
    target = node["reftarget"]  # type: ignore[index]
    if any(part.startswith("_") for part in target.split(".")):
        return contnode  # a private name (a base class, a helper): shown as text, not linked
    module = node.get("py:module") or ""  # type: ignore[attr-defined]
    cls = node.get("py:class") or ""  # type: ignore[attr-defined]
    candidates = [target] if target.startswith("ctkit") else []
    head = target.split(".", 1)[0]
    candidates += [f"{home}.{target}" for home in _modules_defining(head)]
    if module and cls:
        candidates.append(f"{module}.{cls}.{target}")
    if module:
        candidates.append(f"{module}.{target}")
    domain = env.get_domain("py")  # type: ignore[attr-defined]

    def resolve(path: str) -> object:
        for role in ("class", "exc", "func", "meth", "attr", "data", "obj", "mod"):
            found = domain.resolve_xref(
                env,
                node["refdoc"],
                app.builder,
                role,
                path,
                node,
                contnode,  # type: ignore[index]
            )
            if found is not None:
                return found
        return None

    for candidate in candidates:
        looked = _lookup(candidate)
        if looked is None:
            # an instance attribute: listed in its class's Attributes, set in __init__
            owner_path, _, attr = candidate.rpartition(".")
            owner = _lookup(owner_path)
            if owner is not None and inspect.isclass(owner[0]):
                text = inspect.getdoc(owner[0]) or ""
                if f"{attr}:" in text or attr in getattr(owner[0], "__annotations__", {}):
                    found = resolve(_canonical(owner[0], owner_path))
                    if found is not None:
                        return found
            continue
        obj, path = looked
        alias_modules = ("typing", "types", "_collections_abc", "collections.abc")
        if type(obj).__module__ in alias_modules and not inspect.isclass(obj):
            return contnode  # a type alias (a Literal, a Union, a Callable): text
        canonical = _canonical(obj, path)
        if canonical != target:
            found = resolve(canonical)
            if found is not None:
                return found
        owner = _lookup(path.rpartition(".")[0])  # an inherited property: link to the class
        if owner is not None and inspect.isclass(owner[0]):
            found = resolve(_canonical(owner[0], owner[1]))
            if found is not None:
                return found
    return None


def _check_coverage(app: Sphinx, env: object) -> None:
    """Warn about every public class or function of a public ctkit module the reference misses."""
    import importlib
    import inspect
    import pkgutil

    documented = set(env.get_domain("py").objects)  # type: ignore[attr-defined]
    exported = set()  # what a public package re-exports in its __all__ is public too
    for info in [*pkgutil.walk_packages(ctkit.__path__, "ctkit."), None]:
        name = "ctkit" if info is None else info.name
        if info is not None and (not info.ispkg or "._" in name or name.endswith("__main__")):
            continue
        package = importlib.import_module(name)
        exported |= {id(getattr(package, n)) for n in getattr(package, "__all__", ())}
    for info in pkgutil.walk_packages(ctkit.__path__, "ctkit."):
        if any(part.startswith("_") for part in info.name.split(".")) or info.name in MOVED:
            continue  # private and deprecated modules, and __main__ (it would run the CLI)
        module = importlib.import_module(info.name)
        public = getattr(module, "__all__", None)  # a module's __all__ is its public API
        for name, obj in vars(module).items():
            if name.startswith("_") or not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            if public is not None and name not in public and id(obj) not in exported:
                continue
            if getattr(obj, "__module__", None) != info.name:
                continue  # imported here; documented where it is defined
            if f"{info.name}.{name}" not in documented:
                _LOGGER.warning(
                    "%s.%s is public but not in the API reference (add its module to docs/api/)",
                    info.name,
                    name,
                    type="ctkit",
                    subtype="coverage",
                )


def _public_modules() -> list[str]:
    """The names of ctkit and its public modules (no ``_private`` part, no ``__main__``).

    The deprecated module paths of ``ctkit._deprecated.MOVED`` are left out unimported
    (importing one warns); their names are checked where they live now.
    """
    import importlib
    import pkgutil

    try:
        moved = set(getattr(importlib.import_module("ctkit._deprecated"), "MOVED", ()))
    except ImportError:
        moved = set()
    names = [info.name for info in pkgutil.walk_packages(ctkit.__path__, "ctkit.")]
    public = (n for n in names if not any(p.startswith("_") for p in n.split(".")))
    return ["ctkit", *(n for n in public if n not in moved)]


def _check_exports(app: Sphinx, env: object) -> None:
    """Warn about every name of a public ``__all__`` the reference misses, and every duplicate.

    A name is documented when the reference has an object of that name that is the very same
    Python object: a class or function where it is defined, a constant or type alias by a
    docstring (or ``#:`` comment) where it is assigned, or an ``autodata`` in docs/api/. An
    object documented under two names (a re-export listed in two automodules) is refused: the
    source view would link one module's code to the other's anchors.
    """
    import importlib
    import inspect

    objects = env.get_domain("py").objects  # type: ignore[attr-defined]
    by_short: dict[str, list[str]] = {}
    for full in objects:
        by_short.setdefault(full.rsplit(".", 1)[-1], []).append(full)
    for module_name in _public_modules():
        module = importlib.import_module(module_name)
        if (module.__doc__ or "").startswith("Deprecated"):
            continue  # a deprecated module path: its names are checked where they now live
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if inspect.ismodule(obj):
                continue
            found = [f for f in by_short.get(name, ()) if (_lookup(f) or (None,))[0] is obj]
            if not found:
                _LOGGER.warning(
                    "%s.%s is in __all__ but not in the API reference (give it a docstring where "
                    "it is assigned, or an autodata in docs/api/)",
                    module_name,
                    name,
                    type="ctkit",
                    subtype="coverage",
                )
    seen: dict[int, str] = {}
    for full, entry in sorted(objects.items()):
        if entry.objtype not in ("class", "exception", "function") or entry.aliased:
            continue
        looked = _lookup(full)
        if looked is None:
            continue
        if id(looked[0]) in seen:
            _LOGGER.warning(
                "%s is documented twice, as %s and %s: document it once, where it is defined "
                "(an :exclude-members: on the other automodule in docs/api/)",
                _canonical(*looked),
                seen[id(looked[0])],
                full,
                type="ctkit",
                subtype="duplicate",
            )
        seen[id(looked[0])] = full


def _check_site(app: Sphinx, exc: Exception | None) -> None:
    """Check the built HTML: every local link and anchor resolves, and nothing loads remotely.

    Each ``href="page.html#anchor"`` between the site's pages (the source view's links to the
    API included) must name an existing page and an ``id`` on it; a ``<script>``, stylesheet or
    image from another host would leave the site broken offline.
    """
    import posixpath
    from html.parser import HTMLParser
    from urllib.parse import unquote, urlsplit

    if exc is not None or app.builder.format != "html":
        return

    class Page(HTMLParser):
        def __init__(self) -> None:
            super().__init__()
            self.ids: set[str] = set()
            self.links: list[str] = []
            self.remote: list[str] = []

        def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
            values = {key: value or "" for key, value in attrs}
            self.ids.update(values[key] for key in ("id", "name") if values.get(key))
            if tag == "a" and "href" in values:
                self.links.append(values["href"])
            loaded = values.get("src") if tag in ("script", "img") else None
            if tag == "link" and "stylesheet" in values.get("rel", ""):
                loaded = values.get("href")
            if loaded and (urlsplit(loaded).scheme or loaded.startswith("//")):
                self.remote.append(f"<{tag}> {loaded}")

    root = Path(app.outdir)
    pages: dict[str, Page] = {}
    for path in sorted(root.rglob("*.html")):
        page = Page()
        page.feed(path.read_text(encoding="utf-8"))
        pages[path.relative_to(root).as_posix()] = page
    for name, page in pages.items():
        for loaded in page.remote:
            _LOGGER.warning(
                "%s loads %s from another host: the site must work offline",
                name,
                loaded,
                type="ctkit",
                subtype="offline",
            )
        for href in page.links:
            url = urlsplit(href)
            if url.scheme or url.netloc or not (url.path or url.fragment):
                continue  # an external link (not checked offline), or "#"
            target = posixpath.normpath(posixpath.join(posixpath.dirname(name), unquote(url.path)))
            target = target if url.path else name
            if target not in pages:
                if not (root / target).exists():
                    _LOGGER.warning(
                        "%s links to %s, which is not in the site",
                        name,
                        href,
                        type="ctkit",
                        subtype="link",
                    )
                continue
            if url.fragment and unquote(url.fragment) not in pages[target].ids:
                _LOGGER.warning(
                    "%s links to %s, but %s has no anchor %r",
                    name,
                    href,
                    target,
                    unquote(url.fragment),
                    type="ctkit",
                    subtype="anchor",
                )


def _alias_name(self: object) -> str:
    return str(self.name)  # type: ignore[attr-defined]


def setup(app: Sphinx) -> None:
    """Register the docstring hooks, the re-export resolver and the checks of the reference."""
    from sphinx.util.inspect import TypeAliasForwardRef

    # Sphinx writes an alias of autodoc_type_aliases inside a union (``ArrayLike | None``) by the
    # repr of its placeholder, ``TypeAliasForwardRef('ArrayLike')``: print the alias's name.
    TypeAliasForwardRef.__repr__ = _alias_name  # type: ignore[method-assign,assignment]
    app.connect("missing-reference", _resolve_reexport)
    app.connect("env-check-consistency", _check_coverage)
    app.connect("env-check-consistency", _check_exports)
    app.connect("build-finished", _check_site)
    app.connect("autodoc-process-docstring", _drop_type_docstring, priority=400)  # before napoleon
    app.connect("autodoc-process-docstring", _require_docstring)
    app.connect("autodoc-process-docstring", _escape_bars)
    app.connect("autodoc-process-docstring", _prose_not_type)
