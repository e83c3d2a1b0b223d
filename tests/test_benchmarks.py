"""The benchmark runs in quick mode and writes a well-formed report; speed is never tested."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import ctkit
from ctkit.benchmark import CHAIN_SIZES, DEFAULT_ROBOTS, serial_chain, timing
from ctkit.benchmark.closed_loop import returned_bytes
from ctkit.benchmark.per_call import cases, fastest
from ctkit.benchmark.report import TARGET_QUANTITIES
from ctkit.benchmark.timing import Stats, compare, interleave
from ctkit.cli import main
from ctkit.controllers import ComputedTorque
from ctkit.exceptions import InvalidParameterError
from ctkit.sim import compiled
from ctkit.trajectory import Sinusoid

ROOT = Path(__file__).resolve().parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
QUANTITIES = (
    "mass_matrix",
    "nonlinear_effects",
    "gravity",
    "coriolis_matrix",
    "inverse_dynamics",
    "forward_dynamics",
    "frame_pose",
    "frame_jacobian",
    "frame_jacobian_dot",
    "torque_regressor",
)
RAW_CALLS = {case.quantity: set(case.raw_fns) for case in cases(ctkit.load_robot("planar2dof"))}
INTEGRATORS = ("euler", "rk4")
MACHINE_KEYS = ("platform", "cpu_count", "load_average", "python", "numpy", "pin", "ctkit", "date")
KERNEL = compiled.kernel_status()


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict[str, Any], Path]:
    """``ctkit bench --quick``: every default robot, every chain size, the memory run."""
    out = tmp_path_factory.mktemp("bench")
    completed = subprocess.run(
        [sys.executable, "-m", "ctkit", "bench", "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
        cwd=out,  # the installed ctkit, not the source tree
    )
    assert completed.returncode == 0, completed.stderr
    report = json.loads((out / "bench.json").read_text(encoding="utf-8"))
    return completed.stdout, report, out


def assert_side(side: dict[str, Any], rate: str) -> None:
    median, iqr, fastest = side["median_us"], side["iqr_us"], side["min_us"]
    assert math.isfinite(median)
    assert 0 < fastest <= median
    assert math.isfinite(iqr)
    assert iqr >= 0
    assert side[rate] == pytest.approx(1e6 / median)


def assert_comparison(row: dict[str, Any], rate: str) -> None:
    assert_side(row["ctkit"], rate)
    assert_side(row["raw"], rate)
    assert row["ratio_of_medians"] == pytest.approx(
        row["ctkit"]["median_us"] / row["raw"]["median_us"]
    )
    assert math.isfinite(row["ratio"])
    assert row["ratio"] > 0
    assert row["calls_per_repeat"] >= 1
    assert row["repeats"] >= 2


def test_report_records_the_machine_and_settings(run: tuple[str, dict[str, Any], Path]) -> None:
    report = run[1]
    for key in MACHINE_KEYS:
        assert report["machine"][key], key
    assert report["settings"]["quick"] is True
    assert report["settings"]["robots"] == list(DEFAULT_ROBOTS)
    assert report["settings"]["chain_sizes"] == list(CHAIN_SIZES)
    assert len(report["machine"]["load_average"]) == 3


def test_report_states_the_kernel_status_and_the_engine(
    run: tuple[str, dict[str, Any], Path],
) -> None:
    out, report, _ = run
    kernel = report["kernel"]
    assert kernel["available"] is KERNEL.available
    assert kernel["reason"] == KERNEL.reason
    if KERNEL.available:
        assert kernel["summary"] == (
            f"compiled kernel: available (built against Pinocchio {KERNEL.pinocchio_version})"
        )
    else:
        assert kernel["summary"] == f"compiled kernel: not available ({KERNEL.reason})"
    assert out.startswith(kernel["summary"] + "\n")  # the header
    assert report["engine"]["mode"] == compiled.current_engine()
    assert f"engine: {report['engine']['mode']}" in out.splitlines()[1]
    ran = {row["engine"] for row in report["closed_loop"] + report["closed_loop_scaling"]}
    assert sorted(ran) == report["engine"]["closed_loop"]
    if KERNEL.available and report["engine"]["mode"] != "python":
        assert ran == {"compiled"}  # every benchmark run is one the kernel implements


def test_every_quantity_is_timed_on_every_robot(run: tuple[str, dict[str, Any], Path]) -> None:
    rows = run[1]["per_call"]
    timed = [(row["robot"], row["quantity"]) for row in rows]
    assert sorted(timed) == sorted((robot, q) for robot in DEFAULT_ROBOTS for q in QUANTITIES)
    assert max(row["nv"] for row in rows) >= 30  # a large robot (the Talos humanoid)


def test_scaling_covers_every_quantity_on_chains_of_2_to_64_joints(
    run: tuple[str, dict[str, Any], Path],
) -> None:
    rows = run[1]["scaling"]
    timed = sorted((row["nv"], row["quantity"]) for row in rows)
    assert timed == sorted((n, q) for n in CHAIN_SIZES for q in QUANTITIES)
    assert CHAIN_SIZES[0] == 2
    assert CHAIN_SIZES[-1] == 64


def test_per_call_rows_are_well_formed_and_both_sides_agree(
    run: tuple[str, dict[str, Any], Path],
) -> None:
    for row in run[1]["per_call"] + run[1]["scaling"]:
        assert_comparison(row, "calls_per_s")
        assert row["max_abs_difference"] <= 1e-9, row  # over every raw sequence, timed or not
        assert row["raw_call"] in RAW_CALLS[row["quantity"]], row


def assert_loop_row(row: dict[str, Any]) -> None:
    assert_comparison(row, "steps_per_s")
    assert row["steps"] >= 1
    assert row["engine"] in ("compiled", "python")
    # the minimal Python loop follows the same trajectory as ctkit.simulate
    for name, difference in row["max_abs_difference"].items():
        assert difference <= 1e-9, (row["robot"], row["integrator"], name)
    cpp = row["cpp_loop"]
    if not KERNEL.available:
        assert cpp is None
        return
    assert_side(cpp, "steps_per_s")
    assert math.isfinite(cpp["ratio"])
    assert cpp["ratio"] > 0
    assert cpp["ratio_of_medians"] == pytest.approx(row["ctkit"]["median_us"] / cpp["median_us"])
    # so does the minimal C++ loop, to round-off
    assert sorted(cpp["max_abs_difference"]) == ["q", "tau", "v"]
    for name, difference in cpp["max_abs_difference"].items():
        assert difference <= 1e-9, (row["robot"], row["integrator"], name)


def test_closed_loop_rows_cover_euler_and_rk4_on_every_robot(
    run: tuple[str, dict[str, Any], Path],
) -> None:
    rows = run[1]["closed_loop"]
    assert sorted((row["robot"], row["integrator"]) for row in rows) == sorted(
        (robot, integrator) for robot in DEFAULT_ROBOTS for integrator in INTEGRATORS
    )
    for row in rows:
        assert_loop_row(row)


def test_closed_loop_curve_covers_every_chain_size(
    run: tuple[str, dict[str, Any], Path],
) -> None:
    rows = run[1]["closed_loop_scaling"]
    assert [(row["robot"], row["nv"], row["integrator"]) for row in rows] == [
        (f"chain{n}", n, "euler") for n in CHAIN_SIZES
    ]
    for row in rows:
        assert_loop_row(row)


def test_memory_row_compares_the_peak_with_the_returned_arrays(
    run: tuple[str, dict[str, Any], Path],
) -> None:
    memory = run[1]["memory"]
    assert memory["robot"] == "panda"
    assert memory["samples"] == round(memory["duration_s"] / 1e-3) + 1
    # at least q, v, τ, τ_cmd, references, error, disturbance: 10 arrays (samples, 7) of float64
    assert memory["returned_bytes"] >= 10 * memory["samples"] * 7 * 8
    assert memory["peak_bytes"] > 0
    assert memory["ratio"] == pytest.approx(memory["peak_bytes"] / memory["returned_bytes"])


def test_targets_list_the_issue_targets_with_their_verdict(
    run: tuple[str, dict[str, Any], Path],
) -> None:
    found = {(t["section"], t["name"]): t for t in run[1]["targets"]}
    expected = [("per call", f"{q} ctkit/raw") for q in TARGET_QUANTITIES]
    expected += [("simulate", f"{i} simulate/Python loop") for i in INTEGRATORS]
    if KERNEL.available:
        expected += [("simulate", f"{i} simulate/C++ loop") for i in INTEGRATORS]
    assert sorted(found) == sorted([*expected, ("memory", "0.2 s run peak/returned")])
    per_call = {(row["robot"], row["quantity"]): row["ratio"] for row in run[1]["per_call"]}
    for quantity in TARGET_QUANTITIES:
        target = found["per call", f"{quantity} ctkit/raw"]
        assert target["value"] == per_call["panda", quantity]
        assert target["met"] == (target["value"] <= target["limit"])
    loops = {row["integrator"]: row for row in run[1]["closed_loop"] if row["robot"] == "panda"}
    for integrator in INTEGRATORS:
        target = found["simulate", f"{integrator} simulate/Python loop"]
        assert (target["value"], target["limit"]) == (loops[integrator]["ratio"], 1.3)
        if KERNEL.available:
            target = found["simulate", f"{integrator} simulate/C++ loop"]
            assert target["value"] == loops[integrator]["cpp_loop"]["ratio"]
            assert target["limit"] == 1.5


def test_tables_are_printed_and_the_scaling_plot_written(
    run: tuple[str, dict[str, Any], Path],
) -> None:
    out, _, folder = run
    titles = ("Per call", "Scaling", "Closed loop:", "Closed loop against", "Memory", "Targets")
    for title in titles:
        assert title in out
    for name in (*DEFAULT_ROBOTS, *QUANTITIES, *INTEGRATORS, "chain64", "C++ loop µs", "sim/C++"):
        assert name in out
    for figure in ("bench_scaling.png", "bench_closed_loop_scaling.png"):
        png = (folder / figure).read_bytes()
        assert png.startswith(PNG_MAGIC)
        assert len(png) > 10_000  # a drawn figure, not an empty canvas


def test_benchmark_script_is_the_cli_command(tmp_path: Path) -> None:
    completed = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "bench_dynamics.py"),
            "--quick",
            "--robot",
            "planar2dof",
            "--chains",
            "--no-memory",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
        cwd=tmp_path,
    )
    assert completed.returncode == 0, completed.stderr
    report = json.loads((tmp_path / "bench.json").read_text(encoding="utf-8"))
    assert {row["robot"] for row in report["per_call"]} == {"planar2dof"}
    assert report["scaling"] == []
    assert report["closed_loop_scaling"] == []
    assert report["memory"] is None
    assert not (tmp_path / "bench_scaling.png").exists()
    assert not (tmp_path / "bench_closed_loop_scaling.png").exists()


def test_robot_with_nq_not_nv_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "--quick", "--robot", "kinova", "--out", str(tmp_path)]) == 2
    assert "nq = 9 != nv = 6" in capsys.readouterr().err


# ---------------------------------------------------------------------- building blocks


def test_stats_are_the_median_interquartile_range_and_minimum() -> None:
    stats = Stats.of([5.0, 1.0, 4.0, 2.0, 3.0])
    assert stats.median_us == 3.0
    assert stats.iqr_us == 2.0  # quartiles 2 and 4
    assert stats.min_us == 1.0
    assert stats.as_dict("calls_per_s")["calls_per_s"] == pytest.approx(1e6 / 3.0)


def test_compare_counts_every_call_and_reports_per_unit_times() -> None:
    counts = {"a": 0, "b": 0}

    def side(name: str) -> None:
        counts[name] += 1

    comparison = compare(
        lambda: side("a"), lambda: side("b"), warmup=5, batch_ns=10_000, repeats=4, units=10
    )
    calls = comparison.calls
    assert counts == {"a": 5 + 4 * calls, "b": 5 + 4 * calls}
    assert comparison.repeats == 4
    assert comparison.ratio_of_medians == pytest.approx(
        comparison.ctkit.median_us / comparison.raw.median_us
    )


def test_compare_ratio_is_the_median_of_paired_batch_ratios(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # batches alternate A B A B ...; feed them known durations: pairs (30, 10), (20, 20), (90, 30)
    durations = iter([100, 100, 30, 10, 20, 20, 90, 30])  # two warm-up batches, then R = 3 pairs
    monkeypatch.setattr(timing, "_batch_ns", lambda fn, calls: next(durations))
    comparison = compare(lambda: None, lambda: None, warmup=1, batch_ns=100, repeats=3)
    assert comparison.calls == 1
    assert comparison.ratio == 3.0  # median of 3, 1, 3
    assert comparison.ratio_of_medians == pytest.approx(30.0 / 20.0)
    assert comparison.ctkit.min_us == pytest.approx(0.020)


def test_fastest_picks_the_cheapest_call_sequence() -> None:
    def cheap() -> None:
        pass

    def costly() -> int:
        return sum(range(2_000))

    fns = {"costly": costly, "cheap": cheap}
    assert fastest(fns, warmup=5, batch_ns=200_000, repeats=3) == "cheap"
    assert fastest({"only": costly}, warmup=5, batch_ns=200_000, repeats=3) == "only"


def test_every_raw_sequence_computes_what_ctkit_computes() -> None:
    def array(value: object) -> np.ndarray:
        return np.asarray(value.homogeneous if isinstance(value, pin.SE3) else value)

    for name in ("panda", "kinova"):
        for case in cases(ctkit.load_robot(name)):
            assert case.raw_fns, case.quantity
            expected = array(case.ctkit_fn())
            for call, fn in case.raw_fns.items():
                np.testing.assert_allclose(array(fn()), expected, rtol=0, atol=1e-12, err_msg=call)


def test_interleave_times_every_side_in_turn_and_pairs_them_by_round(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    order: list[str] = []
    # three warm-up batches, then R = 3 rounds A B C with known durations
    durations = iter([100, 100, 100, 30, 10, 60, 20, 20, 20, 90, 30, 30])
    monkeypatch.setattr(timing, "_batch_ns", lambda fn, calls: (fn(), next(durations))[1])
    timed = interleave(
        [lambda: order.append("a"), lambda: order.append("b"), lambda: order.append("c")],
        warmup=1,
        batch_ns=100,
        repeats=3,
    )
    assert "".join(order) == "abc" * 4  # the warm-up, then every round in the order given
    assert timed.calls == 1
    assert timed.ratio(0, 1) == 3.0  # median of 3, 1, 3
    assert timed.ratio(0, 2) == 1.0  # median of 0.5, 1, 3
    assert timed.ratio(2, 1) == 1.0  # median of 6, 1, 1
    comparison = timed.comparison(0, 2)
    assert comparison.ratio == 1.0
    assert comparison.ctkit == timed.stats[0]
    assert comparison.raw == timed.stats[2]
    assert [s.median_us for s in timed.stats] == pytest.approx([0.030, 0.020, 0.030])


def test_interleave_needs_two_sides() -> None:
    with pytest.raises(ValueError, match="at least two"):
        interleave([lambda: None], warmup=1, batch_ns=100, repeats=2)


@pytest.mark.parametrize("n", [1, 2, 7, 64])
def test_serial_chain_has_the_requested_joints_mass_and_length(n: int) -> None:
    chain = serial_chain(n, link_length=0.2, link_mass=1.5)
    assert (chain.nq, chain.nv) == (n, n)
    assert chain.total_mass == pytest.approx(1.5 * n)
    assert chain.ee_frame == "ee"
    # straight up at q = 0: the tip at n link lengths
    np.testing.assert_allclose(chain.frame_pose(np.zeros(n)).translation, [0, 0, 0.2 * n])
    M = chain.mass_matrix(chain.random_configuration(0))
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0
    # gravity torque at q = 0 is zero (every centre of mass above its joint axes)
    np.testing.assert_allclose(chain.gravity(np.zeros(n)), 0.0, atol=1e-12)


def test_serial_chain_moves_in_space_not_in_a_plane() -> None:
    chain = serial_chain(3)
    J = chain.frame_jacobian(chain.random_configuration(1))
    assert np.linalg.matrix_rank(J[3:]) == 3  # the three axes z, y, x span every rotation


def test_serial_chain_refuses_no_joints() -> None:
    with pytest.raises(InvalidParameterError, match="n_joints"):
        serial_chain(0)


def test_returned_bytes_count_every_array_of_a_result() -> None:
    arm = ctkit.load_robot("planar2dof")
    result = ctkit.simulate(
        arm, ComputedTorque(arm, 100.0, 20.0), Sinusoid(0.1, 1.0, dof=2), 0.01, integrator="euler"
    )
    samples = len(result.t)
    # t, then q v τ τ_cmd q_ref v_ref a_ref error disturbance and two signals of (samples, 2)
    assert returned_bytes(result) == 8 * samples * (1 + 11 * 2)


def test_a_quick_run_shows_the_targets_but_judges_none():
    from ctkit.benchmark.report import QUICK_NOTE, Target, target_table

    found = [Target("simulate", "euler", 1.55, 1.3), Target("per call", "ABA", 1.04, 1.3)]
    full = target_table(found)
    assert "NO" in full
    assert "yes" in full
    quick = target_table(found, quick=True)
    assert "NO" not in quick
    assert "yes" not in quick
    assert "met" not in quick.split(QUICK_NOTE)[0]
    assert "1.55" in quick
    assert quick.endswith(QUICK_NOTE)
    assert "not comparable" in QUICK_NOTE


def test_iqr_columns_hold_one_quantity_each():
    from ctkit.benchmark import run_benchmark
    from ctkit.benchmark.report import call_table

    report = run_benchmark(["planar2dof"], quick=True, chain_sizes=(), memory=False)
    table = call_table(report.per_call, "per call")
    header = table.splitlines()[2]
    assert "ctkit IQR µs" in header
    assert "raw IQR µs" in header
    assert " / " not in table


def test_without_the_kernel_the_cpp_columns_say_so(monkeypatch: pytest.MonkeyPatch) -> None:
    from ctkit.benchmark import run_benchmark

    missing = compiled.KernelStatus(False, "no compiler here")
    monkeypatch.setattr(compiled, "kernel_status", lambda: missing)
    printed: list[str] = []
    report = run_benchmark(
        ["panda"], quick=True, chain_sizes=(2,), memory=False, echo=printed.append
    )
    out = "\n".join(printed)
    assert printed[0].startswith("compiled kernel: not available (no compiler here)\n")
    assert report.kernel["available"] is False
    for row in report.closed_loop + report.closed_loop_scaling:
        assert row.compiled is None
        assert row.compiled_difference is None
        assert row.as_dict()["cpp_loop"] is None
    loop_lines = [
        line for line in out.splitlines() if line.split()[2:3] in (["compiled"], ["python"])
    ]
    assert len(loop_lines) == 3  # Euler and RK4 on the Panda, Euler on the chain
    assert all(line.split().count("n/a") == 4 for line in loop_lines)
    assert {t.name for t in report.targets if t.section == "simulate"} == {
        "euler simulate/Python loop",
        "rk4 simulate/Python loop",
    }
    assert (
        "simulate/C++ loop: not measured, compiled kernel not available (no compiler here)" in out
    )
