"""ctkit's errors pickle as themselves (a study's worker sends them back to the caller)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import ctkit
from ctkit import exceptions as errors
from ctkit.controllers import ComputedTorque
from ctkit.controllers.batched import ControllerRowError
from ctkit.study import MissingDependencyError, StudyDirectoryError, StudyError, StudyTable
from ctkit.trajectory import SetPoint


def short_result(lab: ctkit.RobotModel) -> ctkit.SimulationResult:
    return ctkit.simulate(lab, ComputedTorque(lab, 100.0, 20.0), SetPoint([0.1, 0.2]), 0.05)


@pytest.mark.parametrize(
    "error",
    [
        errors.InvalidParameterError("dt", -1.0, "must be > 0 [s]"),
        errors.ShapeError("q0", "(2,)", (3,)),
        errors.FrameNotFoundError("tool", ["base", "tip"], "planar2dof"),
        errors.JointNotFoundError("elbow", ["joint1", "joint2"]),
        errors.RobotNotFoundError("pandaa", ["panda", "ur5"]),
        errors.RobotLoadError("arm.urdf", "no such file"),
        errors.UnstableGainsError("Kd > 0", [1], "joint 2 has Kd = -1"),
        errors.SimulationError("stopped"),
        StudyError("the study stopped", StudyTable.from_rows([{"scenario": 0, "rms": 0.5}])),
        StudyDirectoryError("holds another study"),
    ],
    ids=lambda error: type(error).__name__,
)
def test_an_error_pickles_with_its_message_type_and_attributes(error: Exception) -> None:
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is type(error)
    assert str(copy) == str(error)
    assert copy.args == error.args
    assert sorted(vars(copy)) == sorted(vars(error))
    for name, value in vars(error).items():
        if isinstance(value, StudyTable):
            np.testing.assert_array_equal(vars(copy)[name]["rms"], value["rms"])
        elif not isinstance(value, np.ndarray):
            assert vars(copy)[name] == value, name


def test_simulation_errors_pickle_with_their_short_results(lab: ctkit.RobotModel) -> None:
    result = short_result(lab)
    diverged = errors.SimulationDivergedError("diverged", 0.04, result)
    batch = errors.BatchSimulationError("scenario 1 failed", [1], [result, result])
    for error in (diverged, batch):
        copy = pickle.loads(pickle.dumps(error))
        assert str(copy) == str(error)
        assert copy.result is not None
        np.testing.assert_array_equal(copy.result.q, result.q)
    copy = pickle.loads(pickle.dumps(batch))
    assert copy.scenarios == [1]
    assert len(copy.results) == 2
    assert pickle.loads(pickle.dumps(diverged)).time == 0.04


def test_attributes_that_do_not_pickle_travel_as_their_repr(lab: ctkit.RobotModel) -> None:
    controller = ComputedTorque(lab, 100.0, 20.0)  # holds Pinocchio's bound functions
    row = ControllerRowError(1, controller, "compute")
    refused = errors.InvalidParameterError("factory", lambda s: s, "must be a module function")
    for error in (row, refused):
        copy = pickle.loads(pickle.dumps(error))
        assert type(copy) is type(error)
        assert str(copy) == str(error)
    assert pickle.loads(pickle.dumps(row)).controller == repr(controller)
    assert pickle.loads(pickle.dumps(row)).row == 1


def test_a_missing_dependency_keeps_the_module_name() -> None:
    error = MissingDependencyError("needs dask.distributed")
    error.name = "dask.distributed"
    assert pickle.loads(pickle.dumps(error)).name == "dask.distributed"
