import numpy as np
import pytest

import ctkit
from ctkit.exceptions import InvalidParameterError
from ctkit.identification.estimate import ModelEstimate, as_estimate

FACTORS = [(1.0, 1.0, 1.0), (0.25, 0.75, 0.75), (0.5, 0.5, 0.2), (1.0, 0.0, 0.0), (2.0, 1.0, 0.0)]


@pytest.fixture(scope="module", params=["planar2dof", "panda", "kinova"])
def arm(request: pytest.FixtureRequest) -> ctkit.RobotModel:
    return ctkit.load_robot(request.param)


def _state(arm: ctkit.RobotModel, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return arm.random_configuration(seed), rng.normal(size=arm.nv), rng.normal(size=arm.nv)


@pytest.mark.parametrize(("alpha_m", "alpha_c", "alpha_g"), FACTORS)
def test_terms_are_the_scaled_model_terms(
    arm: ctkit.RobotModel, alpha_m: float, alpha_c: float, alpha_g: float
) -> None:
    estimate = ModelEstimate(arm, inertia=alpha_m, coriolis=alpha_c, gravity=alpha_g)
    for seed in range(3):
        q, v, a = _state(arm, seed)
        mass, coriolis, g = arm.mass_matrix(q), arm.coriolis_matrix(q, v), arm.gravity(q)
        expected = alpha_m * mass @ a + alpha_c * coriolis @ v + alpha_g * g
        np.testing.assert_allclose(estimate.mass_matrix(q), alpha_m * mass, atol=1e-12)
        np.testing.assert_allclose(estimate.gravity(q), alpha_g * g, atol=1e-12)
        np.testing.assert_allclose(estimate.coriolis_matrix(q, v), alpha_c * coriolis, atol=1e-12)
        np.testing.assert_allclose(
            estimate.nonlinear_effects(q, v), alpha_c * coriolis @ v + alpha_g * g, atol=1e-10
        )
        np.testing.assert_allclose(estimate.inverse_dynamics(q, v, a), expected, atol=1e-10)
        v_ref = v[::-1].copy()
        np.testing.assert_allclose(
            estimate.reference_torque(q, v, v_ref, a),
            alpha_m * mass @ a + alpha_c * coriolis @ v_ref + alpha_g * g,
            atol=1e-10,
        )


def test_exact_estimate_is_the_model_to_round_off(arm: ctkit.RobotModel) -> None:
    estimate = as_estimate(arm)
    assert estimate.is_exact
    assert estimate.name == arm.name
    q, v, a = _state(arm, 7)
    np.testing.assert_array_equal(estimate.inverse_dynamics(q, v, a), arm.inverse_dynamics(q, v, a))
    assert as_estimate(estimate) is estimate


def test_name_and_repr_show_the_scalings() -> None:
    arm = ctkit.load_robot("planar2dof")
    estimate = ctkit.ModelEstimate(arm, inertia=0.25, coriolis=0.75, gravity=0.0)
    assert estimate.name == "planar2dof (M×0.25, C×0.75, g×0)"
    assert "inertia=0.25" in repr(estimate)
    assert not estimate.is_exact


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"inertia": 0.0}, "inertia"),
        ({"inertia": -1.0}, "inertia"),
        ({"coriolis": -0.1}, "coriolis"),
        ({"gravity": float("nan")}, "gravity"),
        ({"gravity": "heavy"}, "gravity"),
    ],
)
def test_bad_factors_are_refused_by_name(kwargs: dict[str, object], parameter: str) -> None:
    arm = ctkit.load_robot("planar2dof")
    with pytest.raises(InvalidParameterError, match=parameter) as info:
        ModelEstimate(arm, **kwargs)  # type: ignore[arg-type]
    assert info.value.parameter == parameter


def test_only_models_are_estimated() -> None:
    with pytest.raises(InvalidParameterError, match="RobotModel"):
        ModelEstimate("panda")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="ModelEstimate"):
        as_estimate(42)  # type: ignore[arg-type]


def test_computed_torque_on_an_exact_estimate_equals_computed_torque() -> None:
    from ctkit.controllers import ComputedTorque
    from ctkit.trajectory import Sinusoid

    arm = ctkit.load_robot("panda")
    reference = Sinusoid(0.2, 2.0, offset=arm.home())
    exact = ctkit.simulate(arm, ComputedTorque(arm, 100.0, 20.0), reference, 0.2)
    approximate = ctkit.simulate(
        arm, ComputedTorque(ModelEstimate(arm, 1.0, 1.0, 1.0), 100.0, 20.0), reference, 0.2
    )
    np.testing.assert_allclose(approximate.tau, exact.tau, rtol=0, atol=1e-9)
    np.testing.assert_allclose(approximate.q, exact.q, rtol=0, atol=1e-12)
    scaled = ctkit.simulate(
        arm, ComputedTorque(ModelEstimate(arm, 0.5, 0.5, 0.5), 100.0, 20.0), reference, 0.2
    )
    assert np.abs(scaled.error).max() > 10 * np.abs(exact.error).max()
