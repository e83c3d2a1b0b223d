"""Studies on the bench: sensors, delay and friction of a study, and its per-scenario noise seeds.

A study's scenario i runs ``simulate_batch`` with the study's sensors (its ``bits`` axis setting
the encoders) seeded by SeedSequence((seed, i)) and its delay; here the same scenarios are built
by hand and must give the study's rows bit for bit, in one batch, serially, and after an
interrupted study resumes.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit import InvalidParameterError, ShapeError
from ctkit.controllers import ComputedTorque, Controller
from ctkit.gains import pd_gains
from ctkit.sensing import LowPassDifference, Sensors
from ctkit.sim import compiled
from ctkit.study import (
    ScenarioSetup,
    Study,
    StudyDirectoryError,
    StudyError,
    StudyTable,
    exact_ct,
    grid,
    run_study,
)
from ctkit.study.spec import scenario_noise_seed
from ctkit.study.table import metric_row
from ctkit.trajectory import Sinusoid

DURATION = 0.05  # [s]: 50 control periods
ERROR = 0.05  # the initial error e0 [rad]
SEED = 3
NOISE = 2e-4  # σ of the angles' noise [rad]
FAIL_FLAG = "CTKIT_TEST_STUDY_BENCH_FAIL"


def sensors(seed: int = SEED, bits: int | None = None) -> Sensors:
    return Sensors(bits=bits, position_noise=NOISE, velocity=LowPassDifference(300.0), seed=seed)


def bench_study(**options: Any) -> Study:
    settings: dict[str, Any] = {"initial_error": ERROR, "sensors": sensors()}
    settings.update(options)
    scenarios = settings.pop("scenarios", grid(delay=[0, 2], bits=[0, 12]))
    return Study("planar2dof", scenarios, DURATION, **settings)


def quick(study: Study, directory: Path | None = None) -> StudyTable:
    return run_study(study, directory=directory, progress=False, threads=1).table


def by_hand(scenario_sensors: list[Sensors | None], delays: list[int]) -> list[Any]:
    """The study's scenarios (planar2dof, exact CT at ωn = 10, ζ = 1) through simulate_batch."""
    robot = ctkit.load_robot("planar2dof")
    gains = pd_gains(10.0, 1.0, dof=robot.nv)
    phase = 0.5 * math.pi * np.arange(robot.nv)
    reference = Sinusoid(0.1, math.pi, phase=phase, offset=robot.home())
    q0 = reference.sample(0.0).q - ERROR
    return ctkit.simulate_batch(
        robot,
        [ComputedTorque(robot, gains.kp, gains.kd) for _ in delays],
        reference,
        DURATION,
        q0s=[q0] * len(delays),
        dt=1e-3,
        integrator="euler",
        plant_dt=1e-3,
        max_state=1e4,
        sensors=scenario_sensors,
        delay=delays,
        threads=1,
        progress=False,
    )


def rows_equal(table: StudyTable, results: list[Any]) -> None:
    for row, result in zip(table.rows(), results, strict=True):
        expected = metric_row(result)
        assert {k: row[k] for k in expected} == expected  # bit for bit (NaN-free metrics)


# ------------------------------------------------------------------------------ equals simulate


def test_a_bench_study_equals_simulate_batch_and_simulate_with_the_documented_seeds():
    study = bench_study()
    table = quick(study)
    np.testing.assert_array_equal(table["delay"], [0, 0, 2, 2])
    np.testing.assert_array_equal(table["bits"], [0, 12, 0, 12])
    # the documented scheme, independently: SeedSequence((seed, i)), and bits -> r = 2π / 2^b
    seeds = [int(np.random.SeedSequence((SEED, i)).generate_state(1)[0]) for i in range(4)]
    assert seeds == [scenario_noise_seed(SEED, i) for i in range(4)]
    assert len(set(seeds)) == 4
    hand = [sensors(seeds[i], bits) for i, bits in enumerate([None, 12, None, 12])]
    results = by_hand(hand, [0, 0, 2, 2])
    rows_equal(table, results)
    # serial: the delayed, 12-bit scenario through ctkit.simulate
    robot = ctkit.load_robot("planar2dof")
    gains = pd_gains(10.0, 1.0, dof=robot.nv)
    serial = ctkit.simulate(
        robot,
        ComputedTorque(robot, gains.kp, gains.kd),
        Sinusoid(0.1, math.pi, phase=0.5 * math.pi * np.arange(2), offset=robot.home()),
        DURATION,
        q0=results[3].q[0],
        integrator="euler",
        max_state=1e4,
        sensors=sensors(seeds[3], 12),
        delay=2,
        progress=False,
    )
    np.testing.assert_array_equal(serial.q, results[3].q)
    assert metric_row(serial) == metric_row(results[3])
    # what the controller saw is on the 12-bit grid plus the noise of the scenario's own seed
    measured = results[3].signals["q_measured"]
    assert not np.array_equal(measured, results[3].q)
    assert not np.array_equal(measured, results[1].signals["q_measured"])  # another delay


