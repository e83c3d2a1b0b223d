"""Tests of ctkit.gains: pole placement, factorisation, Routh–Hurwitz and stability checks."""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
import pytest

from ctkit.exceptions import (
    InvalidParameterError,
    MarginalStabilityWarning,
    ShapeError,
    UnstableGainsError,
)
from ctkit.gains import (
    PDGains,
    PIDDesign,
    PIDGains,
    RouthResult,
    characteristic_polynomial,
    check_ct_pid,
    check_joint_pid,
    closed_loop_poles,
    pd_gains,
    pid_design,
    pid_from_ki,
    pid_gains,
    routh_hurwitz,
)

ZETAS = [0.2, 0.7, 1.0, 1.5, 3.0]


def designed_pair(omega_n: float, zeta: float) -> np.ndarray:
    """The poles -ζωn ± ωn√(ζ² - 1) of s² + 2ζωn s + ωn²."""
    root = np.sqrt(complex(zeta**2 - 1.0))
    return np.array([-zeta * omega_n + omega_n * root, -zeta * omega_n - omega_n * root])


def assert_same_roots(actual: np.ndarray, expected: np.ndarray, rtol: float = 1e-6) -> None:
    np.testing.assert_allclose(
        np.sort_complex(np.asarray(actual, dtype=complex)),
        np.sort_complex(np.asarray(expected, dtype=complex)),
        rtol=rtol,
        atol=rtol * float(np.max(np.abs(expected))),
    )


# --------------------------------------------------------------------------------- pd_gains


def test_pd_gains_formula() -> None:
    gains = pd_gains([10.0, 20.0], [1.0, 0.5])
    assert isinstance(gains, PDGains)
    np.testing.assert_allclose(gains.kp, [100.0, 400.0])
    np.testing.assert_allclose(gains.kd, [20.0, 20.0])


def test_pd_gains_lab_table() -> None:
    # Lab report table 3.1: ωn = 10, 25, 50 with ζ = 1 give
    # (Kp, Kd) = (100, 20), (625, 50), (2500, 100).
    gains = pd_gains([10.0, 25.0, 50.0])
    np.testing.assert_allclose(gains.kp, [100.0, 625.0, 2500.0])
    np.testing.assert_allclose(gains.kd, [20.0, 50.0, 100.0])


def test_pd_gains_broadcast_and_dof() -> None:
    assert pd_gains(10.0).kp.shape == (1,)
    gains = pd_gains(10.0, 0.7, dof=3)
    assert gains.kp.shape == gains.kd.shape == (3,)
    np.testing.assert_allclose(gains.kd, 14.0)
    assert pd_gains([1.0, 2.0], 1.0).kd.shape == (2,)


@pytest.mark.parametrize("zeta", ZETAS)
def test_pd_poles_are_designed(zeta: float) -> None:
    omega_n = 7.0
    gains = pd_gains(omega_n, zeta)
    poles = closed_loop_poles(gains.kp, gains.kd)
    assert poles.shape == (1, 2)
    assert_same_roots(poles[0], designed_pair(omega_n, zeta))
    assert_same_roots(np.roots(characteristic_polynomial(*gains)[0]), designed_pair(omega_n, zeta))


# -------------------------------------------------------------------------------- pid_gains


def test_pid_gains_formula() -> None:
    gains = pid_gains(10.0, 0.5, 3.0)
    assert isinstance(gains, PIDGains)
    np.testing.assert_allclose(gains.kd, 2 * 0.5 * 10 + 3)
    np.testing.assert_allclose(gains.kp, 2 * 0.5 * 10 * 3 + 100)
    np.testing.assert_allclose(gains.ki, 100 * 3)


def test_pid_gains_default_pole_is_omega_n() -> None:
    gains = pid_gains([4.0, 9.0])
    # ζ = 1, a = ωn: (s + ωn)³ = s³ + 3ωn s² + 3ωn² s + ωn³
    np.testing.assert_allclose(gains.kd, [12.0, 27.0])
    np.testing.assert_allclose(gains.kp, [48.0, 243.0])
    np.testing.assert_allclose(gains.ki, [64.0, 729.0])


