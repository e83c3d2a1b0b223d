"""The sampled CT-PD loop with command delay, measurement delay and a velocity estimator.

:func:`ctkit.gains.sampled_ct_eigenvalues` lifts the loop to one linear map; here it is held
to the Jury criterion's closed form without delay, to a discrete simulation of the same loop
written out by hand below (the exact ZOH double integrator, the delay line and the estimators'
recursions of the sensing contract, none of them through a state-space model), and to
``ctkit.simulate`` with ``sensors=`` and ``delay=`` on a plant that is exactly a double
integrator under computed torque (one joint of constant inertia, no gravity torque, no
friction, the controller's model the plant).

The decay is measured as the rate σ = −ln ρ / T [1/s] (ρ the decay factor per period, from the
peaks of |e| over the run's tail), held to 1 % (a stricter test than ρ to 1 %: ρ is near 1);
the stability boundary as the Kp where the measured ρ crosses 1 (interpolated between runs at
0.99 and 1.01 times the predicted limit, which must decay and grow), held to 1 %.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.exceptions import InvalidParameterError, ShapeError, UnstableGainsError
from ctkit.gains import (
    ct_stability_limit,
    sampled_ct_decay_factor,
    sampled_ct_eigenvalues,
)

PERIOD = 0.01  # [s]
Q0 = 0.1  # the initial error [rad]

# --- velocity estimators: the contract's recursions, and their (A, B, C, D) derived by hand --


class BackwardDifference:
    """v̂_k = (q̃_k − q̃_{k−1}) / T; state s = q̃_{k−1}."""

    def discrete_state_space(self, period: float) -> tuple[Any, Any, Any, Any]:
        return np.array([[0.0]]), np.array([1.0]), np.array([-1.0 / period]), 1.0 / period


class LowPassDifference:
    """v̂_k = a v̂_{k−1} + (1 − a)(q̃_k − q̃_{k−1}) / T, a = exp(−ω_c T); s = (q̃_{k−1}, v̂_{k−1})."""

    def __init__(self, cutoff: float) -> None:
        self.cutoff = cutoff

    def discrete_state_space(self, period: float) -> tuple[Any, Any, Any, Any]:
        a = math.exp(-self.cutoff * period)
        g = (1.0 - a) / period
        return np.array([[0.0, 0.0], [-g, a]]), np.array([1.0, g]), np.array([-g, a]), g


class AlphaBetaTracker:
    """p = x̂ + T v̂; r = q̃ − p; x̂ ← p + α r; v̂ ← v̂ + (β/T) r; s = (x̂_{k−1}, v̂_{k−1})."""

    def __init__(self, alpha: float, beta: float) -> None:
        self.alpha, self.beta = alpha, beta

    def discrete_state_space(self, period: float) -> tuple[Any, Any, Any, Any]:
        al, be, T = self.alpha, self.beta, period
        A = np.array([[1.0 - al, (1.0 - al) * T], [-be / T, 1.0 - be]])
        return A, np.array([al, be / T]), np.array([-be / T, 1.0 - be]), be / T


ESTIMATORS: dict[str, Any] = {
    "measured": None,
    "backward": BackwardDifference(),
    "lowpass": LowPassDifference(50.0),
    "alphabeta": AlphaBetaTracker(0.5, 0.2),
}


def simulate_by_hand(
    kp: float,
    kd: float,
    steps: int,
    *,
    delay: int = 0,
    measurement_delay: int = 0,
    velocity: str = "measured",
    period: float = PERIOD,
) -> np.ndarray:
    """The sampled loop, sample by sample: the error e_k = 0 − q_k for a set point at 0.

    Plant: q_{k+1} = q_k + T v_k + (T²/2) a_k, v_{k+1} = v_k + T a_k (the ZOH double integrator),
    a_k = u_{k−d} (0 before the first command). Sensor: q̃_k = q_{k−m} (q_0 while k < m), the
    velocity v_{k−m} or the estimator's, started at rest on q̃_0. Law: u_k = Kp (0 − q̃_k) +
    Kd (0 − ṽ_k).
    """
    T = period
    q, v = Q0, 0.0
    true_q: list[float] = []
    true_v: list[float] = []
    commands: list[float] = []
    previous = x_hat = v_hat = 0.0
    errors = np.empty(steps)
    for k in range(steps):
        true_q.append(q)
        true_v.append(v)
        errors[k] = -q
        sample = max(k - measurement_delay, 0)
        q_meas = true_q[sample]
        if velocity == "measured":
            v_meas = true_v[sample]
        elif k == 0:  # every estimator starts at rest on the first measurement
            previous, x_hat, v_hat, v_meas = q_meas, q_meas, 0.0, 0.0
        elif velocity == "backward":
            v_meas = (q_meas - previous) / T
            previous = q_meas
        elif velocity == "lowpass":
            a = math.exp(-ESTIMATORS["lowpass"].cutoff * T)
            v_hat = a * v_hat + (1.0 - a) * (q_meas - previous) / T
            previous = q_meas
            v_meas = v_hat
        else:
            tracker = ESTIMATORS["alphabeta"]
            predicted = x_hat + T * v_hat
            residual = q_meas - predicted
            x_hat = predicted + tracker.alpha * residual
            v_hat = v_hat + tracker.beta / T * residual
            v_meas = v_hat
        commands.append(kp * (0.0 - q_meas) + kd * (0.0 - v_meas))
        applied = commands[k - delay] if k >= delay else 0.0
        q, v = q + T * v + 0.5 * T * T * applied, v + T * applied
    return errors


def measured_decay_factor(errors: np.ndarray, start: int) -> float:
    """ρ per sample from the tail ``errors[start:]``: the slope of log |e| at the peaks of |e|.

    An oscillating error is fitted at its local maxima, a monotone one at every sample.
    """
    tail = np.abs(np.asarray(errors[start:], dtype=float))
    inner = np.flatnonzero((tail[1:-1] > tail[:-2]) & (tail[1:-1] >= tail[2:])) + 1
    index = inner if inner.size >= 4 else np.arange(tail.size)
    slope = np.polyfit(index.astype(float), np.log(tail[index]), 1)[0]
    return float(np.exp(slope))


def decay_rate(rho: float, period: float = PERIOD) -> float:
    """σ = −ln ρ / T [1/s]."""
    return -math.log(rho) / period


def boundary_from_runs(
    limit: float, run: Any, steps: int, zeta: float = 1.0
) -> tuple[float, float, float]:
    """The measured ρ at 0.99 and 1.01 times the limit ``limit`` [1/s²], and where it crosses 1.

    ``run(kp, kd, steps)`` gives the error samples; the crossing is interpolated linearly in
    ln ρ against Kp.
    """
    rhos = []
    gains = (0.99 * limit, 1.01 * limit)
    for kp in gains:
        rhos.append(measured_decay_factor(run(kp, 2.0 * zeta * math.sqrt(kp), steps), steps // 2))
    low, high = math.log(rhos[0]), math.log(rhos[1])
    crossing = gains[0] + (gains[1] - gains[0]) * (0.0 - low) / (high - low)
    return rhos[0], rhos[1], crossing


# --- the model itself -----------------------------------------------------------------------


def test_without_delay_it_is_the_two_by_two_map_bit_for_bit() -> None:
    rng = np.random.default_rng(25)
    for _ in range(200):
        p, d, T = rng.uniform(0.0, 1e4), rng.uniform(0.0, 300.0), 10 ** rng.uniform(-4, -0.5)
        closed = np.array([[1.0 - 0.5 * T * T * p, T - 0.5 * T * T * d], [-T * p, 1.0 - T * d]])
        expected = np.sort_complex(np.linalg.eigvals(closed).astype(np.complex128))
        got = sampled_ct_eigenvalues(p, d, T, delay=0, estimator=None)
        assert got.shape == (1, 2)
        assert np.array_equal(got[0], expected)


def test_the_lifted_state_has_one_eigenvalue_per_state_and_open_loop_ones_without_gains() -> None:
    # Kp = Kd = 0: the double integrator (1, 1), the command line (0 × d), the estimator's A
    z = sampled_ct_eigenvalues(0.0, 0.0, PERIOD, delay=3, estimator=ESTIMATORS["lowpass"])
    assert z.shape == (1, 2 + 3 + 2)
    a = math.exp(-50.0 * PERIOD)
    np.testing.assert_allclose(np.sort(z[0].real), [0, 0, 0, 0, a, 1, 1], atol=1e-6)
    both = sampled_ct_eigenvalues(
        [100.0, 400.0], [20.0, 40.0], PERIOD, delay=1, measurement_delay=2
    )
    assert both.shape == (2, 2 + 2 + 2 + 1)  # q lags, v lags, the command
    np.testing.assert_array_equal(
        both[1], sampled_ct_eigenvalues(400.0, 40.0, PERIOD, delay=1, measurement_delay=2)[0]
    )


@pytest.mark.parametrize("velocity", list(ESTIMATORS))
def test_a_measurement_delay_acts_on_the_loop_as_a_command_delay_does(velocity: str) -> None:
    """One loop: only the total delay d + m enters its characteristic polynomial (its nonzero
    eigenvalues; the lags of the measured velocity add zeros)."""
    estimator = ESTIMATORS[velocity]
    split = sampled_ct_eigenvalues(300.0, 30.0, PERIOD, 1, estimator, measurement_delay=2)[0]
    command = sampled_ct_eigenvalues(300.0, 30.0, PERIOD, 3, estimator)[0]
    np.testing.assert_allclose(
        np.sort_complex(split[np.abs(split) > 1e-3]),
        np.sort_complex(command[np.abs(command) > 1e-3]),
        atol=1e-9,
    )


def test_bad_arguments_are_refused_by_name() -> None:
    with pytest.raises(InvalidParameterError, match="delay"):
        sampled_ct_eigenvalues(100.0, 20.0, PERIOD, delay=-1)
    with pytest.raises(InvalidParameterError, match="delay"):
        sampled_ct_eigenvalues(100.0, 20.0, PERIOD, delay=1.5)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="measurement_delay"):
        sampled_ct_eigenvalues(100.0, 20.0, PERIOD, measurement_delay=True)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="discrete_state_space"):
        sampled_ct_eigenvalues(100.0, 20.0, PERIOD, estimator="backward")  # type: ignore[arg-type]

    class Broken:
        def discrete_state_space(self, period: float) -> tuple[Any, Any, Any, Any]:
            return np.eye(2), np.ones(3), np.ones(2), 0.0

    with pytest.raises(ShapeError, match="estimator B"):
        sampled_ct_eigenvalues(100.0, 20.0, PERIOD, estimator=Broken())
    with pytest.raises(InvalidParameterError, match="damping_ratio"):
        ct_stability_limit(PERIOD, damping_ratio=1.0, kd=20.0)
    with pytest.raises(InvalidParameterError, match="rtol"):
        ct_stability_limit(PERIOD, rtol=0.5)


# --- without delay: the Jury criterion ------------------------------------------------------


@pytest.mark.parametrize("zeta", [0.1, 0.3, 0.5, 1.0, 2.0, 5.0])
def test_the_limit_without_delay_is_the_jury_boundary_at_a_fixed_damping_ratio(
    zeta: float,
) -> None:
    """z² + a₁z + a₀ with a₁ = T²Kp/2 + T Kd − 2, a₀ = 1 − T Kd + T²Kp/2: Jury's |a₀| < 1,
    1 + a₁ + a₀ = T²Kp > 0, 1 − a₁ + a₀ = 4 − 2 T Kd > 0 give Kp < 2 Kd/T and Kd < 2/T, i.e.
    ωn T < min(4ζ, 1/ζ)."""
    for T in (0.001, 0.01):
        limit = ct_stability_limit(T, damping_ratio=zeta, rtol=1e-10)
        assert limit.omega_n == pytest.approx(min(4.0 * zeta, 1.0 / zeta) / T, rel=1e-9)
        assert limit.kp == pytest.approx(limit.omega_n**2, rel=1e-12)
        assert limit.kd == pytest.approx(2.0 * zeta * limit.omega_n, rel=1e-12)
        assert abs(limit.eigenvalue) == pytest.approx(1.0, abs=1e-6)
        if zeta < 0.5:  # |a₀| = 1 first: a complex pair on the unit circle
            assert limit.eigenvalue.imag > 0.1
        else:  # Kd T = 2 first: z = −1, ringing at the Nyquist frequency
            assert limit.eigenvalue.real == pytest.approx(-1.0, abs=1e-4)
            assert limit.frequency == pytest.approx(np.pi / T, rel=1e-3)
        assert sampled_ct_decay_factor(limit.kp, limit.kd, T)[0] < 1.0
        beyond = limit.kp * (1.0 + 1e-6)  # just past the limit, at the same ζ
        assert sampled_ct_decay_factor(beyond, 2.0 * zeta * math.sqrt(beyond), T)[0] > 1.0


@pytest.mark.parametrize("kd", [5.0, 50.0, 150.0])
def test_the_limit_without_delay_is_the_jury_boundary_at_a_fixed_kd(kd: float) -> None:
    limit = ct_stability_limit(PERIOD, kd=kd)
    assert limit.kp == pytest.approx(2.0 * kd / PERIOD, rel=1e-8)
    assert limit.kd == kd
    assert abs(limit.eigenvalue) == pytest.approx(1.0, abs=1e-6)
    # |a₀| = 1 there, a₀ = z z̄: the pair on the unit circle, cos θ = −a₁/2
    a1 = 0.5 * PERIOD**2 * limit.kp + PERIOD * kd - 2.0
    assert limit.eigenvalue.real == pytest.approx(-a1 / 2.0, abs=1e-6)
    with pytest.raises(UnstableGainsError, match="unstable"):
        ct_stability_limit(PERIOD, kd=2.0 / PERIOD)  # Kd T = 2: unstable at every Kp


# --- with delay and estimators: the hand-written loop ---------------------------------------

CASES = [
    ("measured", 1, 0),
    ("measured", 3, 0),
    ("measured", 1, 1),
    ("backward", 0, 0),
    ("backward", 2, 0),
    ("lowpass", 1, 0),
    ("alphabeta", 2, 0),
    ("alphabeta", 0, 1),
]


@pytest.mark.parametrize(("velocity", "delay", "lag"), CASES)
def test_the_hand_written_loop_decays_at_the_predicted_rate(
    velocity: str, delay: int, lag: int
) -> None:
    estimator = ESTIMATORS[velocity]
    limit = ct_stability_limit(PERIOD, delay=delay, estimator=estimator, measurement_delay=lag)
    kp = 0.25 * limit.kp  # ωn at half its limit, ζ = 0.5: a clear dominant pair
    kd = 2.0 * 0.5 * math.sqrt(kp)
    rho = sampled_ct_decay_factor(kp, kd, PERIOD, delay, estimator, measurement_delay=lag)[0]
    steps = int(math.log(1e-10) / math.log(rho))
    errors = simulate_by_hand(kp, kd, steps, delay=delay, measurement_delay=lag, velocity=velocity)
    measured = measured_decay_factor(errors, steps // 3)
    assert decay_rate(measured) == pytest.approx(decay_rate(rho), rel=0.01)


@pytest.mark.parametrize(("velocity", "delay", "lag"), CASES)
def test_the_hand_written_loop_loses_stability_at_the_predicted_kp(
    velocity: str, delay: int, lag: int
) -> None:
    estimator = ESTIMATORS[velocity]
    limit = ct_stability_limit(PERIOD, delay=delay, estimator=estimator, measurement_delay=lag)

    def run(kp: float, kd: float, steps: int) -> np.ndarray:
        return simulate_by_hand(
            kp, kd, steps, delay=delay, measurement_delay=lag, velocity=velocity
        )

    below, above, crossing = boundary_from_runs(limit.kp, run, 8000)
    assert below < 1.0 < above
    assert crossing == pytest.approx(limit.kp, rel=0.01)


# --- with delay and estimators: ctkit.simulate ----------------------------------------------

SIMULATED = [("measured", 1, 0), ("backward", 2, 0), ("lowpass", 1, 0), ("alphabeta", 0, 1)]


def sensing_estimator(velocity: str) -> Any:
    """The estimator of ctkit.sensing matching the test's own (the same parameters)."""
    sensing = pytest.importorskip("ctkit.sensing")
    own = ESTIMATORS[velocity]
    if velocity == "measured":
        return "measured"
    if velocity == "backward":
        return sensing.BackwardDifference()
    if velocity == "lowpass":
        return sensing.LowPassDifference(own.cutoff)
    return sensing.AlphaBetaTracker(own.alpha, own.beta)


