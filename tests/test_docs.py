"""Documentation that cannot drift: each code block runs on its own, each example is in the gallery.

Each ```python block of README.md and of the pages under docs/ is run in a fresh interpreter, in an
empty folder, as a reader would paste it: a block that needs an earlier one's names fails here.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import os
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
PAGES = [p for p in PAGES if "_build" not in p.parts]
BLOCK = re.compile(r"^```python\n(.*?)^```", flags=re.DOTALL | re.MULTILINE)


def _blocks() -> list[tuple[str, str]]:
    found = []
    for page in PAGES:
        for i, match in enumerate(BLOCK.finditer(page.read_text())):
            line = page.read_text().count("\n", 0, match.start()) + 1
            found.append((f"{page.relative_to(ROOT)}:{line}#{i}", match.group(1)))
    return found


BLOCKS = _blocks()


def test_the_documentation_has_code_blocks() -> None:
    assert len(BLOCKS) >= 8
    assert any(name.startswith("README.md") for name, _ in BLOCKS)


@pytest.mark.parametrize("code", [code for _, code in BLOCKS], ids=[name for name, _ in BLOCKS])
def test_code_block_runs_on_its_own(code: str, tmp_path: Path) -> None:
    ast.parse(code)  # a syntax error is reported as such, not as a failed run
    env = {**os.environ, "CTKIT_PROGRESS": "0", "MPLBACKEND": "Agg"}
    run = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, f"the block failed on its own:\n{run.stderr[-3000:]}"


def test_the_docs_render_their_formulas_offline() -> None:
    """No MathJax from a CDN: docs/mathsvg.py draws each formula as an SVG at build time.

    Every formula of the pages (``$$...$$`` blocks and ``$...$`` outside code) renders through
    the build's own function, glyphs as paths (no font, no script, nothing remote); one that
    mathtext cannot read fails here as it fails the build.
    """
    import importlib.util

    conf = (ROOT / "docs" / "conf.py").read_text()
    assert 'html_math_renderer = "mathsvg"' in conf
    assert "sphinx.ext.mathjax" not in conf
    assert "mathjax_path" not in conf
    spec = importlib.util.spec_from_file_location("mathsvg", ROOT / "docs" / "mathsvg.py")
    assert spec is not None
    assert spec.loader is not None
    mathsvg = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mathsvg)

    display = re.compile(r"^\$\$\n(.*?)\n\$\$", flags=re.DOTALL | re.MULTILINE)
    inline = re.compile(r"(?<![\\$\w])\$(?=\S)([^$\n]+?)(?<=\S)\$(?![\w$])")
    formulas = []
    for page in PAGES:
        prose = re.sub(r"^```.*?^```|`[^`\n]*`", "", page.read_text(), flags=re.S | re.M)
        formulas += [m.group(1) for m in display.finditer(prose)]
        formulas += [m.group(1) for m in inline.finditer(display.sub("", prose))]
    assert any(r"\ddot q" in f for f in formulas), "the simulation guide's plant equation"
    drawn = set()
    for tex in formulas:
        svg, depth = mathsvg.render_svg(tex)
        assert svg.startswith(b"<?xml"), tex
        assert b"<path" in svg, tex  # the glyphs, drawn
        for absent in (b"<text", b"<script", b"<image", b"http:", b"https:"):
            assert absent not in svg.replace(b"http://www.w3.org/", b""), (tex, absent)
        assert depth >= 0.0
        drawn.add(svg)
    assert len(drawn) == len(set(formulas)), "two different formulas drew the same image"
    with pytest.raises(ValueError, match="Unknown symbol"):  # the build warns, -W fails
        mathsvg.render_svg(r"\begin{aligned} x &= 1 \end{aligned}")


def test_every_example_is_in_the_gallery() -> None:
    page = (ROOT / "docs" / "gallery.md").read_text()
    for example in sorted((ROOT / "examples").glob("[!_]*.py")):
        assert f"## {example.stem}\n" in page, f"{example.name} has no gallery entry"
        figures = sorted((ROOT / "docs" / "gallery" / example.stem).glob("*.png"))
        assert figures, f"{example.name} has no figure in docs/gallery/ (run make gallery)"
        for figure in figures:
            assert f"(gallery/{example.stem}/{figure.name})" in page


AUTOMODULE = re.compile(r"^\.\. automodule:: (\S+)\n((?:[ \t]+:.*\n)*)", flags=re.MULTILINE)


def _documented_modules() -> dict[str, set[str] | None]:
    """Each module docs/api documents, with the members it shows (``None``: all public ones)."""
    found: dict[str, set[str] | None] = {}
    for page in sorted((ROOT / "docs" / "api").glob("*.md")):
        for match in AUTOMODULE.finditer(page.read_text()):
            options = match.group(2)
            listed = re.search(r":members:[ \t]*(\S.*)", options)
            if listed:
                found[match.group(1)] = {name.strip() for name in listed.group(1).split(",")}
            else:
                found[match.group(1)] = set() if ":no-members:" in options else None
    return found


def _defines(module: ModuleType, name: str) -> tuple[bool, bool]:
    """Whether ``module`` assigns ``name`` at top level, and with a docstring right after it."""
    body = ast.parse(inspect.getsource(module)).body
    for node, after in zip(body, [*body[1:], None], strict=True):
        targets = node.targets if isinstance(node, ast.Assign) else []
        if isinstance(node, ast.AnnAssign):
            targets = [node.target]
        if any(isinstance(target, ast.Name) and target.id == name for target in targets):
            documented = (
                isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)
            )
            return True, documented
    return False, False


def _home(package: ModuleType, name: str, obj: object) -> tuple[str, bool]:
    """The module that defines a public name of ``package``, and whether it documents it there."""
    if inspect.isclass(obj) or inspect.isfunction(obj):
        return obj.__module__, bool(inspect.getdoc(obj))
    candidates = [
        package,
        *(
            m
            for n, m in sorted(sys.modules.items())
            if n.startswith(package.__name__ + ".") and m is not None
        ),
    ]
    for module in candidates:
        if vars(module).get(name) is obj:
            defined, documented = _defines(module, name)
            if defined:
                return module.__name__, documented
    return "?", False


def _subpackages() -> list[str]:
    return sorted(f"ctkit.{p.parent.name}" for p in (ROOT / "ctkit").glob("*/__init__.py"))


def test_every_subpackage_has_all_and_each_name_is_documented() -> None:
    documented = _documented_modules()
    assert "ctkit.taskspace.task" in documented
    assert documented["ctkit.formats"] == {"detect_format", "read_robot_file"}
    assert {"ctkit.sim", "ctkit.taskspace", "ctkit.identification"} <= set(_subpackages())
    missing = []
    for name in _subpackages():
        package = importlib.import_module(name)
        assert "__all__" in vars(package), f"{name} has no __all__"
        for public in package.__all__:
            assert hasattr(package, public), f"{name}.__all__ names {public}, which it lacks"
            home, has_doc = _home(package, public, getattr(package, public))
            shown = documented.get(home, set())
            in_home = getattr(importlib.import_module(home), "__all__", None) if home != "?" else []
            listed = (public in in_home) if in_home is not None else not public.startswith("_")
            if not (has_doc and ((shown is None and listed) or (shown and public in shown))):
                missing.append(f"{name}.{public} (defined in {home})")
    assert not missing, f"public names the API reference (docs/api) does not document: {missing}"