@pytest.mark.parametrize("zeta", ZETAS)
@pytest.mark.parametrize("pole", [0.3, 4.0, 25.0])
def test_pid_poles_are_designed(zeta: float, pole: float) -> None:
    omega_n = 12.0
    gains = pid_gains(omega_n, zeta, pole)
    expected = np.append(designed_pair(omega_n, zeta), -pole)
    coefficients = characteristic_polynomial(gains.kp, gains.kd, gains.ki)
    assert coefficients.shape == (1, 4)
    np.testing.assert_allclose(coefficients[0, 0], 1.0)
    assert_same_roots(np.roots(coefficients[0]), expected)
    assert_same_roots(closed_loop_poles(*gains)[0], expected)


def test_pid_gains_per_joint() -> None:
    gains = pid_gains([10.0, 20.0, 30.0], [0.5, 1.0, 2.0], [1.0, 2.0, 3.0])
    poles = closed_loop_poles(*gains)
    assert poles.shape == (3, 3)
    for joint, (omega_n, zeta, pole) in enumerate([(10, 0.5, 1), (20, 1, 2), (30, 2, 3)]):
        assert_same_roots(poles[joint], np.append(designed_pair(omega_n, zeta), -pole))


# ----------------------------------------------------------------------- pid_from_ki (lab)


def test_pid_from_ki_lab_ct_pid() -> None:
    # Lab report section 2.2 (its text says ωn = 8, its numbers are those of ωn = 50).
    design = pid_from_ki(500.0, 50.0, 1.0)
    assert isinstance(design, PIDDesign)
    np.testing.assert_allclose(design.pole, 0.2)
    np.testing.assert_allclose(design.gains.kp, 2520.0)
    np.testing.assert_allclose(design.gains.kd, 100.2)
    np.testing.assert_allclose(design.gains.ki, 500.0)
    np.testing.assert_allclose(design.omega_n, 50.0)
    np.testing.assert_allclose(design.zeta, 1.0)


def test_pid_from_ki_lab_joint_pid() -> None:
    # Lab report section 3.2, table 3.2.
    design = pid_from_ki(1000.0, [50.0, 10.0])
    np.testing.assert_allclose(design.gains.kp, [2540.0, 300.0])
    np.testing.assert_allclose(design.gains.kd, [100.4, 30.0])
    np.testing.assert_allclose(design.gains.ki, [1000.0, 1000.0])
    np.testing.assert_allclose(design.pole, [0.4, 10.0])


def test_pid_from_ki_matches_pid_gains() -> None:
    design = pid_from_ki([30.0, 800.0], [3.0, 20.0], [0.6, 1.4])
    gains = pid_gains(design.omega_n, design.zeta, design.pole)
    for got, want in zip(design.gains, gains, strict=True):
        np.testing.assert_allclose(got, want)


def test_pid_from_ki_dof_broadcast() -> None:
    design = pid_from_ki(500.0, 50.0, dof=2)
    assert design.gains.kp.shape == (2,)
    np.testing.assert_allclose(design.gains.kp, 2520.0)


# ------------------------------------------------------------------------------- pid_design


def test_pid_design_lab_gains() -> None:
    design = pid_design(2520.0, 100.2, 500.0)
    np.testing.assert_allclose(design.omega_n, 50.0, rtol=1e-9)
    np.testing.assert_allclose(design.zeta, 1.0, rtol=1e-9)
    np.testing.assert_allclose(design.pole, 0.2, rtol=1e-9)
    np.testing.assert_allclose(design.gains.kp, 2520.0)


@pytest.mark.parametrize("zeta", ZETAS)
def test_pid_design_round_trip(zeta: float) -> None:
    # The third pole is slower than the pair, so it is the real root of smallest magnitude.
    omega_n = np.array([5.0, 40.0, 200.0])
    pole = np.array([0.5, 3.0, 0.2])
    design = pid_design(*pid_gains(omega_n, zeta, pole))
    np.testing.assert_allclose(design.omega_n, omega_n, rtol=1e-7)
    np.testing.assert_allclose(design.zeta, zeta, rtol=1e-7)
    np.testing.assert_allclose(design.pole, pole, rtol=1e-7)


