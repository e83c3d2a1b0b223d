"""Studies: sweeps, batches, the table (CSV, plots), resuming from saved batches, Dask."""

from __future__ import annotations

import functools
import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import ctkit
from ctkit import InvalidParameterError
from ctkit.controllers import ComputedTorque
from ctkit.study import (
    PARAMETERS,
    MissingDependencyError,
    ScenarioSetup,
    Study,
    StudyDirectoryError,
    StudyError,
    StudyTable,
    StudyTableError,
    exact_ct,
    grid,
    random_sample,
    run_study,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
FAIL_FLAG = "CTKIT_TEST_STUDY_FAIL"


def payload_study(**options: object) -> Study:
    settings: dict[str, object] = {"initial_error": 0.05, "batch_size": 2}
    settings.update(options)
    return Study(
        "planar2dof",
        grid(payload=[0.0, 0.5, 1.0], controller=["exact CT", "nominal CT"]),
        0.5,
        **settings,  # type: ignore[arg-type]
    )


def test_grid_is_the_product_of_the_axes_completed_with_defaults():
    scenarios = grid(payload=[0, 1, 2], zeta=[0.5, 1.0], controller="nominal CT")
    assert len(scenarios) == 6
    assert [(s["payload"], s["zeta"]) for s in scenarios[:3]] == [
        (0.0, 0.5),
        (0.0, 1.0),
        (1.0, 0.5),
    ]
    for s in scenarios:
        assert set(s) == set(PARAMETERS)
        assert s["controller"] == "nominal CT"
        assert s["omega_n"] == PARAMETERS["omega_n"]


def test_random_sample_is_repeatable_and_within_its_ranges():
    first = random_sample(
        50, seed=4, payload=(0.0, 3.0), controller=["exact CT", "nominal CT"], perturbation=0.1
    )
    again = random_sample(
        50, seed=4, payload=(0.0, 3.0), controller=["exact CT", "nominal CT"], perturbation=0.1
    )
    assert first == again
    payloads = np.array([s["payload"] for s in first])
    assert payloads.min() >= 0.0
    assert payloads.max() <= 3.0
    assert payloads.std() > 0.5
    assert {s["controller"] for s in first} == {"exact CT", "nominal CT"}
    assert len({s["seed"] for s in first}) == 50  # one perturbation per scenario


def test_unknown_parameters_and_controllers_are_refused_with_the_valid_names():
    with pytest.raises(InvalidParameterError, match="payload"):
        grid(paylod=[1.0])
    with pytest.raises(InvalidParameterError, match="exact CT"):
        Study("planar2dof", grid(controller=["PD"]), 1.0)
    with pytest.raises(InvalidParameterError, match="low <= high"):
        random_sample(3, payload=(2.0, 1.0))


def test_batches_share_the_control_period_and_respect_the_batch_size():
    study = Study("planar2dof", grid(dt=[0.001, 0.002], payload=[0, 1, 2]), 0.1, batch_size=2)
    batches = study.batches()
    assert sorted(i for batch in batches for i in batch) == list(range(6))
    for batch in batches:
        assert len(batch) <= 2
        assert len({study.scenarios[i]["dt"] for i in batch}) == 1


def test_study_rows_match_simulate_and_exact_ct_error_ignores_the_payload(tmp_path):
    study = payload_study()
    table = run_study(study, progress=False).table
    assert len(table) == 6
    assert table["scenario"].tolist() == list(range(6))
    assert set(table["status"]) == {"completed"}
    exact = table.where(controller="exact CT")
    nominal = table.where(controller="nominal CT")
    # exact CT linearises every plant into the same error dynamics
    np.testing.assert_allclose(exact["rms_error"], exact["rms_error"][0], rtol=1e-9)
    # the nominal model misses the payload: the error grows with it
    assert np.all(np.diff(nominal["rms_error"]) > 0)
    assert nominal["rms_error"][0] == pytest.approx(exact["rms_error"][0], rel=1e-12)
    # one row recomputed by hand with simulate
    arm = ctkit.load_robot("planar2dof")
    plant = arm.with_payload(1.0)
    reference = study.default_reference(arm)
    alone = ctkit.simulate(
        plant,
        ComputedTorque(arm, 100.0, 20.0),
        reference,
        0.5,
        q0=reference.sample(0.0).q - 0.05,
        integrator="euler",
    )
    metrics = alone.metrics()
    row = table.where(controller="nominal CT", payload=1.0).rows()[0]
    assert row["rms_error"] == pytest.approx(np.sqrt(np.mean(metrics.rms_error**2)), rel=1e-9)
    assert row["peak_torque"] == pytest.approx(metrics.peak_torque.max(), rel=1e-9)
    assert row["rms_error:joint2"] == pytest.approx(metrics.rms_error[1], rel=1e-9)


def test_table_csv_round_trip_is_exact_and_plot_writes_a_png(tmp_path):
    table = run_study(payload_study(), progress=False).table
    loaded = StudyTable.from_csv(table.to_csv(tmp_path / "study.csv"))
    assert list(loaded.columns) == list(table.columns)
    for name, values in table.columns.items():
        if values.dtype == object:
            assert loaded[name].tolist() == values.tolist()
        else:
            np.testing.assert_array_equal(loaded[name], values)
    table.plot("payload", path=tmp_path / "study.png")
    assert (tmp_path / "study.png").read_bytes().startswith(PNG_MAGIC)


def test_progress_bar_reports_batches_and_can_be_disabled():
    # (issue 16: the study's bar is ctkit's one ProgressBar; on a stream that is not a terminal
    # it is off unless asked for, so this test now asks for it)
    stream = io.StringIO()
    run_study(payload_study(), progress=True, stream=stream)
    assert "3/3 batches, 6/6 scenarios" in stream.getvalue()
    quiet = io.StringIO()
    run_study(payload_study(), progress=False, stream=quiet)
    assert quiet.getvalue() == ""


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_study_progress_follows_the_terminal_check_and_ctkit_progress(monkeypatch):
    redirected = io.StringIO()  # stderr sent to a file: no bar, no carriage returns in the log
    run_study(payload_study(), stream=redirected)
    assert redirected.getvalue() == ""
    monkeypatch.setenv("CTKIT_PROGRESS", "0")
    terminal = _Terminal()
    run_study(payload_study(), stream=terminal)
    assert terminal.getvalue() == ""
    monkeypatch.setenv("CTKIT_PROGRESS", "1")
    from ctkit.sim.progress import ProgressBar

    assert ProgressBar(1.0, "study", stream=_Terminal()).enabled  # a terminal gets the bar


def failing_ct(setup: ScenarioSetup) -> ComputedTorque:
    """Nominal CT, failing on the 1 kg payload while the flag is set (an interrupted study)."""
    if os.environ.get(FAIL_FLAG) and setup.parameters["payload"] == 1.0:
        raise RuntimeError("simulated crash")
    return ComputedTorque(setup.nominal, setup.kp, setup.kd)


def test_an_interrupted_study_resumes_from_its_saved_batches(tmp_path, monkeypatch):
    controllers = {"exact CT": exact_ct, "nominal CT": failing_ct}
    study = payload_study(controllers=controllers)
    monkeypatch.setenv(FAIL_FLAG, "1")
    with pytest.raises(StudyError, match="after 2 of 3 batches") as stopped:
        run_study(study, directory=tmp_path, progress=False)
    assert "run the study again to resume" in str(stopped.value)
    assert stopped.value.table is not None  # the finished batches' rows, scenarios 0 to 3
    np.testing.assert_array_equal(stopped.value.table["scenario"], [0, 1, 2, 3])
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["batches"] == [[0, 1], [2, 3], [4, 5]]
    assert sorted(p.name for p in tmp_path.glob("batch-*.csv")) == [
        "batch-00000.csv",
        "batch-00001.csv",
    ]
    monkeypatch.delenv(FAIL_FLAG)
    resumed = run_study(study, directory=tmp_path, progress=False)
    assert (resumed.batches_loaded, resumed.batches_run) == (2, 1)
    fresh = run_study(payload_study(), progress=False).table
    for name in ("scenario", "payload", "rms_error", "peak_torque", "rms_error:joint1"):
        np.testing.assert_array_equal(resumed.table[name], fresh[name])
    again = run_study(study, directory=tmp_path, progress=False)
    assert (again.batches_loaded, again.batches_run) == (3, 0)


class TimingOutCT(ComputedTorque):
    """Computed torque whose sensor times out at t = 0.2 s."""

    def compute(self, t, q, v, ref):  # type: ignore[no-untyped-def]
        if t >= 0.2:
            raise TimeoutError("joint encoder")
        return super().compute(t, q, v, ref)


def timing_out_on_1kg(setup: ScenarioSetup) -> ComputedTorque:
    cls = TimingOutCT if setup.parameters["payload"] == 1.0 else ComputedTorque
    return cls(setup.nominal, setup.kp, setup.kd)


def test_a_scenario_failing_mid_run_is_named_by_its_study_index():
    study = payload_study(controllers={"exact CT": exact_ct, "nominal CT": timing_out_on_1kg})
    with pytest.raises(StudyError, match="after 2 of 3 batches") as stopped:
        run_study(study, progress=False)
    failure = stopped.value.__cause__
    assert isinstance(failure, ctkit.BatchSimulationError)
    assert failure.scenarios == [5]  # (1 kg, nominal CT): the second of the third batch
    assert "study scenarios [5] (positions [1] of the batch)" in str(failure)
    assert "TimeoutError: joint encoder" in str(failure)
    assert failure.result is failure.results[1]
    assert len(failure.result.t) == 200  # 0 to 0.199 s at the default 1 ms period


def test_a_study_without_a_directory_keeps_its_finished_rows_in_the_error(monkeypatch):
    study = payload_study(controllers={"exact CT": exact_ct, "nominal CT": failing_ct})
    monkeypatch.setenv(FAIL_FLAG, "1")
    with pytest.raises(StudyError, match="pass directory=") as stopped:
        run_study(study, progress=False)
    assert isinstance(stopped.value.__cause__, RuntimeError)
    fresh = run_study(payload_study(), progress=False).table
    table = stopped.value.table
    assert table is not None
    for name in ("scenario", "payload", "rms_error"):
        np.testing.assert_array_equal(table[name], fresh[name][:4])


def test_a_directory_of_another_study_is_refused(tmp_path):
    run_study(payload_study(), directory=tmp_path, progress=False)
    with pytest.raises(StudyDirectoryError, match="another study"):
        run_study(payload_study(initial_error=0.1), directory=tmp_path, progress=False)


def test_missing_dask_gives_a_ctkit_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(MissingDependencyError, match=r"ctkit\[dask\]"):
        run_study(payload_study(), scheduler="tcp://127.0.0.1:1", progress=False)


# ---------------------------------------------------------------------- local processes


def test_a_study_in_two_worker_processes_equals_the_local_run():
    local = run_study(payload_study(), progress=False).table
    spread = run_study(payload_study(), processes=2, progress=False)
    assert spread.batches_run == 3
    for name in ("scenario", "payload", "controller", "rms_error", "peak_torque", "status"):
        np.testing.assert_array_equal(spread.table[name], local[name])


def test_worker_processes_keep_finished_batches_of_a_failing_study(tmp_path, monkeypatch):
    study = payload_study(controllers={"exact CT": exact_ct, "nominal CT": failing_ct})
    monkeypatch.setenv(FAIL_FLAG, "1")  # the spawned workers inherit it
    with pytest.raises(StudyError, match="of 3 batches") as stopped:
        run_study(study, directory=tmp_path, processes=2, progress=False)
    assert isinstance(stopped.value.__cause__, RuntimeError)
    saved = sorted(p.name for p in tmp_path.glob("batch-*.csv"))
    assert saved == ["batch-00000.csv", "batch-00001.csv"]  # the batch with 1 kg is the third
    monkeypatch.delenv(FAIL_FLAG)
    resumed = run_study(study, directory=tmp_path, processes=2, progress=False)
    assert (resumed.batches_loaded, resumed.batches_run) == (2, 1)


def test_a_scenario_failing_in_a_worker_process_comes_back_as_itself():
    study = payload_study(controllers={"exact CT": exact_ct, "nominal CT": timing_out_on_1kg})
    with pytest.raises(StudyError) as stopped:
        run_study(study, processes=2, progress=False)
    failure = stopped.value.__cause__
    assert isinstance(failure, ctkit.BatchSimulationError)  # pickled back from the worker
    assert failure.scenarios == [5]
    assert len(failure.results) == 2
    assert len(failure.result.t) == 200


def test_worker_processes_refuse_a_study_that_does_not_pickle(tmp_path):
    study = payload_study(controllers={"exact CT": exact_ct, "nominal CT": lambda s: exact_ct(s)})
    with pytest.raises(InvalidParameterError, match="top level of a module"):
        run_study(study, processes=2, progress=False)
    with pytest.raises(InvalidParameterError, match="processes"):
        run_study(payload_study(), processes=0, progress=False)
    code = (  # a factory typed at an interactive prompt: the workers could not import it
        "from ctkit.controllers import ComputedTorque\n"
        "from ctkit.study import Study, grid, run_study\n"
        "def mine(setup):\n"
        "    return ComputedTorque(setup.nominal, setup.kp, setup.kd)\n"
        "study = Study('planar2dof', grid(controller='mine'), 0.1, controllers={'mine': mine})\n"
        "run_study(study, processes=2, progress=False)\n"
    )
    interactive = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        cwd=tmp_path,  # the installed ctkit, not the source tree
    )
    assert interactive.returncode != 0
    assert "InvalidParameterError" in interactive.stderr
    assert "define it in a .py module" in interactive.stderr
    with pytest.raises(InvalidParameterError, match="either local processes or a Dask"):
        run_study(payload_study(), processes=2, scheduler="tcp://127.0.0.1:1", progress=False)


