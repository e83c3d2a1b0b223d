"""Studies: what they refuse, how they recognise their saved batches, and typed CSV round trips."""

from __future__ import annotations

import functools
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ctkit import InvalidParameterError, RobotNotFoundError, ShapeError, load_robot
from ctkit.controllers import ComputedTorque, Controller
from ctkit.study import (
    ScenarioSetup,
    Study,
    StudyDirectoryError,
    StudyError,
    StudyManifestWarning,
    StudyResumeWarning,
    StudyTable,
    grid,
    random_sample,
    run_study,
)

DURATION = 0.05  # [s]: 50 control periods, enough to tell two gains apart


def quick(study: Study, **options: Any) -> StudyTable:
    return run_study(study, progress=False, threads=1, **options).table


def gains_factory(kp: float, kd: float) -> Any:
    """A factory closing over its gains (a script's lambda in a loop, say)."""
    return lambda setup: ComputedTorque(setup.nominal, kp, kd)


def ct_with(setup: ScenarioSetup, kp: float, kd: float) -> Controller:
    return ComputedTorque(setup.nominal, kp, kd)


class GainsCT:
    """A callable factory instance holding its gains."""

    def __init__(self, kp: float, kd: float) -> None:
        self.kp, self.kd = kp, kd

    def __call__(self, setup: ScenarioSetup) -> Controller:
        return ComputedTorque(setup.nominal, self.kp, self.kd)


def mine(factory: Any) -> Study:
    return Study("planar2dof", grid(controller="mine"), DURATION, controllers={"mine": factory})


def factory_from_source(source: str, constants: dict[str, Any]) -> Any:
    """The function ``f`` of a script's source (the same name before and after an edit)."""
    namespace: dict[str, Any] = {"__name__": "user_script", "ComputedTorque": ComputedTorque}
    namespace.update(constants)
    exec(source, namespace)
    return namespace["f"]


# ------------------------------------------------------------------------------ fingerprint


def test_the_fingerprint_sees_a_factory_s_gains_code_and_constants():
    def fp(factory: Any) -> str:
        return mine(factory).fingerprint()

    # closures: the cell values
    assert fp(gains_factory(25.0, 10.0)) == fp(gains_factory(25.0, 10.0))
    assert fp(gains_factory(25.0, 10.0)) != fp(gains_factory(400.0, 40.0))
    # lambdas with their gains in the code: the constants
    low = lambda setup: ComputedTorque(setup.nominal, 25.0, 10.0)  # noqa: E731
    high = lambda setup: ComputedTorque(setup.nominal, 400.0, 40.0)  # noqa: E731
    assert fp(low) != fp(high)
    # an edited body under the same name, and a module-level constant it reads
    body = "def f(setup):\n    return ComputedTorque(setup.nominal, {}, KD)\n"
    assert fp(factory_from_source(body.format(25.0), {"KD": 10.0})) == fp(
        factory_from_source(body.format(25.0), {"KD": 10.0})
    )
    assert fp(factory_from_source(body.format(25.0), {"KD": 10.0})) != fp(
        factory_from_source(body.format(36.0), {"KD": 10.0})
    )
    assert fp(factory_from_source(body.format(25.0), {"KD": 10.0})) != fp(
        factory_from_source(body.format(25.0), {"KD": 12.0})
    )
    # a module-level model it uses
    on_arm = "def f(setup):\n    return ComputedTorque(ARM, setup.kp, setup.kd)\n"
    arm = load_robot("planar2dof")
    assert fp(factory_from_source(on_arm, {"ARM": arm})) != fp(
        factory_from_source(on_arm, {"ARM": arm.with_payload(1.0)})
    )
    # partials and callable instances: their arguments and attributes
    assert fp(functools.partial(ct_with, kp=25.0, kd=10.0)) == fp(
        functools.partial(ct_with, kp=25.0, kd=10.0)
    )
    assert fp(functools.partial(ct_with, kp=25.0, kd=10.0)) != fp(
        functools.partial(ct_with, kp=25.0, kd=12.0)
    )
    assert fp(GainsCT(25.0, 10.0)) == fp(GainsCT(25.0, 10.0))
    assert fp(GainsCT(25.0, 10.0)) != fp(GainsCT(25.0, 12.0))