@pytest.mark.parametrize("pole", [0.1, 5.0, 50.0, 500.0])
def test_pid_design_round_trip_complex_pair(pole: float) -> None:
    # With ζ < 1 the only real root is -a, whatever its size.
    design = pid_design(*pid_gains(10.0, 0.4, pole))
    np.testing.assert_allclose(design.omega_n, 10.0, rtol=1e-7)
    np.testing.assert_allclose(design.zeta, 0.4, rtol=1e-7)
    np.testing.assert_allclose(design.pole, pole, rtol=1e-7)


def test_pid_design_triple_pole() -> None:
    # (s + ωn)³: the split is ill-conditioned, but still close.
    design = pid_design(*pid_gains(10.0))
    np.testing.assert_allclose(design.omega_n, 10.0, rtol=1e-4)
    np.testing.assert_allclose(design.zeta, 1.0, rtol=1e-4)
    np.testing.assert_allclose(design.pole, 10.0, rtol=1e-4)


def test_pid_design_picks_slowest_real_pole() -> None:
    # a = 50 is faster than the real pair -2.68, -37.3: the slowest root becomes the third pole.
    gains = pid_gains(10.0, 2.0, 50.0)
    design = pid_design(*gains)
    slow = -10.0 * (2.0 - np.sqrt(3.0))
    np.testing.assert_allclose(design.pole, -slow, rtol=1e-7)
    assert np.all(design.zeta >= 1.0)
    again = pid_gains(design.omega_n, design.zeta, design.pole)
    for got, want in zip(again, gains, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-7)


def test_pid_design_zero_ki_is_pd() -> None:
    design = pid_design(100.0, 20.0, 0.0)
    np.testing.assert_allclose(design.pole, 0.0, atol=1e-12)
    np.testing.assert_allclose(design.omega_n, 10.0)
    np.testing.assert_allclose(design.zeta, 1.0)


def test_pid_design_rejects_unstable() -> None:
    with pytest.raises(UnstableGainsError, match=r"Kd\*Kp > Ki") as info:
        pid_design([2520.0, 10.0], [100.2, 2.0], [500.0, 100.0])
    assert info.value.joints == [1]


def test_pid_design_no_positive_omega_n() -> None:
    # s³ + 5 s² = s² (s + 5): Kp = 0 and Kd*Kp = Ki = 0 hold with equality, and no ωn > 0.
    with (
        pytest.warns(MarginalStabilityWarning) as record,
        pytest.raises(UnstableGainsError, match=r"ωn > 0") as info,
    ):
        pid_design(0.0, 5.0, 0.0)
    assert info.value.condition == "Kp > 0"
    assert info.value.joints == [0]
    messages = [str(warning.message) for warning in record]
    assert any("Kp > 0 holds with equality" in message for message in messages)
    assert any("Kd*Kp > Ki holds with equality" in message for message in messages)


# ------------------------------------------------------------------ characteristic polynomial


def test_characteristic_polynomial_joint_model() -> None:
    rows = characteristic_polynomial(
        [100.0, 50.0], 10.0, [30.0, 0.0], inertia=[2.0, 0.5], damping=1.5
    )
    np.testing.assert_allclose(rows, [[2.0, 11.5, 100.0, 30.0], [0.5, 11.5, 50.0, 0.0]])
    pd_rows = characteristic_polynomial(100.0, 10.0, inertia=2.0, damping=1.5)
    np.testing.assert_allclose(pd_rows, [[2.0, 11.5, 100.0]])


