"""Sliding-mode control: the surface is reached despite a 25 % inertia estimate; boundary layers."""

from __future__ import annotations

import numpy as np
import pytest

import ctkit
from ctkit.controllers import SlidingMode
from ctkit.trajectory import Sinusoid

LAB_REFERENCE = Sinusoid(1.0, 1.0, phase=[0.0, np.pi / 2])  # q1 = sin t, q2 = cos t


@pytest.fixture(scope="module")
def lab_estimate(arm: ctkit.RobotModel) -> ctkit.ModelEstimate:
    return ctkit.ModelEstimate(arm, inertia=0.25, coriolis=0.75, gravity=0.75)


def run(arm: ctkit.RobotModel, controller: SlidingMode, dt: float = 1e-3) -> ctkit.SimulationResult:
    return ctkit.simulate(arm, controller, LAB_REFERENCE, 3.0, q0=np.zeros(2), dt=dt)


def late_residual(result: ctkit.SimulationResult) -> np.ndarray:
    """max |s| over the last second [rad/s], per joint."""
    return np.abs(result.signals["s"][result.t >= 2.0 - 1e-12]).max(axis=0)


def test_control_law_is_the_estimate_reference_torque_plus_the_switch(
    arm: ctkit.RobotModel, lab_estimate: ctkit.ModelEstimate
) -> None:
    controller = SlidingMode(lab_estimate, lam=[10.0, 4.0], k=[20.0, 5.0])
    q, v = np.array([0.3, -0.2]), np.array([0.5, 1.0])
    ref = LAB_REFERENCE.sample(0.7)
    lam = np.array([10.0, 4.0])
    e, e_dot = ref.q - q, ref.v - v
    s = e_dot + lam * e
    expected = (
        0.25 * arm.mass_matrix(q) @ (ref.a + lam * e_dot)
        + 0.75 * arm.coriolis_matrix(q, v) @ (ref.v + lam * e)
        + 0.75 * arm.gravity(q)
        + np.array([20.0, 5.0]) * np.sign(s)
    )
    np.testing.assert_allclose(controller.compute(0.7, q, v, ref), expected, atol=1e-12)
    np.testing.assert_allclose(controller.signals()["s"], s, atol=1e-15)
    tanh = SlidingMode(lab_estimate, 10.0, 20.0, switching="tanh", width=0.2)
    sat = SlidingMode(lab_estimate, 10.0, 20.0, switching="sat", width=0.2)
    s = e_dot + 10.0 * e
    layer = tanh.compute(0.7, q, v, ref) - SlidingMode(lab_estimate, 10.0, 0.0).compute(
        0.7, q, v, ref
    )
    np.testing.assert_allclose(layer, 20.0 * np.tanh(s / 0.2), atol=1e-12)
    saturated = sat.compute(0.7, q, v, ref) - tanh.compute(0.7, q, v, ref)
    np.testing.assert_allclose(
        saturated, 20.0 * (np.clip(s / 0.2, -1, 1) - np.tanh(s / 0.2)), atol=1e-12
    )


def test_sign_switching_drives_s_to_zero_despite_a_quarter_inertia_estimate(
    arm: ctkit.RobotModel, lab_estimate: ctkit.ModelEstimate
) -> None:
    # Without the switch the wrong model leaves s large; with it s stays in a band that the
    # zero-order hold makes O(K·dt/M): a quarter of the period, a quarter of the band.
    no_switch = late_residual(run(arm, SlidingMode(lab_estimate, 10.0, 0.0)))
    band = late_residual(run(arm, SlidingMode(lab_estimate, 10.0, 20.0)))
    finer = late_residual(run(arm, SlidingMode(lab_estimate, 10.0, 20.0), dt=2.5e-4))
    assert np.all(no_switch > 5.0)
    assert np.all(band < 0.15)
    assert np.all(finer < 0.4 * band)
    result = run(arm, SlidingMode(lab_estimate, 10.0, 20.0), dt=2.5e-4)
    assert np.all(result.metrics(window=(2.0, 3.0)).max_abs_error < 5e-3)


def test_with_the_exact_model_and_no_switch_the_energy_of_s_is_conserved(
    arm: ctkit.RobotModel,
) -> None:
    # M ṡ + C s = 0 and Ṁ − 2C skew-symmetric give d/dt (½ sᵀ M s) = 0.
    result = run(arm, SlidingMode(arm, 10.0, 0.0))
    s = result.signals["s"]
    energy = np.array(
        [0.5 * si @ arm.mass_matrix(qi) @ si for si, qi in zip(s, result.q, strict=True)]
    )
    # s(0) = ė + Λe = (1, 0) + 10·(0, 1) rad/s and M(0) = [[5, 2], [2, 1]] kg·m²
    assert energy[0] == pytest.approx(72.5)
    assert np.abs(energy - energy[0]).max() < 0.01 * energy[0]


def test_tanh_layer_trades_a_bounded_residual_for_less_chattering(
    arm: ctkit.RobotModel, lab_estimate: ctkit.ModelEstimate
) -> None:
    sign = run(arm, SlidingMode(lab_estimate, 10.0, 20.0))
    wide = run(arm, SlidingMode(lab_estimate, 10.0, 20.0, switching="tanh", width=1.0))
    thin = run(arm, SlidingMode(lab_estimate, 10.0, 20.0, switching="tanh", width=0.2))
    window = (2.0, 3.0)
    chattering = {
        name: r.metrics(window=window).torque_variation
        for name, r in (("sign", sign), ("wide", wide), ("thin", thin))
    }
    # the ideal switch jumps by up to 2K between samples; the layer is smooth
    assert np.all(chattering["sign"] > 5e3)
    assert np.all(chattering["wide"] < 1e-2 * chattering["sign"])
    assert np.all(chattering["thin"] < 1e-2 * chattering["sign"])
    # the residual: larger than the switch's on the joint with the larger model error, inside
    # the layer, and proportional to its width (|s| ≈ ε·atanh(d/K) for a model error d)
    residual_wide, residual_thin = late_residual(wide), late_residual(thin)
    assert residual_wide[0] > 3.0 * late_residual(sign)[0]
    assert np.all(residual_wide < 1.0)
    assert np.all(residual_thin < 0.2)
    np.testing.assert_allclose(residual_thin / residual_wide, 0.2, rtol=0.25)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"switching": "sign", "width": 0.1}, "no boundary layer"),
        ({"switching": "tanh"}, "needs the boundary-layer width"),
        ({"switching": "sat", "width": 0.0}, "must be > 0"),
        ({"switching": "relay"}, "expected one of"),
        ({"lam": 0.0}, "positive definite"),
        ({"k": -1.0}, "positive semidefinite"),
    ],
)
def test_invalid_arguments_raise_with_the_fix(
    arm: ctkit.RobotModel, kwargs: dict[str, object], match: str
) -> None:
    arguments: dict[str, object] = {"lam": 10.0, "k": 20.0, **kwargs}
    with pytest.raises(ctkit.InvalidParameterError, match=match):
        SlidingMode(arm, **arguments)  # type: ignore[arg-type]
