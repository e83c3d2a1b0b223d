"""Plant terms (ctkit.sim.terms): a run's own term reaches every integrator and both loops.

The worked example of docs/architecture.md (a linear joint spring) is run from the page itself;
its force −k (q − q₀) is checked against the same force given as a state-dependent disturbance
τ_D = k (q − q₀) (an oracle: the plant adds τ − τ_D, the term τ + (−τ_D), the same bits), and a
term with state against its closed form.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.controllers import PDGravity
from ctkit.exceptions import InvalidParameterError
from ctkit.sim.compiled import engine, kernel_status, unsupported_reason
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.sim.terms import Samples, Term
from ctkit.trajectory import SetPoint

PAGE = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"
K, TARGET = 5.0, [0.3, -0.2]


def _example() -> dict[str, Any]:
    """The namespace of the page's worked example (the block that defines JointSpring)."""
    blocks = re.findall(r"^```python\n(.*?)^```", PAGE.read_text(), flags=re.DOTALL | re.M)
    code = next(block for block in blocks if "class JointSpring(Term)" in block)
    namespace: dict[str, Any] = {"__name__": "architecture_example"}
    exec(compile(code, str(PAGE), "exec"), namespace)
    return namespace


EXAMPLE = _example()


def _spring() -> Term:
    return EXAMPLE["JointSpring"](K, np.zeros(2))  # type: ignore[no-any-return]


def _controller(arm: ctkit.RobotModel) -> PDGravity:
    return PDGravity(arm, kp=50.0, kd=10.0)


