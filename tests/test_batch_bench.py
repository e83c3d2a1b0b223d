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

from ctkit.sim import compiled

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_batch.py"
HAS_DASK = importlib.util.find_spec("distributed") is not None  # the optional extra ctkit[dask]
KERNEL = compiled.kernel_status()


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
        assert row["engine"] in ("compiled", "python")


def test_every_row_is_measured_against_the_dynamics_floor(run: tuple[str, dict[str, Any]]) -> None:
    report = run[1]
    assert report["kernel"]["available"] is KERNEL.available
    floor = report["dynamics_floor_us"]
    if not KERNEL.available:
        assert floor is None
        assert all(row["floor_us"] is None for row in report["curve"])
        assert all(row["floor_ratio"] is None for row in report["curve"])
        assert report["targets"]["floor"] == []
        return
    assert len(report["dynamics_floor_samples_us"]) == report["settings"]["repeats"]
    assert math.isfinite(floor)
    assert floor > 0
    for row in report["curve"]:
        # the floor per scenario-step: one ABA + RNEA pair, shared by the threads
        assert row["floor_us"] == pytest.approx(floor / row["threads"])
        assert math.isfinite(row["floor_ratio"])
        assert row["floor_ratio"] > 0
        assert row["floor_ratio"] == pytest.approx(row["median_us"] / row["floor_us"])
    if report["engine"]["mode"] != "python":
        # every run of this benchmark is one the compiled kernel implements
        assert report["engine"]["serial"] == "compiled"
        assert report["engine"]["batch"] == ["compiled"]
        assert {row["engine"] for row in report["curve"]} == {"compiled"}


def test_the_floor_target_is_b256_on_the_most_threads_shared_and_per_scenario(
    run: tuple[str, dict[str, Any]],
) -> None:
    report = run[1]
    if not KERNEL.available:
        pytest.skip("no floor without the compiled kernel")
    found = report["targets"]["floor"]
    assert sorted(t["distinct_plants"] for t in found) == [False, True]
    rows = {(r["batch"], r["threads"], r["distinct_plants"]): r for r in report["curve"]}
    for target in found:
        assert (target["batch"], target["threads"], target["limit"]) == (256, 2, 1.2)
        row = rows[256, 2, target["distinct_plants"]]
        assert target["value"] == row["floor_ratio"]
        assert target["floor_us"] == row["floor_us"]
        assert target["met"] is None  # a quick run judges nothing
    assert report["targets"]["absolute_us"] == 2.5
    assert "<= 1.2x the floor on 2 threads" in run[0]


def test_table_and_target_line_are_printed(run: tuple[str, dict[str, Any]]) -> None:
    out = run[0]
    assert "µs/scenario-step" in out
    assert "target at B = 256" in out
    assert "x floor" in out
    assert "compiled kernel: " in out
    assert "load average" in out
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


def _row(threads: int, distinct: bool, median: float, floor: float | None) -> Any:
    from ctkit.benchmark.lockstep import Row

    return Row(
        batch=256,
        threads=threads,
        distinct_plants=distinct,
        median_us=median,
        iqr_us=0.1,
        best_us=median,
        cpu_median_us=median,
        speedup=4.0,
        scenario_steps_per_s=1e6 / median,
        max_abs_difference_q=0.0,
        engine="compiled" if floor is not None else "python",
        floor_us=None if floor is None else floor / threads,
        floor_ratio=None if floor is None else median / (floor / threads),
    )


def test_a_full_run_judges_the_floor_target_on_the_most_threads() -> None:
    from ctkit.benchmark.lockstep import floor_targets, table

    rows = [_row(1, False, 3.0, 2.5), _row(2, False, 1.4, 2.5), _row(2, True, 2.0, 2.5)]
    found = floor_targets(rows)
    assert [(t.row.threads, t.row.distinct_plants, t.met) for t in found] == [
        (2, False, True),  # 1.4 / 1.25 = 1.12
        (2, True, False),  # 2.0 / 1.25 = 1.6
    ]
    text = table(4.0, rows)
    assert "one shared plant 1.12x (met), a plant per scenario 1.60x (not met)" in text
    assert "median 1.400 (met)" in text  # the absolute 2.5 µs line, kept


def test_without_the_kernel_the_floor_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    from ctkit.benchmark.lockstep import dynamics_floor_us, floor_targets, table

    monkeypatch.setattr(compiled, "kernel_status", lambda: compiled.KernelStatus(False, "no gcc"))
    assert dynamics_floor_us() is None
    rows = [_row(2, False, 3.0, None), _row(2, True, 3.5, None)]
    assert floor_targets(rows) == []
    text = table(4.0, rows)
    assert text.splitlines()[0] == "compiled kernel: not available (no gcc)"
    assert "dynamics floor (ABA + RNEA, C++, one thread): n/a" in text
    assert "the dynamics floor: not measured, compiled kernel not available (no gcc)" in text
    assert all(line.split()[8:10] == ["n/a", "n/a"] for line in text.splitlines()[3:5])
