"""Documentation that cannot drift: each code block runs on its own, each example is in the gallery.

Each ```python block of README.md and of the pages under docs/ is run in a fresh interpreter, in an
empty folder, as a reader would paste it: a block that needs an earlier one's names fails here.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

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


def test_every_example_is_in_the_gallery() -> None:
    page = (ROOT / "docs" / "gallery.md").read_text()
    for example in sorted((ROOT / "examples").glob("[!_]*.py")):
        assert f"## {example.stem}\n" in page, f"{example.name} has no gallery entry"
        figures = sorted((ROOT / "docs" / "gallery" / example.stem).glob("*.png"))
        assert figures, f"{example.name} has no figure in docs/gallery/ (run make gallery)"
        for figure in figures:
            assert f"(gallery/{example.stem}/{figure.name})" in page