def test_scenarios_alike_but_for_their_index_draw_independent_noise_unless_common():
    twins = grid(delay=[1, 1])
    own = quick(bench_study(scenarios=twins))
    assert own["rms_error"][0] != own["rms_error"][1]  # their own streams
    common = quick(bench_study(scenarios=twins, common_noise=True))
    assert common["rms_error"][0] == common["rms_error"][1]  # one stream, SEED's
    shared = sensors()
    rows_equal(common, by_hand([shared, shared], [1, 1]))


def test_study_wide_delay_and_friction_reach_the_runs():
    study = bench_study(scenarios=grid(payload=[0.0, 0.5]), delay=2, sensors=None, friction=0.3)
    table = quick(study)
    assert "delay" not in table.columns  # study-wide: no axis, no column
    assert "bits" not in table.columns
    robot = ctkit.load_robot("planar2dof")
    gains = pd_gains(10.0, 1.0, dof=robot.nv)
    reference = Sinusoid(0.1, math.pi, phase=0.5 * math.pi * np.arange(2), offset=robot.home())
    plants = [robot, robot.with_payload(0.5)]
    results = ctkit.simulate_batch(
        plants,
        [ComputedTorque(p, gains.kp, gains.kd) for p in plants],
        reference,
        DURATION,
        q0s=[reference.sample(0.0).q - ERROR] * 2,
        integrator="euler",
        max_state=1e4,
        delay=2,
        friction=0.3,
        threads=1,
        progress=False,
    )
    rows_equal(table, results)
    plain = quick(bench_study(scenarios=grid(payload=[0.0, 0.5]), sensors=None))
    assert plain["rms_error"][0] != table["rms_error"][0]  # the delay and friction acted


def test_a_delay_axis_of_one_value_is_the_study_wide_delay_and_unstated_axes_take_defaults():
    axis = bench_study(scenarios=grid(delay=[2]), sensors=None)
    wide = bench_study(scenarios=grid(), sensors=None, delay=2)
    assert axis.scenario_delay(0) == wide.scenario_delay(0) == 2
    assert quick(axis)["rms_error"][0] == quick(wide)["rms_error"][0]
    mixed = bench_study(scenarios=[{"delay": 1}, {"payload": 0.5}], sensors=None)
    assert mixed.scenarios[1]["delay"] == 0  # the axis in every scenario, at its default
    assert "bits" not in mixed.scenarios[1]
    assert list(mixed.scenarios[0]) == list(mixed.scenarios[1])  # one column order
    assert mixed.scenario_sensors(0) is None  # no sensors and no bits: ideal


@pytest.mark.skipif(not compiled.kernel_status().available, reason="the compiled kernel")
def test_the_compiled_kernel_runs_a_bench_study_with_the_same_noise_as_the_python_loop():
    study = bench_study()
    with compiled.engine("compiled"):  # refused if a scenario could not take the kernel
        kernel = quick(study)
    with compiled.engine("python"):
        python = quick(study)
    np.testing.assert_array_equal(kernel["scenario"], python["scenario"])
    for name in ("rms_error", "max_abs_error", "rms_torque", "peak_torque"):
        np.testing.assert_allclose(kernel[name], python[name], rtol=1e-12, atol=1e-15)
    assert len(set(kernel["rms_error"])) == 4  # the four scenarios differ


# ------------------------------------------------------------------------------ resume


def failing_on_2(setup: ScenarioSetup) -> Controller:
    """Exact CT, failing on the 2-period delay while the flag is set (an interrupted study)."""
    if os.environ.get(FAIL_FLAG) and setup.parameters["delay"] == 2:
        raise RuntimeError("simulated crash")
    return exact_ct(setup)