def test_a_rerun_with_other_gains_is_refused_instead_of_loading_the_other_rows(tmp_path):
    quick(mine(gains_factory(25.0, 10.0)), directory=tmp_path)
    with pytest.raises(StudyDirectoryError, match="another study"):
        quick(mine(gains_factory(400.0, 40.0)), directory=tmp_path)


FINGERPRINT_SCRIPT = """
import functools, sys
import numpy as np
sys.path.insert(0, {tests!r})
from test_study_inputs import GainsCT, ct_with, mine
from ctkit.study import Study, grid
from ctkit.trajectory import Sinusoid
print(mine(functools.partial(ct_with, kp=25.0, kd=10.0)).fingerprint())
print(mine(GainsCT(25.0, 10.0)).fingerprint())
reference = Sinusoid(0.1, np.pi, phase=np.linspace(0.0, 1.0, 2))
print(Study("planar2dof", grid(), 0.1, reference=reference).fingerprint())
"""


def test_partial_instance_and_reference_fingerprints_are_the_same_in_a_new_process(tmp_path):
    script = FINGERPRINT_SCRIPT.format(tests=str(Path(__file__).parent))
    runs = [
        subprocess.run(
            [sys.executable, "-c", script], capture_output=True, text=True, check=True, cwd=tmp_path
        ).stdout.split()
        for _ in range(2)
    ]
    assert len(runs[0]) == 3
    assert runs[0] == runs[1]
    assert len(set(runs[0])) == 3


# ------------------------------------------------------------------------------ validation


@pytest.mark.parametrize(
    ("name", "value", "requirement"),
    [
        ("payload", -1.0, r"must be >= 0 \[kg\]"),
        ("payload", math.nan, "finite"),
        ("payload", math.inf, "finite"),
        ("perturbation", -0.1, r"must be >= 0"),
        ("perturbation", math.nan, "finite"),
        ("inertia_scale", 0.0, "must be > 0"),
        ("inertia_scale", -1.0, "must be > 0"),
        ("omega_n", 0.0, r"must be > 0 \[rad/s\]"),
        ("omega_n", math.inf, "finite"),
        ("zeta", -1.0, "must be > 0"),
        ("dt", 0.0, r"must be > 0 \[s\]"),
        ("seed", 1.5, "integer"),
        ("seed", "a", "number"),
        ("seed", -1, "must be >= 0"),
        ("disturbance", math.nan, "finite"),
        ("payload", None, "number"),
        ("payload", True, "number"),
    ],
)
def test_a_bad_scenario_value_is_refused_at_construction_naming_the_scenario(
    name, value, requirement
):
    scenarios = [{}, {}, {}, {name: value}]
    with pytest.raises(InvalidParameterError, match=f"scenario 3: {name} = .*{requirement}"):
        Study("planar2dof", scenarios, DURATION)
    with pytest.raises(InvalidParameterError, match=f"{name} = .*{requirement}"):
        grid(**{name: value})


def test_negative_payload_message_is_exact():
    with pytest.raises(InvalidParameterError) as refused:
        Study("planar2dof", [{}, {}, {}, {"payload": -1.0}], DURATION)
    assert str(refused.value) == "scenario 3: payload = -1.0: must be >= 0 [kg]"


@pytest.mark.parametrize(
    ("options", "error", "match"),
    [
        ({"robot": "nosuch"}, RobotNotFoundError, "planar2dof"),
        ({"integrator": "rk45"}, InvalidParameterError, "integrator"),
        ({"initial_error": [0.1, 0.2, 0.3]}, ShapeError, "initial_error"),
        ({"initial_error": math.nan}, InvalidParameterError, "initial_error"),
        ({"torque_limit": -1.0}, InvalidParameterError, "torque_limit"),
        ({"torque_limit": [1.0, 2.0, 3.0]}, ShapeError, "torque_limit"),
        ({"max_state": -1.0}, InvalidParameterError, "max_state"),
        ({"scenarios": grid(dt=0.1)}, InvalidParameterError, "scenario 0: dt .*duration"),
        ({"scenarios": [1]}, InvalidParameterError, "scenario 0 = 1: expected a mapping"),
        ({"scenarios": {"payload": 1.0}}, InvalidParameterError, "list of scenarios"),
        ({"controllers": {"exact CT": 3}}, InvalidParameterError, "factory"),
    ],
)
def test_bad_settings_are_refused_at_construction(options, error, match):
    settings: dict[str, Any] = {"robot": "planar2dof", "scenarios": grid(), "duration": DURATION}
    settings.update(options)
    with pytest.raises(error, match=match):
        Study(**settings)