def test_closed_loop_poles_joint_pd_design() -> None:
    # J s² + (B + Kd) s + Kp with Kp = J ωn², Kd = 2ζωn J - B has the poles of (ωn, ζ).
    inertia, damping, omega_n, zeta = 0.8, 0.3, 15.0, 0.6
    kp = inertia * omega_n**2
    kd = 2 * zeta * omega_n * inertia - damping
    poles = closed_loop_poles(kp, kd, inertia=inertia, damping=damping)
    assert poles.dtype == np.complex128
    assert_same_roots(poles[0], designed_pair(omega_n, zeta))


def test_closed_loop_poles_sorted() -> None:
    poles = closed_loop_poles(*pid_gains(10.0, 0.5, 30.0))[0]
    np.testing.assert_array_equal(poles, np.sort_complex(poles))


def test_characteristic_polynomial_rejects_bad_inertia() -> None:
    with pytest.raises(InvalidParameterError, match=r"inertia .*must be > 0 \(joints \[1\]\)"):
        characteristic_polynomial([1.0, 1.0], 1.0, inertia=[1.0, 0.0])


# ----------------------------------------------------------------------------- Routh–Hurwitz


def test_routh_lab_table() -> None:
    # First column of the lab's array: 1, Kd, (Kd Kp - Ki)/Kd, Ki.
    kp, kd, ki = 2520.0, 100.2, 500.0
    result = routh_hurwitz([1.0, kd, kp, ki])
    assert isinstance(result, RouthResult)
    np.testing.assert_allclose(result.first_column, [1.0, kd, (kd * kp - ki) / kd, ki])
    assert result.table.shape == (4, 2)
    assert result.sign_changes == 0
    assert result.stable
    assert not result.marginal


def test_routh_joint_table() -> None:
    # Lab section 3.2: J, B + Kd, ((B + Kd) Kp - J Ki)/(B + Kd), Ki.
    j, b, kp, kd, ki = 0.5, 0.2, 300.0, 30.0, 1000.0
    result = routh_hurwitz([j, b + kd, kp, ki])
    np.testing.assert_allclose(
        result.first_column, [j, b + kd, ((b + kd) * kp - j * ki) / (b + kd), ki]
    )
    assert result.stable


@pytest.mark.parametrize("degree", [3, 4])
def test_routh_agrees_with_roots(degree: int) -> None:
    rng = np.random.default_rng(20240611)
    checked = 0
    for _ in range(2000):
        coefficients = rng.normal(size=degree + 1)
        roots = np.roots(coefficients)
        if np.min(np.abs(roots.real)) < 1e-6:
            continue
        result = routh_hurwitz(coefficients)
        assert result.sign_changes == np.count_nonzero(roots.real > 0), coefficients
        assert result.stable == bool(np.all(roots.real < 0)), coefficients
        assert not result.marginal
        checked += 1
    assert checked > 1900


@pytest.mark.parametrize("degree", [3, 4])
def test_routh_agrees_with_roots_of_built_polynomials(degree: int) -> None:
    # Polynomials built from known roots: complex pairs and real roots on either side.
    rng = np.random.default_rng(7)
    n_pairs = degree // 2
    for _ in range(500):
        real_parts = rng.uniform(0.1, 10.0, size=degree - n_pairs) * rng.choice(
            [-1, 1], size=degree - n_pairs
        )
        pairs = real_parts[:n_pairs] + 1j * rng.uniform(0.1, 5.0, size=n_pairs)
        roots = np.concatenate([pairs, pairs.conj(), real_parts[n_pairs:]])
        coefficients = np.real(np.poly(roots)) * rng.uniform(-10.0, 10.0)
        result = routh_hurwitz(coefficients)
        assert result.sign_changes == np.count_nonzero(roots.real > 0)
        assert result.stable == bool(np.all(roots.real < 0))
        assert not result.marginal


@pytest.mark.parametrize("degree", [3, 4])
def test_routh_epsilon_method_agrees_with_roots(degree: int) -> None:
    # A vanishing s^(n-1) coefficient puts a lone zero in the first column.
    rng = np.random.default_rng(99)
    for _ in range(500):
        coefficients = rng.normal(size=degree + 1)
        coefficients[1] = 0.0
        roots = np.roots(coefficients)
        if np.min(np.abs(roots.real)) < 1e-6:
            continue
        result = routh_hurwitz(coefficients)
        assert result.marginal
        assert not result.stable
        assert result.sign_changes == np.count_nonzero(roots.real > 0), coefficients