def test_an_interrupted_noisy_study_resumes_to_the_uninterrupted_table_bit_for_bit(
    tmp_path, monkeypatch
):
    scenarios = grid(delay=[0, 1, 2, 3], bits=[12], controller="flaky")

    def study(batch_size: int) -> Study:
        return bench_study(
            scenarios=scenarios, controllers={"flaky": failing_on_2}, batch_size=batch_size
        )

    # uninterrupted, in one batch: a seed drawn by position in the batch would differ from it
    fresh = quick(study(4)).to_csv_text()
    monkeypatch.setenv(FAIL_FLAG, "1")
    with pytest.raises(StudyError, match="after 1 of 2 batches"):
        quick(study(2), tmp_path)
    monkeypatch.delenv(FAIL_FLAG)
    resumed = run_study(study(2), directory=tmp_path, progress=False, threads=1)  # a new object
    assert (resumed.batches_loaded, resumed.batches_run) == (1, 1)
    assert resumed.table.to_csv_text() == fresh


# ------------------------------------------------------------------------------ fingerprint


def test_a_study_without_bench_options_keeps_its_old_fingerprint():
    old = Study(
        "planar2dof",
        grid(payload=[0.0, 0.5], controller=["exact CT"]),
        0.03,
        batch_size=1,
        initial_error=0.05,
    )
    # computed on main before studies took sensors, delay and friction: old manifests resume
    assert old.fingerprint() == "06ac64c409ff6781"
    explicit = Study(
        "planar2dof",
        grid(payload=[0.0, 0.5], controller=["exact CT"]),
        0.03,
        batch_size=1,
        initial_error=0.05,
        friction="file",
        sensors=None,
        delay=0,
        common_noise=False,
    )
    assert explicit.fingerprint() == old.fingerprint()
    assert "delay" not in old.scenarios[0]
    assert "bits" not in old.scenarios[0]


def test_a_changed_bench_option_changes_the_fingerprint_and_is_refused(tmp_path):
    base = bench_study(scenarios=grid(payload=[0.0]))
    changed = {
        "seed": bench_study(scenarios=grid(payload=[0.0]), sensors=sensors(seed=SEED + 1)),
        "delay": bench_study(scenarios=grid(payload=[0.0]), delay=1),
        "bits axis": bench_study(scenarios=grid(payload=[0.0], bits=[14])),
        "delay axis": bench_study(scenarios=grid(payload=[0.0], delay=[0])),
        "common noise": bench_study(scenarios=grid(payload=[0.0]), common_noise=True),
        "friction": bench_study(scenarios=grid(payload=[0.0]), friction=None),
        "estimator": bench_study(
            scenarios=grid(payload=[0.0]),
            sensors=Sensors(position_noise=NOISE, velocity=LowPassDifference(200.0), seed=SEED),
        ),
    }
    prints = {name: study.fingerprint() for name, study in changed.items()}
    assert base.fingerprint() not in prints.values()
    assert len(set(prints.values())) == len(prints)
    quick(base, tmp_path)
    # the fingerprint does not see the sensors' cached noise: a rerun loads its batch
    again = run_study(base, directory=tmp_path, progress=False, threads=1)
    assert (again.batches_loaded, again.batches_run) == (1, 0)
    for study in (changed["seed"], changed["delay"]):
        with pytest.raises(StudyDirectoryError, match="holds another study"):
            quick(study, tmp_path)


# ------------------------------------------------------------------------------ refused


@pytest.mark.parametrize(
    ("options", "error", "match"),
    [
        ({"sensors": "encoders"}, InvalidParameterError, "ctkit.sensing.Sensors"),
        ({"delay": -1}, InvalidParameterError, "whole number of control periods"),
        ({"delay": 1.5}, InvalidParameterError, "whole number of control periods"),
        ({"delay": 1, "scenarios": grid(delay=[0, 1])}, InvalidParameterError, "not both"),
        (
            {"sensors": Sensors(bits=14), "scenarios": grid(bits=[10, 12])},
            InvalidParameterError,
            "not both",
        ),
        ({"scenarios": [{"bits": 65}]}, InvalidParameterError, "1–64 bits"),
        ({"scenarios": [{"bits": 12.5}]}, InvalidParameterError, "scenario 0: bits"),
        ({"scenarios": [{"delay": -2}]}, InvalidParameterError, "scenario 0: delay"),
        ({"friction": "urdf-ish"}, InvalidParameterError, "friction"),
        ({"friction": -1.0}, InvalidParameterError, ">= 0"),
        ({"sensors": Sensors(position_noise=[1e-4, 1e-4, 1e-4])}, ShapeError, "position_noise"),
        ({"common_noise": "yes"}, InvalidParameterError, "True or False"),
    ],
)
def test_bad_bench_options_are_refused_at_construction(options, error, match):
    with pytest.raises(error, match=match):
        bench_study(**options)