def test_numpy_scalars_are_values_and_bad_axes_name_the_argument():
    assert [s["seed"] for s in grid(seed=np.int64(3))] == [3]
    assert [s["payload"] for s in grid(payload=np.float64(1.5))] == [1.5]
    assert [s["payload"] for s in grid(payload=np.array([0.0, 2.0]))] == [0.0, 2.0]
    assert len(random_sample(np.int64(3), payload=(0.0, 1.0))) == 3
    assert Study("planar2dof", grid(), DURATION, batch_size=np.int64(4)).batch_size == 4
    with pytest.raises(InvalidParameterError, match=r"payload .*finite bounds"):
        random_sample(3, payload=(0.0, math.inf))
    with pytest.raises(InvalidParameterError, match=r"payload .*list of values"):
        grid(payload=object())


def test_random_sample_refuses_a_seed_range_and_draws_one_seed_per_scenario():
    for seeds in ([1, 2, 3], (0, 10), 1.5):
        with pytest.raises(InvalidParameterError, match=r"grid\(seed="):
            random_sample(3, perturbation=0.1, seed=seeds)  # type: ignore[arg-type]
    drawn = [s["seed"] for s in random_sample(3, perturbation=0.1, seed=7)]
    assert len(set(drawn)) == 3
    assert drawn == [s["seed"] for s in random_sample(3, perturbation=0.1, seed=7)]


def test_threads_are_checked_before_any_batch_runs():
    with pytest.raises(InvalidParameterError, match="threads"):
        run_study(Study("planar2dof", grid(), DURATION), progress=False, threads=0)


# ------------------------------------------------------------------------------ typed CSV


def named_controllers_study() -> Study:
    controllers = {
        "1": lambda setup: ComputedTorque(setup.nominal, setup.kp, setup.kd),
        "2": lambda setup: ComputedTorque(setup.plant, setup.kp, setup.kd),
    }
    return Study(
        "planar2dof",
        grid(controller=["1", "2"], payload=[0.0, 0.5]),
        DURATION,
        controllers=controllers,
        batch_size=2,
        initial_error=0.05,
    )


def assert_same_table(actual: StudyTable, expected: StudyTable) -> None:
    assert list(actual.columns) == list(expected.columns)
    for name, values in expected.columns.items():
        assert actual[name].dtype == values.dtype, name
        if values.dtype == object:
            assert actual[name].tolist() == values.tolist(), name
        else:
            np.testing.assert_array_equal(actual[name], values, err_msg=name)


def test_names_that_look_like_numbers_survive_csv_and_resume(tmp_path):
    study = named_controllers_study()
    fresh = quick(study)
    assert fresh["controller"].tolist() == ["1", "1", "2", "2"]
    first = quick(study, directory=tmp_path)
    resumed = run_study(study, directory=tmp_path, progress=False, threads=1)
    assert resumed.batches_loaded == 2
    (tmp_path / "batch-00001.csv").unlink()
    with pytest.warns(StudyResumeWarning, match="batch-00001.csv: missing"):
        partly = run_study(study, directory=tmp_path, progress=False, threads=1)
    assert (partly.batches_loaded, partly.batches_run) == (1, 1)
    for table in (first, resumed.table, partly.table):
        assert_same_table(table, fresh)
        assert len(table.where(controller="1")) == 2
    assert_same_table(StudyTable.from_csv(fresh.to_csv(tmp_path / "t.csv")), fresh)


def test_a_csv_without_quoted_names_still_reads_the_name_columns_as_names(tmp_path):
    old = tmp_path / "old.csv"
    old.write_text("scenario,controller,status,rms_error\n0,1,completed,0.5\n1,2,diverged,nan\n")
    table = StudyTable.from_csv(old)
    assert table["controller"].tolist() == ["1", "2"]
    assert table["status"].tolist() == ["completed", "diverged"]
    np.testing.assert_array_equal(table["scenario"], [0.0, 1.0])
    assert np.isnan(table["rms_error"][1])