def test_routh_zero_row_imaginary_pair() -> None:
    # s³ + s² + s + 1 = (s + 1)(s² + 1): a row of zeros, roots ±j.
    result = routh_hurwitz([1.0, 1.0, 1.0, 1.0])
    assert result.marginal
    assert result.sign_changes == 0
    assert not result.stable
    np.testing.assert_allclose(result.table[2], [2.0, 0.0])  # d/ds (s² + 1) = 2s


def test_routh_zero_row_symmetric_real_roots() -> None:
    # s⁴ - 1: roots ±1, ±j; one in the right half-plane.
    result = routh_hurwitz([1.0, 0.0, 0.0, 0.0, -1.0])
    assert result.marginal
    assert result.sign_changes == 1
    assert not result.stable


def test_routh_lone_zero() -> None:
    # s⁴ + s³ + 2s² + 2s + 3: zero at row 2, two right-half-plane roots.
    result = routh_hurwitz([1.0, 1.0, 2.0, 2.0, 3.0])
    assert result.marginal
    assert result.sign_changes == 2
    assert result.first_column[2] > 0  # the ε that replaced the zero


def test_routh_root_at_origin() -> None:
    result = routh_hurwitz([1.0, 1.0, 0.0])
    assert result.marginal
    assert result.sign_changes == 0
    assert not result.stable


def test_routh_negative_leading_coefficient() -> None:
    result = routh_hurwitz([-1.0, -3.0, -3.0, -1.0])  # -(s + 1)³
    assert result.stable
    assert result.sign_changes == 0


def test_routh_first_degree() -> None:
    assert routh_hurwitz([2.0, 3.0]).stable
    assert routh_hurwitz([2.0, -3.0]).sign_changes == 1


def test_routh_rejects_bad_input() -> None:
    with pytest.raises(ShapeError, match=r"coefficients: expected shape \(n \+ 1,\)"):
        routh_hurwitz([1.0])
    with pytest.raises(ShapeError, match="coefficients"):
        routh_hurwitz([[1.0, 2.0], [3.0, 4.0]])
    with pytest.raises(InvalidParameterError, match="leading coefficient"):
        routh_hurwitz([0.0, 1.0, 2.0])
    with pytest.raises(InvalidParameterError, match="finite"):
        routh_hurwitz([1.0, np.nan, 2.0])


# ---------------------------------------------------------------------------- check_ct_pid


def test_check_ct_pid_lab_gains_pass() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_ct_pid(2520.0, 100.2, 500.0)
        check_ct_pid([2520.0, 2540.0], [100.2, 100.4], [500.0, 1000.0])
        check_ct_pid(100.0, 20.0)
        check_ct_pid(100.0, 20.0, 0.0)


def test_check_ct_pid_raises_for_kd_kp_below_ki() -> None:
    with pytest.raises(
        UnstableGainsError, match=r"Kd\*Kp > Ki violated for joints \[1, 2\]"
    ) as info:
        check_ct_pid([100.0, 10.0, 5.0], [20.0, 2.0, 1.0], [500.0, 100.0, 10.0])
    assert info.value.condition == "Kd*Kp > Ki"
    assert info.value.joints == [1, 2]
    assert "joint 1: Kd*Kp = 20 < Ki = 100" in str(info.value)
    assert isinstance(info.value, InvalidParameterError)


def test_check_ct_pid_agrees_with_poles() -> None:
    rng = np.random.default_rng(3)
    for _ in range(300):
        kp, kd, ki = rng.uniform(0.1, 10.0, size=3)
        stable = bool(np.all(closed_loop_poles(kp, kd, ki).real < 0))
        if stable:
            check_ct_pid(kp, kd, ki)
        else:
            with pytest.raises(UnstableGainsError, match=r"Kd\*Kp > Ki"):
                check_ct_pid(kp, kd, ki)


