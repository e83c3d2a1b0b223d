"""Robots the test modules share, each loaded once per module that asks for it."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

import ctkit

ROTOR_INERTIA = 0.5
"""Inertia of the ``rotor`` fixture's link about its joint axis [kg·m²]."""


@pytest.fixture(scope="module")
def lab() -> ctkit.RobotModel:
    """The bundled 2-DOF lab arm (1 kg point masses at the tips of two 1 m links)."""
    return ctkit.load_robot("planar2dof")


@pytest.fixture(scope="module")
def arm(lab: ctkit.RobotModel) -> ctkit.RobotModel:
    """The lab arm, under the name the controller tests use."""
    return lab


@pytest.fixture(scope="module")
def panda() -> ctkit.RobotModel:
    """The Panda from example-robot-data (fingers locked)."""
    return ctkit.load_robot("panda")


@pytest.fixture(scope="module")
def rotor() -> ctkit.RobotModel:
    """One revolute joint about the vertical axis: constant inertia 0.5 kg·m², no gravity torque."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    body = pin.Inertia(1.0, np.zeros(3), np.diag([0.1, 0.1, ROTOR_INERTIA]))
    model.appendBodyToJoint(joint, body, pin.SE3.Identity())
    model.addBodyFrame("link1", joint, pin.SE3.Identity(), 0)
    return ctkit.RobotModel(model, name="rotor")


def failing_load(after: float) -> Callable[[float, np.ndarray, np.ndarray], np.ndarray]:
    """A disturbance τ_D = (1, 1) N·m that raises once t > ``after`` [s] (a sensor unplugged)."""

    def load(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if t > after:
            raise RuntimeError("load cell unplugged")
        return np.ones(2)

    return load


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    """Say at the end of the run when the browser tests were skipped for want of Chromium."""
    skipped = terminalreporter.stats.get("skipped", [])
    browser = [r for r in skipped if "chromium" in str(getattr(r, "longrepr", "")).lower()]
    if browser:
        terminalreporter.write_sep("=", "browser tests skipped", yellow=True)
        terminalreporter.write_line(
            f"{len(browser)} tests that render the HTML replay in headless Chromium were skipped: "
            "chromium is not installed. Install Debian's package (apt-get install chromium) to "
            "run them; .ci/run installs it."
        )