# ------------------------------------------------------------------------------ the store


def two_batches() -> Study:
    return Study("planar2dof", grid(payload=[0.0, 1.0]), DURATION, batch_size=1)


@pytest.mark.parametrize("content", ["", "{", "[1, 2]"])
def test_an_unreadable_manifest_without_batches_is_rebuilt_with_a_warning(tmp_path, content):
    # (ctkit <= 0.x refused the directory: "not a study manifest ... delete it")
    (tmp_path / "manifest.json").write_text(content)
    with pytest.warns(StudyManifestWarning, match="manifest.json is damaged") as caught:
        result = run_study(two_batches(), directory=tmp_path, progress=False, threads=1)
    assert caught[0].filename == __file__  # pointed at the caller's run_study
    assert result.batches_run == 2
    assert json.loads((tmp_path / "manifest.json").read_text())["batches"] == [[0], [1]]


def test_a_directory_path_that_is_a_file_is_a_directory_error(tmp_path):
    path = tmp_path / "file"
    path.write_text("")
    with pytest.raises(StudyDirectoryError, match="is a file"):
        quick(two_batches(), directory=path)


def test_a_header_only_or_empty_batch_file_is_run_again(tmp_path):
    study = two_batches()
    expected = quick(study, directory=tmp_path)
    for content in ("scenario,status\n", ""):
        (tmp_path / "batch-00001.csv").write_text(content)
        with pytest.warns(StudyResumeWarning, match="batch-00001.csv: truncated"):
            again = run_study(study, directory=tmp_path, progress=False, threads=1)
        assert (again.batches_loaded, again.batches_run) == (1, 1)
        assert_same_table(again.table, expected)


def test_batch_files_of_another_study_are_refused_or_run_again(tmp_path):
    quick(two_batches(), directory=tmp_path / "a")
    # without a manifest, batch files cannot be matched to a study
    (tmp_path / "a" / "manifest.json").unlink()
    other = Study("planar2dof", grid(payload=[0.0, 2.0]), DURATION, batch_size=1)
    with pytest.raises(StudyDirectoryError, match="no manifest"):
        quick(other, directory=tmp_path / "a")
    # a file with the right scenario indices but another study's parameters: its checksum is
    # not the one the manifest recorded, so the batch runs again (never loads the other rows)
    expected = quick(other, directory=tmp_path / "b")
    foreign = (tmp_path / "a" / "batch-00001.csv").read_text()
    (tmp_path / "b" / "batch-00001.csv").write_text(foreign)
    with pytest.warns(StudyResumeWarning, match=r"batch-00001.csv: .*altered") as caught:
        again = run_study(other, directory=tmp_path / "b", progress=False, threads=1)
    assert (again.batches_loaded, again.batches_run) == (1, 1)
    assert list(again.batches_rerun) == [1]
    assert list(caught[0].message.reasons) == [1]  # type: ignore[union-attr]
    assert_same_table(again.table, expected)
    # a file holding another batch's scenarios
    (tmp_path / "b" / "batch-00001.csv").write_text(
        (tmp_path / "b" / "batch-00000.csv").read_text()
    )
    with pytest.warns(StudyResumeWarning, match="batch-00001.csv"):
        again = run_study(other, directory=tmp_path / "b", progress=False, threads=1)
    assert_same_table(again.table, expected)


def failing_first(setup: ScenarioSetup) -> Controller:
    if setup.parameters["payload"] == 0.0:
        raise RuntimeError("broken factory")
    return ComputedTorque(setup.nominal, setup.kp, setup.kd)


def test_a_study_stopped_before_any_batch_does_not_point_at_an_empty_table(tmp_path):
    study = Study(
        "planar2dof",
        grid(payload=[0.0, 1.0], controller="f"),
        DURATION,
        controllers={"f": failing_first},
        batch_size=1,
    )
    for directory in (None, tmp_path):
        with pytest.raises(StudyError, match="after 0 of 2 batches") as stopped:
            quick(study, directory=directory)
        assert stopped.value.table is None
        assert ".table" not in str(stopped.value)