def simulate_with_ctkit(
    rotor: ctkit.RobotModel, kp: float, kd: float, steps: int, velocity: str, delay: int, lag: int
) -> np.ndarray:
    """CT-PD on the rotor (constant inertia, no gravity torque, no friction): e_k of the run."""
    sensing = pytest.importorskip("ctkit.sensing")
    from ctkit.controllers import ComputedTorque
    from ctkit.trajectory import SetPoint

    result = ctkit.simulate(
        rotor,
        ComputedTorque(rotor, kp, kd),
        SetPoint([0.0]),
        (steps - 1) * PERIOD,
        dt=PERIOD,
        q0=[Q0],
        friction=None,
        integrator="rk4",
        plant_dt=PERIOD,  # RK4 is exact on the double integrator under a held torque
        max_state=1e9,
        sensors=sensing.Sensors(velocity=sensing_estimator(velocity), measurement_delay=lag),
        delay=delay,
    )
    assert len(result.t) == steps
    return np.asarray(result.error[:, 0])


@pytest.mark.parametrize("velocity", ["backward", "lowpass", "alphabeta"])
def test_the_sensing_estimators_give_the_eigenvalues_of_the_contracts_recursions(
    velocity: str,
) -> None:
    estimator = sensing_estimator(velocity)
    for delay in (0, 2):
        np.testing.assert_allclose(
            sampled_ct_eigenvalues([300.0, 2000.0], [20.0, 60.0], PERIOD, delay, estimator),
            sampled_ct_eigenvalues(
                [300.0, 2000.0], [20.0, 60.0], PERIOD, delay, ESTIMATORS[velocity]
            ),
            atol=1e-9,
        )