def _as_load(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    return K * (q - 0.0)


@pytest.mark.parametrize("integrator", ["euler", "rk4", "adaptive"])
def test_the_documented_spring_reaches_every_integrator(integrator: str) -> None:
    arm = ctkit.load_robot("planar2dof")
    options: dict[str, Any] = {"integrator": integrator, "dt": 2e-3}
    with engine("python"):
        spring = ctkit.simulate(
            arm, _controller(arm), SetPoint(TARGET), 0.1, terms=[_spring()], **options
        )
        oracle = ctkit.simulate(
            arm, _controller(arm), SetPoint(TARGET), 0.1, disturbance=_as_load, **options
        )
        free = ctkit.simulate(arm, _controller(arm), SetPoint(TARGET), 0.1, **options)
    np.testing.assert_array_equal(spring.q, oracle.q)
    np.testing.assert_array_equal(spring.v, oracle.v)
    assert not np.allclose(spring.q, free.q)  # the spring acts
    np.testing.assert_allclose(spring.signals["spring_torque"], -K * spring.q, rtol=0, atol=0)


def test_the_spring_reaches_the_batch_as_the_serial_run() -> None:
    arm = ctkit.load_robot("planar2dof")
    spring = _spring()
    with engine("python"):
        batch = ctkit.simulate_batch(
            arm,
            [_controller(arm), _controller(arm)],
            [SetPoint(TARGET), SetPoint([0.0, 0.4])],
            0.1,
            terms=[spring],
        )
        serial = ctkit.simulate(arm, _controller(arm), SetPoint([0.0, 0.4]), 0.1, terms=[spring])
    np.testing.assert_allclose(batch[1].q, serial.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        batch[1].signals["spring_torque"], serial.signals["spring_torque"], atol=1e-11
    )


def test_the_kernel_names_the_term_and_leaves_the_run_to_python() -> None:
    arm = ctkit.load_robot("planar2dof")
    spec = build_spec(arm, _controller(arm), SetPoint(TARGET), 0.1, RunOptions(terms=[_spring()]))
    reason = unsupported_reason(spec)
    assert reason is not None
    assert "JointSpring" in reason
    assert (
        unsupported_reason(build_spec(arm, _controller(arm), SetPoint(TARGET), 0.1, RunOptions()))
        is None
        or not kernel_status().available
    )
    with engine("auto"):
        result = ctkit.simulate(arm, _controller(arm), SetPoint(TARGET), 0.1, terms=[_spring()])
    assert result.engine == "python"
    if kernel_status().available:
        with engine("compiled"), pytest.raises(InvalidParameterError, match="JointSpring"):
            ctkit.simulate(arm, _controller(arm), SetPoint(TARGET), 0.1, terms=[_spring()])


class FirstOrderLag(Term):
    """A state x with ẋ = (1 − x)/T and no force: x(t) = 1 − e^{−t/T} (the closed form)."""

    name = "lag"
    has_state = True
    acts = False

    def __init__(self, time_constant: float) -> None:
        self.time_constant = time_constant

    def initial_state(self, lead: tuple[int, ...]) -> np.ndarray:
        return np.zeros((*lead, 1))

    def rate(self, t: float, q: Any, v: Any, x: np.ndarray, u: Any) -> np.ndarray:
        return (1.0 - x) / self.time_constant

    def signals(self, samples: Samples) -> dict[str, np.ndarray]:
        return {"lag": samples.states["lag"][:, 0]}


@pytest.mark.parametrize(
    ("integrator", "tolerance"), [("euler", 1e-12), ("rk4", 1e-9), ("adaptive", 1e-8)]
)
def test_a_term_state_is_integrated_with_the_plant(integrator: str, tolerance: float) -> None:
    arm = ctkit.load_robot("planar2dof")
    lag = FirstOrderLag(0.05)
    with engine("python"):
        serial = ctkit.simulate(
            arm,
            _controller(arm),
            SetPoint(TARGET),
            0.1,
            integrator=integrator,
            terms=[lag],  # type: ignore[arg-type]
        )
        batch = ctkit.simulate_batch(
            arm,
            [_controller(arm)] * 1,
            SetPoint(TARGET),
            0.1,
            integrator=integrator,
            terms=[lag],  # type: ignore[typeddict-item]
        )
    exact = 1.0 - np.exp(-serial.t / 0.05)
    if integrator == "euler":  # explicit Euler's own closed form, x_k = 1 − (1 − h/T)^k
        exact = 1.0 - (1.0 - 1e-3 / 0.05) ** np.arange(serial.t.size)
    np.testing.assert_allclose(serial.signals["lag"], exact, atol=tolerance)
    np.testing.assert_allclose(batch[0].signals["lag"], serial.signals["lag"], atol=1e-12)


def test_terms_must_be_terms() -> None:
    arm = ctkit.load_robot("planar2dof")
    with pytest.raises(InvalidParameterError, match="terms"):
        ctkit.simulate(arm, _controller(arm), SetPoint(TARGET), 0.1, terms=[object()])  # type: ignore[list-item]


def test_one_classification_of_a_run_end() -> None:
    """checks.classify: the status, message and error every loop gives an end."""
    from ctkit.exceptions import NonFiniteError, SimulationDivergedError, SimulationError
    from ctkit.sim.checks import INTERRUPTED, classify

    arm = ctkit.load_robot("planar2dof")
    spec = build_spec(arm, _controller(arm), SetPoint(TARGET), 0.1, RunOptions())
    assert classify("completed", spec, 101, 0.1)[:2] == ("completed", "")
    assert classify("interrupted", spec, 5, 0.004)[:2] == ("interrupted", INTERRUPTED)
    diverged = classify("diverged", spec, 5, 0.005, reason="why")
    assert diverged[:2] == ("diverged", "diverged at t = 0.005 s")
    assert diverged.error is not None
    error = diverged.error(None)  # type: ignore[arg-type]
    assert isinstance(error, SimulationDivergedError)
    assert error.time == 0.005
    assert "(why)" in str(error)
    assert "t = 0.004 s" in str(error)
    refused = classify("nonfinite", spec, 3, 0.002, command=np.array([0.0, np.nan]))
    assert refused.status == "failed"
    assert "nan" in refused.message.lower()
    assert refused.error is not None
    assert isinstance(refused.error(None), NonFiniteError)
    failed = classify("failed", spec, 3, 0.002, reason="ValueError: boom")
    assert failed[:2] == ("failed", "ValueError: boom")
    assert failed.error is not None
    assert isinstance(failed.error(None), SimulationError)
    with pytest.raises(InvalidParameterError, match="command"):
        classify("nonfinite", spec, 3, 0.002, command=np.zeros(2))
    with pytest.raises(InvalidParameterError, match="end"):
        classify("exploded", spec, 3, 0.002)
