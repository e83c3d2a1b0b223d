"""The gallery's kernel fraction: which of the example gallery's runs take the compiled kernel.

Usage::

    ctkit bench --gallery [--quick]    # DIR/bench_gallery.json
    python -m ctkit.benchmark.gallery [--full] [--examples DIR] [--json PATH] [NAME ...]

Every example of the gallery (each ``examples/*.py`` whose name does not start with an
underscore, as ``docs/make_gallery.py`` lists them) runs in its own interpreter, in its quick
mode (``--quick --out`` a scratch folder, as the test suite runs it; ``--full`` for the gallery's
own runs), under :func:`ctkit.sim.engine_log.recording`; the recorder writes every
:func:`ctkit.simulate` and :func:`ctkit.simulate_batch` run's engine and, when Python, the
reason. Printed per example: its runs, those on the kernel, the reasons of the others; and the
fraction of all runs on the kernel (the issue's target: every run without a Python callback).
A run of ``simulate_batch`` counts once, whatever its number of scenarios.
"""

from __future__ import annotations

import argparse
import json
import os
import runpy
import subprocess
import sys
import tempfile
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ctkit.sim.engine_log import EngineRecord, recording

__all__ = [
    "EXAMPLES",
    "ExampleRuns",
    "bench_gallery",
    "gallery_examples",
    "gallery_table",
    "kernel_fraction",
    "main",
    "record_example",
]


def _examples_folder() -> Path:
    """The source tree's examples, else those of the working directory.

    The source tree's when ctkit is installed editable; ``./examples`` when an installed ctkit
    runs from a clone (``make test``, CI).
    """
    source = Path(__file__).resolve().parents[2] / "examples"
    return source if (source / "_common.py").is_file() else Path.cwd() / "examples"


EXAMPLES = _examples_folder()
"""The gallery's examples: the source tree's, else ``./examples`` (``--examples`` sets another)."""
TIMEOUT_S = 900.0
"""The longest one example may run [s]."""


def gallery_examples(folder: str | os.PathLike[str] = EXAMPLES) -> list[Path]:
    """The gallery's examples: ``folder``'s ``*.py`` not starting with ``_``, sorted by name.

    The rule of ``docs/make_gallery.py``'s ``examples()`` (``_common.py`` and the other
    underscore modules are the examples' shared code).
    """
    return sorted(p for p in Path(folder).glob("*.py") if not p.name.startswith("_"))


@dataclass(frozen=True)
class ExampleRuns:
    """One example's runs.

    Attributes:
        example: the example's name (its file's stem).
        records: its runs' engines, in order.
        error: the end of its error output when it failed (empty when it ran to the end).
    """

    example: str
    records: list[EngineRecord] = field(default_factory=list)
    error: str = ""

    @property
    def on_kernel(self) -> int:
        """The runs that took the compiled kernel."""
        return sum(record.engine == "compiled" for record in self.records)

    def reasons(self) -> Counter[str]:
        """How many of its Python runs each reason sent there."""
        return Counter(r.reason for r in self.records if r.reason is not None)

    def as_dict(self) -> dict[str, Any]:
        """The example as JSON-ready values."""
        return {
            "example": self.example,
            "runs": len(self.records),
            "on_kernel": self.on_kernel,
            "reasons": dict(self.reasons()),
            "records": [record.as_dict() for record in self.records],
            "error": self.error,
        }


def record_example(path: str | os.PathLike[str], out: str | os.PathLike[str], quick: bool) -> int:
    """Run the example ``path`` here as ``__main__`` under a recording; its records into ``out``.

    The example reads ``sys.argv`` as on its command line (``--out`` a scratch folder, and
    ``--quick``) and imports its shared modules from its own folder.

    Returns:
        0, or the example's exit status when it exited non-zero (the records so far are written).
    """
    script = Path(path).resolve()
    status = 0
    argv, search = sys.argv, list(sys.path)
    with tempfile.TemporaryDirectory() as scratch, recording() as log:
        sys.argv = [str(script), "--out", scratch, *(["--quick"] if quick else [])]
        sys.path.insert(0, str(script.parent))
        try:
            runpy.run_path(str(script), run_name="__main__")
        except SystemExit as exit_:
            code = exit_.code
            if code is not None and not isinstance(code, int):
                print(code, file=sys.stderr)  # (as the interpreter prints it)
            status = code if isinstance(code, int) else (0 if code is None else 1)
        finally:
            sys.argv, sys.path[:] = argv, search
            Path(out).write_text(
                json.dumps([record.as_dict() for record in log.records]), encoding="utf-8"
            )
    return status