@pytest.mark.parametrize(
    ("kp", "kd", "ki", "condition"),
    [
        (-1.0, 5.0, None, "Kp > 0"),
        (1.0, -5.0, None, "Kd > 0"),
        (1.0, 5.0, -1.0, "Ki >= 0"),
        (-1.0, -5.0, 1.0, "Kp > 0"),
    ],
)
def test_check_ct_pid_sign_conditions(
    kp: float, kd: float, ki: float | None, condition: str
) -> None:
    with pytest.raises(UnstableGainsError, match=condition.replace("*", r"\*")) as info:
        check_ct_pid(kp, kd, ki)
    assert info.value.condition == condition
    assert info.value.joints == [0]


def test_check_ct_pid_warns_on_equality() -> None:
    # Kd Kp = Ki: s³ + s² + s + 1 has the poles ±j.
    with pytest.warns(
        MarginalStabilityWarning, match=r"Kd\*Kp > Ki holds with equality for joints \[1\]"
    ):
        check_ct_pid([1.0, 1.0], [2.0, 1.0], [1.0, 1.0])
    with pytest.warns(MarginalStabilityWarning, match=r"Kd > 0"):
        check_ct_pid(1.0, 0.0)
    # Within the relative tolerance.
    with pytest.warns(MarginalStabilityWarning, match=r"Kd\*Kp > Ki"):
        check_ct_pid(3.0, 0.1, 0.3 * (1 + 1e-12))
    with pytest.warns(MarginalStabilityWarning):
        check_ct_pid(3.0, 0.1, 0.3 * (1 + 1e-6), rtol=1e-4)


def test_check_ct_pid_warning_points_at_caller() -> None:
    with pytest.warns(MarginalStabilityWarning) as record:
        check_ct_pid(1.0, 1.0, 1.0)
    assert record[0].filename == __file__