# ---------------------------------------------------------------------- Dask on loopback


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("dask.distributed")
    import dask

    with (
        dask.config.set({"distributed.scheduler.allowed-failures": 0}),
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            worker_dashboard_address=None,
        ) as local,
    ):
        yield local


def exiting_ct(setup: ScenarioSetup, marker: str) -> ComputedTorque:
    """Nominal CT whose worker process dies on the 1 kg payload until ``marker`` exists."""
    if setup.parameters["payload"] == 1.0 and not Path(marker).exists():
        os._exit(3)
    return ComputedTorque(setup.nominal, setup.kp, setup.kd)


def test_dask_study_equals_the_local_study(cluster):
    local = run_study(payload_study(), progress=False).table
    remote = run_study(payload_study(), scheduler=cluster.scheduler_address, progress=False)
    assert remote.batches_run == 3
    for name, values in local.columns.items():
        if values.dtype == object:
            assert remote.table[name].tolist() == values.tolist()
        else:
            np.testing.assert_allclose(remote.table[name], values, rtol=1e-12, atol=0)


def test_a_study_that_loses_a_worker_resumes_from_its_saved_batches(cluster, tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    marker = tmp_path / "marker"
    from dask.distributed import Client

    with Client(cluster.scheduler_address) as client:
        study = Study(
            "planar2dof",
            grid(payload=[0.0, 0.5, 1.0], controller=["nominal CT"]),
            0.3,
            controllers={"nominal CT": functools.partial(exiting_ct, marker=str(marker))},
            batch_size=1,
        )
        with pytest.raises(StudyError, match="of 3 batches"):
            run_study(study, client=client, directory=tmp_path / "run", progress=False)
        saved = sorted(p.name for p in (tmp_path / "run").glob("batch-*.csv"))
        assert "batch-00002.csv" not in saved
        marker.touch()
        resumed = run_study(study, client=client, directory=tmp_path / "run", progress=False)
    assert resumed.batches_loaded == len(saved)
    assert resumed.batches_run == 3 - len(saved)
    assert resumed.table["payload"].tolist() == [0.0, 0.5, 1.0]
    assert set(resumed.table["status"]) == {"completed"}


def slow_or_failing_ct(setup: ScenarioSetup) -> ComputedTorque:
    """Nominal CT that fails at once on the 1 kg payload and takes a while on 0.5 kg."""
    if setup.parameters["payload"] == 1.0:
        raise RuntimeError("broken on 1 kg")
    if setup.parameters["payload"] == 0.5:
        time.sleep(1.5)
    return ComputedTorque(setup.nominal, setup.kp, setup.kd)


def test_a_failed_dask_batch_still_saves_the_batch_running_next_to_it(cluster, tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    study = Study(
        "planar2dof",
        grid(payload=[1.0, 0.5, 0.0], controller="f"),
        0.1,
        controllers={"f": slow_or_failing_ct},
        batch_size=1,
    )
    with pytest.raises(StudyError, match="broken on 1 kg") as stopped:
        run_study(study, scheduler=cluster.scheduler_address, directory=tmp_path, progress=False)
    saved = sorted(p.name for p in tmp_path.glob("batch-*.csv"))
    assert "batch-00000.csv" not in saved
    assert "batch-00001.csv" in saved  # running when batch 0 failed: waited for and saved
    table = stopped.value.table
    assert table is not None
    assert 1.0 in table["scenario"].tolist()
    assert set(table["status"]) == {"completed"}


def test_monte_carlo_exact_ct_error_is_independent_of_the_inertial_errors():
    scenarios = random_sample(
        6, seed=2, perturbation=0.3, inertia_scale=(0.5, 2.0), controller=["exact CT", "nominal CT"]
    )
    study = Study("planar2dof", scenarios, 0.4, initial_error=0.05)
    table = run_study(study, progress=False).table
    exact = table.where(controller="exact CT")
    nominal = table.where(controller="nominal CT")
    assert len(exact) >= 1
    assert len(nominal) >= 1
    reference = run_study(Study("planar2dof", [{}], 0.4, initial_error=0.05), progress=False)
    # exact CT with one Euler step per period: v⁺ = v + dt q̈_calc, q⁺ = q + dt v⁺ on any plant
    np.testing.assert_allclose(exact["rms_error"], reference.table["rms_error"][0], rtol=1e-9)
    # nominal CT on a wrong model tracks differently
    assert np.all(np.abs(nominal["rms_error"] / reference.table["rms_error"][0] - 1.0) > 1e-3)


def test_table_lookups_name_the_valid_columns_and_bad_csv_is_refused(tmp_path):
    table = StudyTable.from_rows(
        [{"scenario": 0, "controller": "a", "x": 1.0}, {"scenario": 1, "controller": "b"}]
    )
    assert np.isnan(table["x"][1])
    assert len(table.where(controller="b")) == 1
    with pytest.raises(InvalidParameterError, match="controller"):
        table["nope"]
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1\n")
    with pytest.raises(StudyTableError, match="header"):
        StudyTable.from_csv(bad)
