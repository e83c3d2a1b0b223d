"""The benchmark script runs in quick mode and writes a well-formed report; speed is not tested."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import math
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_dynamics.py"
ROBOTS = ("planar2dof", "ur5", "panda")
QUANTITIES = (
    "mass_matrix",
    "nonlinear_effects",
    "gravity",
    "coriolis_matrix",
    "inverse_dynamics",
    "forward_dynamics",
    "frame_jacobian",
    "frame_jacobian_dot",
)
INTEGRATORS = ("euler", "rk4")
MACHINE_KEYS = ("platform", "cpu_count", "python", "numpy", "pin")


@pytest.fixture(scope="module")
def bench() -> Any:
    spec = importlib.util.spec_from_file_location("bench_dynamics", SCRIPT)
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while it executes
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        del sys.modules[spec.name]


@pytest.fixture(scope="module")
def run(bench: ModuleType, tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict[str, Any]]:
    path = tmp_path_factory.mktemp("bench") / "b.json"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert bench.main(["--quick", "--json", str(path)]) == 0
    return out.getvalue(), json.loads(path.read_text(encoding="utf-8"))


def assert_side(side: dict[str, Any], rate: str) -> None:
    median, iqr = side["median_us"], side["iqr_us"]
    assert math.isfinite(median)
    assert median > 0
    assert math.isfinite(iqr)
    assert iqr >= 0
    assert side[rate] == pytest.approx(1e6 / median)


def assert_comparison(row: dict[str, Any], rate: str) -> None:
    assert_side(row["ctkit"], rate)
    assert_side(row["raw"], rate)
    assert row["ratio"] == pytest.approx(row["ctkit"]["median_us"] / row["raw"]["median_us"])
    assert row["calls_per_repeat"] >= 1
    assert row["repeats"] >= 2


def test_report_records_the_machine_and_settings(run: tuple[str, dict[str, Any]]) -> None:
    report = run[1]
    for key in MACHINE_KEYS:
        assert report["machine"][key], key
    assert report["settings"]["quick"] is True


def test_every_quantity_is_timed_on_every_robot(run: tuple[str, dict[str, Any]]) -> None:
    rows = run[1]["per_call"]
    timed = [(row["robot"], row["quantity"]) for row in rows]
    assert sorted(timed) == sorted((robot, q) for robot in ROBOTS for q in QUANTITIES)


def test_per_call_rows_are_well_formed(run: tuple[str, dict[str, Any]]) -> None:
    for row in run[1]["per_call"]:
        assert_comparison(row, "calls_per_s")
        # ctkit and the raw call compute the same thing
        assert row["max_abs_difference"] <= 1e-9, row


def test_closed_loop_rows_cover_euler_and_rk4_on_every_robot(
    run: tuple[str, dict[str, Any]],
) -> None:
    rows = run[1]["closed_loop"]
    assert sorted((row["robot"], row["integrator"]) for row in rows) == sorted(
        (robot, integrator) for robot in ROBOTS for integrator in INTEGRATORS
    )
    for row in rows:
        assert_comparison(row, "steps_per_s")
        assert row["steps"] >= 1
        # the minimal loop follows the same trajectory as ctkit.simulate
        for name, difference in row["max_abs_difference"].items():
            assert difference <= 1e-9, (row["robot"], row["integrator"], name)


def test_tables_are_printed(run: tuple[str, dict[str, Any]]) -> None:
    out = run[0]
    assert "Per call" in out
    assert "Closed loop" in out
    for name in (*ROBOTS, *QUANTITIES, *INTEGRATORS):
        assert name in out


def test_robot_with_nq_not_nv_is_refused(bench: ModuleType) -> None:
    err = io.StringIO()
    with pytest.raises(SystemExit) as exit_info, contextlib.redirect_stderr(err):
        bench.main(["--quick", "--robot", "kinova"])
    assert exit_info.value.code == 2
    assert "nq = 9 != nv = 6" in err.getvalue()
