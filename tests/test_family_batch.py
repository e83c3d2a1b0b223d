"""The per-family batch benchmark: its table of families and floors, batch = serial per family,
the kernel's ``law_floor`` and its bounds checks, and a quick run's report (speed is not tested)."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.benchmark import families, family_batch
from ctkit.benchmark.closed_loop import DT
from ctkit.sim import compiled

KERNEL = compiled.kernel_status()
needs_kernel = pytest.mark.skipif(not KERNEL.available, reason=f"no kernel: {KERNEL.reason}")
CALLS = ("aba", "rnea", "crba", "nle", "gravity", "coriolis", "regressor", "kinematics")
CALLS += ("jacobian", "jacobian_dot")


@pytest.fixture(scope="module")
def panda() -> ctkit.RobotModel:
    return ctkit.load_robot("panda")


def test_every_family_of_the_closed_loop_section_has_a_batch_row() -> None:
    names = family_batch.batch_family_names()
    assert names[0] == family_batch.CT
    assert names[1 : 1 + len(families.FAMILIES)] == list(families.FAMILIES)
    assert sorted(names) == sorted(family_batch.BATCH_FAMILIES)  # each row once
    for name in names:
        calls = family_batch.BATCH_FAMILIES[name].calls
        assert set(calls) <= set(CALLS), name
        assert calls[-1] == "aba", name  # every family's plant: one ABA per Euler step


def test_a_family_without_a_row_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(families, "FAMILIES", (*families.FAMILIES, "a new family"))
    with pytest.raises(KeyError, match="no row for \\['a new family'\\]"):
        family_batch.batch_family_names()


@pytest.mark.parametrize("name", list(family_batch.BATCH_FAMILIES))
def test_batch_first_scenario_equals_serial(panda: ctkit.RobotModel, name: str) -> None:
    """serial = batch (shared plant, a plant per scenario) on the default path, per family; and
    the batch's engine is serial's."""
    family = family_batch.BATCH_FAMILIES[name]
    duration = 0.01
    serial = ctkit.simulate(
        panda,
        family.controller(panda),
        family.reference(panda),
        duration,
        dt=DT,
        integrator="euler",
        plant_dt=DT,
        friction=None,
    )
    perturbed = panda.perturbed(0.1, seed=1)
    for plants in (panda, [panda, perturbed, panda.perturbed(0.1, seed=2)]):
        batch = ctkit.simulate_batch(
            plants,
            [family.controller(panda) for _ in range(3)],
            family.reference(panda),
            duration,
            dt=DT,
            integrator="euler",
            plant_dt=DT,
            friction=None,
            threads=2,
        )
        assert batch[0].engine == serial.engine
        np.testing.assert_allclose(batch[0].q, serial.q, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(batch[0].tau, serial.tau, rtol=1e-12, atol=1e-12)
    # the perturbed plant's scenario is not the first's (the distinct rows are distinct)
    assert np.abs(batch[1].q - batch[0].q).max() > 0


@needs_kernel
def test_the_kernel_families_take_the_kernel_in_a_batch(panda: ctkit.RobotModel) -> None:
    for name in (family_batch.CT, *families.FAMILIES):
        family = family_batch.BATCH_FAMILIES[name]
        results = ctkit.simulate_batch(
            panda, [family.controller(panda) for _ in range(2)], family.reference(panda), 2 * DT
        )
        assert results[0].engine == "compiled", name


@needs_kernel
def test_law_floor_times_every_call(panda: ctkit.RobotModel) -> None:
    import ctkit_kernel._core as core

    for call in CALLS:
        seconds = core.law_floor(panda.model, panda.home(), [call], panda.frame_id(), 3, 1)
        assert math.isfinite(seconds)
        assert seconds > 0, call
    for name in family_batch.BATCH_FAMILIES:
        for cpu in (False, True):
            floor = family_batch.law_floor_us(panda, name, count=3, cpu=cpu)
            assert floor is not None
            assert floor > 0


@needs_kernel
def test_law_floor_checks_its_inputs(panda: ctkit.RobotModel) -> None:
    import ctkit_kernel._core as core

    q, frame = panda.home(), panda.frame_id()
    cases = [
        (dict(q=q[:3], calls=["aba"], frame=frame), "q: expected"),
        (dict(q=q, calls=["abba"], frame=frame), "unknown call 'abba'"),
        (dict(q=q, calls=[], frame=frame), "at least one call"),
        (dict(q=q, calls=["aba"], frame=panda.model.nframes), "frame: expected"),
        (dict(q=q, calls=["aba"], frame=-1), "frame: expected"),
        (dict(q=q, calls=["aba"], frame=frame, count=0), "count, repeats"),
        (dict(q=q, calls=["aba"], frame=frame, repeats=0), "count, repeats"),
    ]
    for arguments, message in cases:
        with pytest.raises(ValueError, match=message):
            core.law_floor(panda.model, **arguments)
    with pytest.raises((TypeError, ValueError)):
        core.law_floor(object(), q, ["aba"], frame)


def test_quick_run_reports_every_family(tmp_path: Path) -> None:
    path = tmp_path / "family_batch.json"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        arguments = ["--quick", "--batch", "2", "--family", "CT", "Cartesian CT"]
        assert family_batch.main([*arguments, "--json", str(path)]) == 0
    report = json.loads(path.read_text(encoding="utf-8"))
    assert report["settings"]["quick"] is True
    assert [f["family"] for f in report["families"]] == ["CT", "Cartesian CT"]
    for found in report["families"]:
        assert [row["distinct_plants"] for row in found["rows"]] == [False, True]
        for row in found["rows"]:
            assert row["batch"] == 2
            assert row["threads"] == 2
            assert row["median_us"] > 0
            assert row["max_abs_difference_q"] <= 1e-12  # the first scenario is the serial run
            if found["floor_us"] is None:
                assert row["floor_ratio"] is None
            else:  # the floor per thread, and the ratio to it
                assert row["floor_us"] == pytest.approx(found["floor_us"] / 2)
                assert row["floor_ratio"] == pytest.approx(row["median_us"] / row["floor_us"])
                cpu_ratio = row["cpu_median_us"] / found["cpu_floor_us"]
                assert row["cpu_floor_ratio"] == pytest.approx(cpu_ratio)
        assert found["python_us"] > 0
    text = out.getvalue()
    assert "Before/after per family" in text
    assert "quick mode" in text  # (no verdict)
    assert "target at B = 256" not in text  # (B = 2: no target)
    assert "rnea + aba" in text


def test_unknown_family_is_a_usage_error() -> None:
    with contextlib.redirect_stderr(io.StringIO()), pytest.raises(SystemExit):
        family_batch.main(["--quick", "--family", "no such family"])


def _measured(ratio: float, batch: int = 256) -> family_batch.FamilyBatch:
    rows = tuple(
        family_batch.FamilyBatchRow(
            family="CT",
            batch=batch,
            threads=2,
            distinct_plants=distinct,
            steps=501,
            engine="compiled",
            median_us=ratio * 1.5,
            iqr_us=0.1,
            best_us=ratio * 1.4,
            cpu_median_us=ratio * 3.0,
            floor_us=1.5,
            floor_ratio=ratio,
            cpu_floor_ratio=ratio,
            max_abs_difference_q=0.0,
        )
        for distinct in (False, True)
    )
    return family_batch.FamilyBatch(
        "CT", ("rnea", "aba"), 3.0, 3.0, 50.0, 5.0, "compiled", 4.0, rows
    )


def test_the_tables_judge_the_target_at_b_256() -> None:
    met, missed = _measured(1.1), _measured(1.3)
    assert met.rows[0].met
    assert not missed.rows[0].met
    assert "CT shared 1.10x (met)" in family_batch.family_batch_table([met])
    assert "CT distinct 1.30x (not met)" in family_batch.family_batch_table([missed])
    assert "1.30x (not judged)" in family_batch.family_batch_table([missed], quick=True)
    assert "target" not in family_batch.family_batch_table([_measured(1.1, batch=64)])
    line = family_batch.before_after_table([met]).splitlines()[-1].split()
    # Python 50 (12.50x the C++ loop's 4), simulate 5 (1.25x), the batch 1.10x its floor and
    # 1.65 µs per scenario-step over the C++ loop's 4 / 2 threads: 0.83x
    expected = "CT 50.00 12.50 5.00 compiled 1.25 4.00 compiled 1.10 1.10 0.83 0.83"
    assert line == expected.split()
    assert met.as_dict()["python_over_cpp"] == 12.5


def test_ctkit_bench_runs_the_family_batch_and_the_gallery(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """``ctkit bench --batch --gallery``: the CT curve, then every family, then the gallery."""
    import ctkit.benchmark
    from ctkit import cli
    from ctkit.benchmark import gallery, lockstep

    calls: list[tuple[str, list[str]]] = []

    def section(name: str) -> Any:
        return lambda argv: calls.append((name, argv)) or 0

    monkeypatch.setattr(ctkit.benchmark, "run_benchmark", lambda *a, **k: None)
    monkeypatch.setattr(ctkit.benchmark, "write_outputs", lambda report, out: [])
    monkeypatch.setattr(lockstep, "main", section("lockstep"))
    monkeypatch.setattr(family_batch, "main", section("family_batch"))
    monkeypatch.setattr(gallery, "main", section("gallery"))
    with contextlib.redirect_stdout(io.StringIO()):
        assert cli.main(["bench", "--quick", "--batch", "--gallery", "--out", str(tmp_path)]) == 0
    assert [name for name, _ in calls] == ["lockstep", "family_batch", "gallery"]
    assert calls[1][1] == ["--quick", "--json", str(tmp_path / "bench_family_batch.json")]
    assert calls[2][1] == ["--json", str(tmp_path / "bench_gallery.json")]


@needs_kernel
@pytest.mark.parametrize(
    "name", [n for n, f in family_batch.BATCH_FAMILIES.items() if f.cpp_loop is not None]
)
def test_the_cpp_loop_computes_the_family_s_run(panda: ctkit.RobotModel, name: str) -> None:
    """The ×C++ of the before/after table compares the same closed loop."""
    family = family_batch.BATCH_FAMILIES[name]
    assert family.cpp_loop is not None
    q, v, tau = family.cpp_loop(panda, 0.01)()  # type: ignore[misc]  # (the logs)
    serial = ctkit.simulate(
        panda,
        family.controller(panda),
        family.reference(panda),
        0.01,
        dt=DT,
        integrator="euler",
        plant_dt=DT,
        friction=None,
    )
    np.testing.assert_allclose(q, serial.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, serial.v, rtol=0, atol=1e-10)
    np.testing.assert_allclose(tau, serial.tau, rtol=1e-9, atol=1e-9)