def _run_example(path: Path, quick: bool) -> ExampleRuns:
    """The example in its own interpreter (:func:`record_example`), its records read back."""
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "records.json"
        command = [
            sys.executable,
            "-c",
            "import sys; from ctkit.benchmark.gallery import record_example; "
            "sys.exit(record_example(sys.argv[1], sys.argv[2], sys.argv[3] == 'quick'))",
            str(path),
            str(out),
            "quick" if quick else "full",
        ]
        env = {**os.environ, "MPLBACKEND": "Agg"}
        try:
            done = subprocess.run(
                command,
                cwd=scratch,  # (not the clone's root: its ctkit/ would shadow the installed one)
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
                timeout=TIMEOUT_S,
                check=False,
            )
            error = "" if done.returncode == 0 else (done.stderr.strip().splitlines() or ["?"])[-1]
        except subprocess.TimeoutExpired:
            error = f"timed out after {TIMEOUT_S:g} s"
        records = json.loads(out.read_text(encoding="utf-8")) if out.exists() else []
    return ExampleRuns(path.stem, [EngineRecord(**record) for record in records], error)


def bench_gallery(
    names: Sequence[str] = (),
    *,
    quick: bool = True,
    folder: str | os.PathLike[str] = EXAMPLES,
    echo: Any = None,
) -> list[ExampleRuns]:
    """Run the gallery's examples (those named, or all) under the recorder, one at a time.

    Args:
        names: example names (file stems) to run; all of the gallery when empty.
        quick: run each in its quick mode (``--quick``).
        folder: the examples' folder.
        echo: called with each example's line as soon as it ran (``print``, say).

    Raises:
        ValueError: a name is not an example of the gallery.
    """
    found = gallery_examples(folder)
    if names:
        stems = {path.stem: path for path in found}
        unknown = [name for name in names if name not in stems]
        if unknown:
            raise ValueError(
                f"not an example of the gallery in {folder}: {', '.join(unknown)} "
                f"(expected one of {', '.join(stems)})"
            )
        found = [stems[name] for name in names]
    rows = []
    for path in found:
        row = _run_example(path, quick)
        rows.append(row)
        if echo is not None:
            echo(_line(row))
    return rows


def kernel_fraction(rows: Sequence[ExampleRuns]) -> float | None:
    """The runs on the kernel over all runs of ``rows`` (``None`` with no run)."""
    runs = sum(len(row.records) for row in rows)
    return None if runs == 0 else sum(row.on_kernel for row in rows) / runs


def _line(row: ExampleRuns) -> str:
    reasons = "; ".join(f"{count}x {reason}" for reason, count in row.reasons().most_common())
    failed = f"  FAILED: {row.error}" if row.error else ""
    return f"{row.example:<30} {len(row.records):>5} {row.on_kernel:>7}  {reasons}{failed}"


def gallery_table(rows: Sequence[ExampleRuns]) -> str:
    """Per example: runs, on the kernel, the Python runs' reasons; then the fraction."""
    fraction = kernel_fraction(rows)
    runs = sum(len(row.records) for row in rows)
    kernel = sum(row.on_kernel for row in rows)
    share = "n/a" if fraction is None else f"{100 * fraction:.0f} %"
    reasons: Counter[str] = Counter()
    for row in rows:
        reasons.update(row.reasons())
    lines = [
        "The gallery's runs: simulate/simulate_batch calls per example and the engine they took",
        f"{'example':<30} {'runs':>5} {'kernel':>7}  reasons of the Python runs",
        *(_line(row) for row in rows),
        f"kernel fraction: {kernel} of {runs} runs ({share}) in {len(rows)} examples",
    ]
    lines += [f"  {count:>4}x {reason}" for reason, count in reasons.most_common()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the gallery under the recorder, print the table, optionally write JSON."""
    parser = argparse.ArgumentParser(
        prog="python -m ctkit.benchmark.gallery", description=__doc__.splitlines()[0]
    )
    parser.add_argument("names", nargs="*", metavar="NAME", help="examples to run (default all)")
    parser.add_argument("--full", action="store_true", help="the examples' full runs")
    parser.add_argument("--examples", type=Path, default=EXAMPLES, metavar="DIR")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the results here")
    args = parser.parse_args(argv)
    print(f"load average (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{'example':<30} {'runs':>5} {'kernel':>7}  reasons of the Python runs", flush=True)
    rows = bench_gallery(
        args.names,
        quick=not args.full,
        folder=args.examples,
        echo=lambda line: print(line, flush=True),
    )
    print("\n" + gallery_table(rows))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        report = {
            "quick": not args.full,
            "kernel_fraction": kernel_fraction(rows),
            "runs": sum(len(row.records) for row in rows),
            "on_kernel": sum(row.on_kernel for row in rows),
            "examples": [row.as_dict() for row in rows],
        }
        args.json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        print(f"\nwrote {args.json}")
    return 1 if any(row.error for row in rows) else 0


if __name__ == "__main__":
    raise SystemExit(main())
