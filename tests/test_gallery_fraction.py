"""The engine recorder (ctkit.sim.engine_log) and the gallery's kernel fraction
(ctkit.benchmark.gallery): which runs take the kernel, and why the others do not."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.benchmark import gallery
from ctkit.controllers import ComputedTorque
from ctkit.sim import compiled, engine_log
from ctkit.trajectory import Sinusoid

KERNEL = compiled.kernel_status()
needs_kernel = pytest.mark.skipif(not KERNEL.available, reason=f"no kernel: {KERNEL.reason}")
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def arm() -> ctkit.RobotModel:
    return ctkit.load_robot("planar2dof")


def _run(arm: ctkit.RobotModel, **options: Any) -> ctkit.SimulationResult:
    reference = Sinusoid(0.1, np.pi, offset=arm.home())
    return ctkit.simulate(arm, ComputedTorque(arm, 100.0, 20.0), reference, 0.01, **options)


@needs_kernel
def test_a_kernel_run_and_a_callback_run_are_recorded(arm: ctkit.RobotModel) -> None:
    with engine_log.recording() as log:
        fast = _run(arm)
        slow = _run(arm, callback=lambda t, q, v: None)
    assert (fast.engine, slow.engine) == ("compiled", "python")
    assert [(r.engine, r.reason) for r in log.records] == [
        ("compiled", None),
        ("python", "a per-sample callback"),
    ]
    assert [r.controller for r in log.records] == ["ComputedTorque"] * 2
    assert (log.runs, log.on_kernel, log.fraction) == (2, 1, 0.5)
    assert log.reasons() == {"a per-sample callback": 1}


def test_the_recorded_engine_is_the_result_s(arm: ctkit.RobotModel) -> None:
    """Every record says the path its result took, with or without the kernel."""
    with engine_log.recording() as log:
        results = [_run(arm), _run(arm, callback=lambda t, q, v: None)]
        with compiled.engine("python"):
            results.append(_run(arm))
    assert [r.engine for r in log.records] == [result.engine for result in results]
    assert log.records[2].reason == engine_log.PYTHON_FORCED
    for record in log.records:
        assert (record.reason is None) == (record.engine == "compiled")


def test_a_batch_is_one_record_and_nothing_is_recorded_outside(arm: ctkit.RobotModel) -> None:
    reference = Sinusoid(0.1, np.pi, offset=arm.home())
    controllers = [ComputedTorque(arm, 100.0, 20.0) for _ in range(3)]
    with engine_log.recording() as outer:
        with engine_log.recording() as inner:
            results = ctkit.simulate_batch(arm, controllers, reference, 0.01)
        _run(arm)
    assert [r.scenarios for r in inner.records] == [3]
    assert inner.records[0].engine == results[0].engine
    assert [r.scenarios for r in outer.records] == [3, 1]  # nested recordings both see a run
    _run(arm)
    assert outer.runs == 2  # (closed)


def test_a_run_sent_back_to_python_after_select_is_amended() -> None:
    """``plan`` may still refuse a run ``select`` gave the kernel: its record says so."""
    specs: Any = [SimpleNamespace(controller=object())]
    other: Any = [SimpleNamespace(controller=object())]
    with engine_log.recording() as log:
        engine_log.note(specs, None)
        engine_log.fell_back(other, "not this run")  # another run's: nothing changes
        assert log.records[0].engine == "compiled"
        engine_log.fell_back(specs, "the law is not whole")
    assert [(r.engine, r.reason) for r in log.records] == [("python", "the law is not whole")]
    assert log.fraction == 0.0
    assert engine_log.EngineLog().fraction is None


def test_the_gallery_is_make_gallery_s_list() -> None:
    spec = importlib.util.spec_from_file_location("make_gallery", ROOT / "docs" / "make_gallery.py")
    if spec is None or spec.loader is None or importlib.util.find_spec("PIL") is None:
        pytest.skip("docs/make_gallery.py needs PIL")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert gallery.gallery_examples(ROOT / "examples") == module.examples()
    assert gallery.EXAMPLES == ROOT / "examples"


EXAMPLE = """
import sys

import numpy as np
from _shared import DURATION

import ctkit
from ctkit.controllers import ComputedTorque
from ctkit.trajectory import Sinusoid

if "--quick" not in sys.argv or "--out" not in sys.argv:
    raise SystemExit("expected --quick --out DIR")
arm = ctkit.load_robot("planar2dof")
reference = Sinusoid(0.1, np.pi, offset=arm.home())
ctkit.simulate(arm, ComputedTorque(arm, 100.0, 20.0), reference, DURATION)
ctkit.simulate(
    arm, ComputedTorque(arm, 100.0, 20.0), reference, DURATION, callback=lambda t, q, v: None
)
"""


def _examples(folder: Path, last: str = "") -> None:
    (folder / "_shared.py").write_text("DURATION = 0.01\n")  # (not an example: imported)
    (folder / "two_runs.py").write_text(EXAMPLE + last)


def test_record_example_keeps_the_runs_before_a_failure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """In this interpreter: the records so far, the exit status, argv and sys.path restored."""
    _examples(tmp_path, last="raise SystemExit('no such robot')\n")
    argv, search = list(sys.argv), list(sys.path)
    out = tmp_path / "records.json"
    assert gallery.record_example(tmp_path / "two_runs.py", out, quick=True) == 1
    assert (sys.argv, sys.path) == (argv, search)
    assert "no such robot" in capsys.readouterr().err
    records = json.loads(out.read_text(encoding="utf-8"))
    assert len(records) == 2
    assert records[1]["reason"] == "a per-sample callback"
    assert records[0]["engine"] == ("compiled" if KERNEL.available else "python")


def test_bench_gallery_counts_an_example_s_runs(tmp_path: Path) -> None:
    """The example in its own interpreter, quick: two runs, one with a callback."""
    _examples(tmp_path)
    assert [p.name for p in gallery.gallery_examples(tmp_path)] == ["two_runs.py"]
    lines: list[str] = []
    rows = gallery.bench_gallery(folder=tmp_path, echo=lines.append)
    assert [row.example for row in rows] == ["two_runs"]
    two = rows[0]
    assert two.error == ""
    assert len(two.records) == 2
    assert two.reasons()["a per-sample callback"] == 1
    assert two.on_kernel == (1 if KERNEL.available else 0)
    assert gallery.kernel_fraction(rows) == two.on_kernel / 2
    assert gallery.kernel_fraction([]) is None
    table = gallery.gallery_table(rows)
    assert f"kernel fraction: {two.on_kernel} of 2 runs" in table
    assert "1x a per-sample callback" in table
    assert len(lines) == 1
    with pytest.raises(ValueError, match="not an example of the gallery"):
        gallery.bench_gallery(["nope"], folder=tmp_path)