def test_check_ct_pid_shape_errors() -> None:
    with pytest.raises(ShapeError, match=r"kd: expected shape scalar or \(2,\), got \(3,\)"):
        check_ct_pid([1.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(ShapeError, match="ki"):
        check_ct_pid(1.0, 1.0, [[1.0]])
    with pytest.raises(InvalidParameterError, match="rtol"):
        check_ct_pid(1.0, 1.0, rtol=-1.0)


# ------------------------------------------------------------------------- check_joint_pid


def test_check_joint_pid_lab_gains_pass() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_joint_pid([2540.0, 300.0], [100.4, 30.0], 1000.0, inertia=1.0)
        check_joint_pid(300.0, 30.0, 1000.0, inertia=2.0, damping=5.0)  # 35*300/2 = 5250 > 1000
        check_joint_pid(300.0, 30.0, 0.0, inertia=2.0)


def test_check_joint_pid_raises_for_large_ki() -> None:
    # (B + Kd) Kp / J = (5 + 30) * 300 / 20 = 525 < 1000 for joint 1.
    with pytest.raises(
        UnstableGainsError, match=r"Ki < \(B \+ Kd\)\*Kp/J violated for joints \[1\]"
    ) as info:
        check_joint_pid(300.0, 30.0, 1000.0, inertia=[1.0, 20.0], damping=5.0)
    assert info.value.condition == "Ki < (B + Kd)*Kp/J"
    assert info.value.joints == [1]
    assert "(B + Kd)*Kp/J = 525 < Ki = 1000" in str(info.value)


def test_check_joint_pid_agrees_with_poles() -> None:
    rng = np.random.default_rng(11)
    for _ in range(300):
        kp, kd, ki, inertia, damping = rng.uniform(0.1, 10.0, size=5)
        poles = closed_loop_poles(kp, kd, ki, inertia=inertia, damping=damping)
        if np.all(poles.real < 0):
            check_joint_pid(kp, kd, ki, inertia=inertia, damping=damping)
        else:
            with pytest.raises(UnstableGainsError, match=r"Ki < \(B \+ Kd\)\*Kp/J"):
                check_joint_pid(kp, kd, ki, inertia=inertia, damping=damping)


def test_check_joint_pid_damping_helps() -> None:
    # Kd = -1 alone is unstable; B = 3 makes B + Kd = 2 > 0.
    with pytest.raises(UnstableGainsError, match=r"B \+ Kd > 0"):
        check_joint_pid(10.0, -1.0, 1.0, inertia=1.0)
    check_joint_pid(10.0, -1.0, 1.0, inertia=1.0, damping=3.0)


def test_check_joint_pid_pd_needs_positive_kp() -> None:
    with pytest.raises(UnstableGainsError, match=r"Kp > 0") as info:
        check_joint_pid([10.0, -1.0], 5.0, 0.0, inertia=1.0)
    assert info.value.joints == [1]
    with pytest.raises(UnstableGainsError, match=r"Ki >= 0"):
        check_joint_pid(10.0, 5.0, -1.0, inertia=1.0)


def test_check_joint_pid_warns_on_equality() -> None:
    # (B + Kd) Kp / J = (1 + 4) * 40 / 2 = 100 = Ki.
    with pytest.warns(
        MarginalStabilityWarning, match=r"Ki < \(B \+ Kd\)\*Kp/J holds with equality"
    ):
        check_joint_pid(40.0, 4.0, 100.0, inertia=2.0, damping=1.0)
    poles = closed_loop_poles(40.0, 4.0, 100.0, inertia=2.0, damping=1.0)
    np.testing.assert_allclose(np.max(poles.real), 0.0, atol=1e-9)


def test_check_joint_pid_rejects_bad_inertia() -> None:
    with pytest.raises(InvalidParameterError, match="inertia"):
        check_joint_pid(1.0, 1.0, 1.0, inertia=-2.0)
    with pytest.raises(InvalidParameterError, match="inertia"):
        check_joint_pid(1.0, 1.0, 1.0, inertia=0.0)


# ------------------------------------------------------------------------------ validation


@pytest.mark.parametrize(
    ("call", "parameter"),
    [
        (lambda: pd_gains(0.0), "omega_n"),
        (lambda: pd_gains(-3.0), "omega_n"),
        (lambda: pd_gains(3.0, 0.0), "zeta"),
        (lambda: pid_gains(3.0, 1.0, 0.0), "pole"),
        (lambda: pid_gains(3.0, -1.0, 1.0), "zeta"),
        (lambda: pid_from_ki(0.0, 3.0), "ki"),
        (lambda: pid_from_ki(5.0, [3.0, -3.0]), "omega_n"),
        (lambda: pd_gains(3.0, dof=0), "dof"),
        (lambda: pd_gains(3.0, dof=True), "dof"),
        (lambda: pd_gains(3.0, dof=2.0), "dof"),  # type: ignore[arg-type]
        (lambda: pd_gains(np.inf), "omega_n"),
        (lambda: pd_gains("fast"), "omega_n"),
    ],
)
def test_invalid_parameters(call: Callable[[], object], parameter: str) -> None:
    with pytest.raises(InvalidParameterError, match=rf"^{parameter} = ") as info:
        call()
    assert info.value.parameter == parameter


def test_invalid_parameter_names_joint() -> None:
    with pytest.raises(InvalidParameterError, match=r"must be > 0 \(joints \[1\]\)"):
        pd_gains([10.0, -1.0, 5.0])


def test_shape_errors() -> None:
    with pytest.raises(ShapeError, match=r"zeta: expected shape scalar or \(3,\), got \(2,\)"):
        pd_gains([1.0, 2.0, 3.0], [1.0, 1.0])
    with pytest.raises(ShapeError, match=r"omega_n: expected shape scalar or \(2,\), got \(3,\)"):
        pd_gains([1.0, 2.0, 3.0], dof=2)
    with pytest.raises(ShapeError, match=r"pole: expected shape scalar or \(2,\)"):
        pid_gains([1.0, 2.0], 1.0, [1.0, 2.0, 3.0])
    with pytest.raises(
        ShapeError, match=r"omega_n: expected shape scalar or \(dof,\), got \(2, 2\)"
    ):
        pd_gains(np.ones((2, 2)))
    with pytest.raises(ShapeError, match=r"omega_n: expected shape scalar or \(n,\) with n >= 1"):
        pd_gains([])
    with pytest.raises(ShapeError, match="ki"):
        pid_design(1.0, [1.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(ShapeError, match="damping"):
        closed_loop_poles([1.0, 2.0], 1.0, inertia=1.0, damping=[1.0, 2.0, 3.0, 4.0])


# --- the sampled computed-torque loop ------------------------------------------------------------


def _zoh_map(kp: float, kd: float, period: float) -> np.ndarray:
    """The one-period map of ë = −u under u = Kp e_k + Kd ė_k held, by the matrix exponential."""
    from scipy.linalg import expm

    # augmented state (e, ė, u): ė' = ė, ė̇ = −u, u̇ = 0 over the period
    continuous = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [0.0, 0.0, 0.0]])
    phi = expm(continuous * period)
    return phi[:2, :2] + phi[:2, 2:3] @ np.array([[kp, kd]])


@pytest.mark.parametrize(
    ("period", "expected"),
    [(0.001, (0.989, 0.991)), (0.05, (0.18, 0.70)), (0.1, (-1.0, 0.5)), (0.15, (-2.48, 0.35))],
)
def test_sampled_ct_eigenvalues_match_the_discrete_time_analysis(
    period: float, expected: tuple[float, float]
) -> None:
    from ctkit.gains import sampled_ct_eigenvalues

    z = sampled_ct_eigenvalues(100.0, 20.0, period)
    assert z.shape == (1, 2)
    np.testing.assert_allclose(z[0].imag, 0.0, atol=1e-12)
    np.testing.assert_allclose(z[0].real, expected, atol=6e-3)
    exact = np.sort_complex(np.linalg.eigvals(_zoh_map(100.0, 20.0, period)))
    np.testing.assert_allclose(z[0], exact, atol=1e-12)


def test_sampled_ct_eigenvalues_predict_the_simulated_error(rotor) -> None:  # type: ignore[no-untyped-def]
    """A held CT-PD on a constant-inertia joint: the sampled error follows x_k+1 = (A − bK) x_k.

    (On the lab arm the held torque only cancels M(q) and N(q, q̇) at the sample instants, so the
    map holds there to first order; on the rotor M is constant and there is no gravity.)"""
    import ctkit
    from ctkit.controllers import ComputedTorque
    from ctkit.trajectory import SetPoint

    period, kp, kd = 0.05, 100.0, 20.0
    result = ctkit.simulate(
        rotor,
        ComputedTorque(rotor, kp, kd),
        SetPoint([0.3]),
        1.0,
        dt=period,
        q0=[0.1],
        integrator="rk4",
        plant_dt=1e-4,
    )
    step = _zoh_map(kp, kd, period)
    x = np.array([result.error[0, 0], -result.v[0, 0]])
    for k in range(1, len(result.t)):
        x = step @ x
        assert abs(result.error[k, 0] - x[0]) < 1e-12
    from ctkit.gains import sampled_ct_eigenvalues

    radius = np.abs(sampled_ct_eigenvalues(kp, kd, period)).max()
    ratio = abs(result.error[-1]).max() / abs(result.error[-2]).max()
    assert ratio == pytest.approx(radius, rel=0.05)


def test_sampled_ct_eigenvalues_refuse_a_bad_period() -> None:
    from ctkit.gains import sampled_ct_eigenvalues

    with pytest.raises(InvalidParameterError, match="period"):
        sampled_ct_eigenvalues(100.0, 20.0, 0.0)
    with pytest.raises(ShapeError):
        sampled_ct_eigenvalues([100.0, 100.0], [20.0, 20.0, 20.0], 0.01)
