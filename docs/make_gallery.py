"""Build the example gallery: run every example, keep its figures, write ``docs/gallery.md``.

Run: ``.venv/bin/python docs/make_gallery.py [--quick] [EXAMPLE ...]`` (``make gallery``). Each
example in ``examples/`` runs in its own interpreter with ``--out`` pointing at a scratch folder;
its figures are shrunk to at most ``WIDTH`` pixels wide and stored as
``docs/gallery/<example>/<figure>.png``, and the page lists each example with the first paragraph
of its docstring, how to run it, and its figures. The images are committed, so ``make docs`` needs
no simulation; ``tests/test_docs.py`` checks that every example has its entry and its figures.
"""

from __future__ import annotations

import argparse
import ast
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
GALLERY = ROOT / "docs" / "gallery"
PAGE = ROOT / "docs" / "gallery.md"
WIDTH = 800
# how the page says to run an example: with the interpreter of the environment `make demo` makes
# (the system Python has no ctkit)
RUN = ".venv/bin/python"


def examples() -> list[Path]:
    """The runnable examples (files whose name does not start with an underscore)."""
    return sorted(p for p in EXAMPLES.glob("*.py") if not p.name.startswith("_"))


def summary(path: Path) -> str:
    """The first paragraph of an example's module docstring, on one line."""
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    return " ".join(doc.split("\n\n", 1)[0].split())


def run(path: Path, quick: bool) -> float:
    """Run one example into a scratch folder and keep its figures; returns the wall time [s]."""
    with tempfile.TemporaryDirectory() as scratch:
        command = [sys.executable, str(path), "--out", scratch, *(["--quick"] if quick else [])]
        start = time.perf_counter()
        subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        elapsed = time.perf_counter() - start
        target = GALLERY / path.stem
        shutil.rmtree(target, ignore_errors=True)
        target.mkdir(parents=True)
        for figure in sorted(Path(scratch).rglob("*.png")):
            with Image.open(figure) as image:
                if image.width > WIDTH:
                    height = round(image.height * WIDTH / image.width)
                    image = image.resize((WIDTH, height), Image.Resampling.LANCZOS)
                image.convert("RGB").quantize(colors=128).save(target / figure.name, optimize=True)
    return elapsed


def write_page() -> None:
    """Write ``docs/gallery.md`` from the examples and the stored figures."""
    lines = [
        "# Example gallery",
        "",
        "Every script in `examples/` with the figures it draws (regenerate them with",
        "`make gallery`). Run one from the top folder of the clone, after `make demo` has made",
        "the environment `.venv`: `.venv/bin/python examples/NAME.py`. `--quick` shortens its",
        "runs (the test suite runs every example that way) and `--out DIR` chooses where its",
        "figures and results go. Each prints its metrics as a table. The lab report whose",
        "chapters the `lab_*` examples rerun is described in [references](references.md).",
        "",
    ]
    for path in examples():
        lines += [f"## {path.stem}", "", summary(path), "", f"`{RUN} examples/{path.name}`", ""]
        for figure in sorted((GALLERY / path.stem).glob("*.png")):
            caption = figure.stem.replace("_", " ")
            lines += [f"![{caption}](gallery/{path.stem}/{figure.name})", ""]
    PAGE.write_text("\n".join(lines))


def main() -> None:
    """Run the chosen examples (all by default), then rewrite the page."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0])
    parser.add_argument("--quick", action="store_true", help="the examples' short runs")
    parser.add_argument("names", nargs="*", help="example names (default: all)")
    args = parser.parse_args()
    chosen = [p for p in examples() if not args.names or p.stem in args.names]
    for path in chosen:
        print(f"{path.stem}: {run(path, args.quick):.1f} s", flush=True)
    write_page()


if __name__ == "__main__":
    main()
