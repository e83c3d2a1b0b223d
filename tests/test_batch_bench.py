"""The batch benchmark runs in quick mode and writes a well-formed curve; speed is not tested."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import math
import sys
from pathlib import Path
from typing import Any

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_batch.py"
HAS_DASK = importlib.util.find_spec("distributed") is not None  # the optional extra ctkit[dask]


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict[str, Any]]:
    spec = importlib.util.spec_from_file_location("bench_batch", SCRIPT)
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while it executes
    path = tmp_path_factory.mktemp("bench") / "batch.json"
    out = io.StringIO()
    try:
        spec.loader.exec_module(module)
        with contextlib.redirect_stdout(out):
            dask = ["--dask"] if HAS_DASK else []
            plot = ["--plot", str(path.with_suffix(".png"))]
            arguments = ["--quick", "--threads", "1", "2", *dask, "--json", str(path), *plot]
            assert module.main(arguments) == 0
    finally:
        del sys.modules[spec.name]
    assert path.with_suffix(".png").read_bytes().startswith(b"\x89PNG")  # the curve's figure
    return out.getvalue(), json.loads(path.read_text(encoding="utf-8"))


def test_curve_covers_every_batch_size_and_thread_count(run: tuple[str, dict[str, Any]]) -> None:
    report = run[1]
    assert report["settings"]["quick"] is True
    keys = sorted((row["batch"], row["threads"], row["distinct_plants"]) for row in report["curve"])
    shared = [(b, t, False) for b in (1, 4, 16, 64, 256) for t in (1, 2)]
    assert keys == sorted([*shared, (256, 1, True), (256, 2, True)])
    for row in report["curve"]:
        assert math.isfinite(row["median_us"])
        assert row["median_us"] > 0
        assert row["iqr_us"] >= 0
        assert 0 < row["best_us"] <= row["median_us"]
        assert row["cpu_median_us"] > 0
        assert row["scenario_steps_per_s"] == pytest.approx(1e6 / row["median_us"])
        assert row["speedup"] == pytest.approx(report["serial_us_per_step"] / row["median_us"])
        # the batch's first scenario is the serial run, to round-off
        assert row["max_abs_difference_q"] <= 1e-9


def test_table_and_target_line_are_printed(run: tuple[str, dict[str, Any]]) -> None:
    out = run[0]
    assert "µs/scenario-step" in out
    assert "target at B = 256" in out
    assert run[1]["machine"]["cpu_count"] >= 1
    # a quick run is a smoke run: no verdict on a target its timings cannot judge
    assert "not met" not in out
    assert "(met)" not in out
    assert "not judged" in out


@pytest.mark.skipif(not HAS_DASK, reason="dask.distributed is not installed")
def test_the_dask_study_runs_and_equals_the_local_one(run: tuple[str, dict[str, Any]]) -> None:
    dask = run[1]["dask"]
    assert (dask["scenarios"], dask["batches"]) == (256, 8)
    assert dask["tables_equal"] == 1.0  # the same rows from Dask and processes as run here
    for key in (
        "local_wall_s",
        "local_one_thread_wall_s",
        "local_two_processes_wall_s",
        "dask_wall_s",
    ):
        assert dask[key] > 0
    assert dask["dask_over_local"] == pytest.approx(dask["dask_wall_s"] / dask["local_wall_s"])
    assert "Dask study (256 scenarios, 8 batches)" in run[0]