@pytest.mark.parametrize(("velocity", "delay", "lag"), SIMULATED)
def test_simulate_is_the_hand_written_loop_and_decays_at_the_predicted_rate(
    rotor: ctkit.RobotModel, velocity: str, delay: int, lag: int
) -> None:
    estimator = ESTIMATORS[velocity]
    limit = ct_stability_limit(PERIOD, delay=delay, estimator=estimator, measurement_delay=lag)
    kp = 0.25 * limit.kp
    kd = 2.0 * 0.5 * math.sqrt(kp)
    rho = sampled_ct_decay_factor(kp, kd, PERIOD, delay, estimator, measurement_delay=lag)[0]
    steps = int(math.log(1e-10) / math.log(rho))
    errors = simulate_with_ctkit(rotor, kp, kd, steps, velocity, delay, lag)
    by_hand = simulate_by_hand(kp, kd, steps, delay=delay, measurement_delay=lag, velocity=velocity)
    np.testing.assert_allclose(errors, by_hand, rtol=0, atol=1e-12)
    measured = measured_decay_factor(errors, steps // 3)
    assert decay_rate(measured) == pytest.approx(decay_rate(rho), rel=0.01)


@pytest.mark.parametrize(("velocity", "delay", "lag"), SIMULATED)
def test_simulate_loses_stability_at_the_predicted_kp(
    rotor: ctkit.RobotModel, velocity: str, delay: int, lag: int
) -> None:
    estimator = ESTIMATORS[velocity]
    limit = ct_stability_limit(PERIOD, delay=delay, estimator=estimator, measurement_delay=lag)

    def run(kp: float, kd: float, steps: int) -> np.ndarray:
        return simulate_with_ctkit(rotor, kp, kd, steps, velocity, delay, lag)

    below, above, crossing = boundary_from_runs(limit.kp, run, 4000)
    assert below < 1.0 < above
    assert crossing == pytest.approx(limit.kp, rel=0.01)
