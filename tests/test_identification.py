"""Identification from logged runs: base parameters, weighted least squares, consistency, design.

The lab arm (planar2dof: two revolute joints about −y in the vertical x-z plane, links of
l₁ = 1 m) is the main subject. Its base parameters have a closed form: a planar chain of n
revolute joints with gravity in the plane has 3n base inertial parameters, per link j
ZZ_jR, MX_jR, MY_j (here I_jyy, m_j·c_jx, m_j·c_jz), because the mass of every later link acts
on link j only through its joint's position, m l_j and m l_j² (the regrouping
MX_jR = m_j·c_jx + l_j Σ_{k>j} m_k, ZZ_jR = I_jyy + l_j² Σ_{k>j} m_k); without gravity link 1's
MX and MY never act (it turns about a fixed axis with no potential energy): 3n − 2.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
import scipy.stats

import ctkit
from ctkit.cli import main
from ctkit.controllers import ComputedTorque
from ctkit.exceptions import InvalidParameterError
from ctkit.identification import Recording, identify, optimise_excitation, read_recording
from ctkit.identification.base_parameters import base_parameters, parameter_names
from ctkit.identification.consistent import (
    from_log_cholesky,
    is_consistent,
    log_cholesky_jacobian,
    to_log_cholesky,
)
from ctkit.identification.excitation_design import excitation_condition, structural_base
from ctkit.identification.fit import stacked_regressor
from ctkit.identification.recording import RecordingError, Samples, prepare
from ctkit.trajectory import SumOfSinusoids

FRICTION = np.array([0.3, 0.2])  # the plant's viscous friction B [N·m·s/rad]


@pytest.fixture(scope="module")
def arm() -> ctkit.RobotModel:
    return ctkit.load_robot("planar2dof")


@pytest.fixture(scope="module")
def plant(arm: ctkit.RobotModel) -> ctkit.RobotModel:
    """The "true" lab arm: masses and COMs perturbed by 20 % (still point masses)."""
    return arm.perturbed(0.2, seed=1)


def _run(
    arm: ctkit.RobotModel,
    plant: ctkit.RobotModel,
    duration: float,
    integrator: str = "rk4",
    seed: int = 0,
) -> ctkit.SimulationResult:
    reference = SumOfSinusoids.excitation(np.zeros(2), 0.8, 2.0, harmonics=3, seed=seed)
    start = reference.sample(0.0)
    return ctkit.simulate(
        plant,
        ComputedTorque(arm, 100.0, 20.0),
        reference,
        duration,
        q0=start.q,
        v0=start.v,
        friction=FRICTION,
        integrator=integrator,
    )


def _true(plant: ctkit.RobotModel, coulomb: bool = True) -> np.ndarray:
    return np.concatenate([plant.inertial_parameters(), FRICTION, np.zeros(2 if coulomb else 0)])


@pytest.fixture(scope="module")
def euler_run(arm: ctkit.RobotModel, plant: ctkit.RobotModel) -> ctkit.SimulationResult:
    return _run(arm, plant, 1.0, "euler")


def test_noise_free_run_gives_the_true_base_parameters_to_1e_8(arm, plant, euler_run):
    # semi-implicit Euler with one plant step: q̈_k = (q̇_k+1 − q̇_k)/dt is the plant's own
    result = identify(arm, Recording.from_result(euler_run, "euler"))
    true = result.base.of(_true(plant))
    error = np.abs(result.values - true) / np.maximum(np.abs(true), 1.0)
    assert error.max() < 1e-8
    assert result.rank == 10  # 6 inertial + 2 viscous + 2 Coulomb
    assert result.residual_rms.max() < 1e-9
    # the consistent model reproduces the same base parameters (to its optimiser's tolerance)
    consistent = result.base.of(result.parameters)
    assert np.abs(consistent - true).max() < 1e-6
    assert result.viscous == pytest.approx(FRICTION, abs=1e-6)


def test_lab_arm_rank_is_the_closed_form_3n_and_3n_minus_2_without_gravity(arm):
    base = structural_base(arm)
    inertial = [text for text in base.texts() if not text.startswith("Fv")]
    assert len(inertial) == 3 * arm.nv == 6
    # the regrouping of the closed form, with l₁ = 1 m
    assert "m1·c1x + 1·m2" in inertial
    assert "I1yy + 1·m2" in inertial
    assert {"m1·c1z", "m2·c2x", "m2·c2z", "I2yy"} <= set(inertial)
    flat = arm.model.copy()
    flat.gravity = pin.Motion.Zero()
    horizontal = ctkit.RobotModel(flat, name="planar2dof-horizontal", ee_frame=arm.ee_frame)
    assert structural_base(horizontal).rank - arm.nv == 3 * arm.nv - 2


def test_panda_rank_is_the_regressor_rank():
    panda = ctkit.load_robot("panda")
    rng = np.random.default_rng(3)
    q = np.stack([panda.random_configuration(rng) for _ in range(40)])
    v, a = rng.standard_normal((2, 40, panda.nv))
    W = stacked_regressor(panda, Samples(q, v, a, np.zeros_like(v)), ())
    base = base_parameters(W, parameter_names(panda))
    assert base.rank == np.linalg.matrix_rank(W) == 43  # SVD rank, Panda's 43 base parameters
    # θ_b = K x reproduces the torques of any parameters x
    x = rng.standard_normal(W.shape[1])
    assert np.allclose(
        base.columns(W) @ base.of(x), W @ x, rtol=0.0, atol=1e-9 * np.abs(W @ x).max()
    )


def test_spread_over_seeds_matches_the_reported_standard_deviations(arm, plant, euler_run):
    # torque measurement noise on a noise-free run: θ̂ − θ is Gaussian with the reported
    # covariance, so Σ_s (θ̂_s − θ)ᵀ C_s⁻¹ (θ̂_s − θ) ~ χ²(S r) (σ estimated from ~1000 residuals
    # per joint: a 0.1 % effect); the bounds are its 0.05 % and 99.95 % quantiles
    recording = Recording.from_result(euler_run, "euler")
    sigma = np.array([0.5, 0.2])
    true = None
    statistic, dof = 0.0, 0
    for seed in range(6):
        noise = np.random.default_rng(seed).standard_normal(recording.tau.shape) * sigma
        noisy = dataclasses.replace(recording, tau=recording.tau + noise)
        result = identify(arm, noisy, friction=("viscous",), consistent=False)
        true = result.base.of(_true(plant, coulomb=False)) if true is None else true
        error = result.values - true
        statistic += float(error @ np.linalg.solve(result.covariance, error))
        dof += result.rank
        assert result.noise == pytest.approx(sigma, rel=0.1)
    low, high = scipy.stats.chi2.ppf([0.0005, 0.9995], dof)
    assert low < statistic < high
    assert not low < statistic / 4.0 < high  # standard deviations half as large would fail


def test_consistent_estimate_is_physical_where_least_squares_is_not(arm, plant, euler_run):
    # point masses: every true pseudo-inertia is singular (rank one), so noise pushes the
    # least-squares parameters nearest the file outside the positive semidefinite cone
    recording = Recording.from_result(euler_run, "euler")
    noise = np.random.default_rng(7).standard_normal(recording.tau.shape) * 0.5
    result = identify(arm, dataclasses.replace(recording, tau=recording.tau + noise))
    assert not all(result.consistent_links(result.unconstrained))
    assert all(result.consistent_links())
    for j in range(1, result.model.model.njoints):
        J = result.model.model.inertias[j].toPseudoInertia().toMatrix()
        assert np.linalg.eigvalsh(J)[0] >= 0.0
    # the constrained fit stays within the data's precision of the least-squares one
    shift = (result.base.of(result.parameters) - result.values) / result.std
    assert np.abs(shift).max() < 5.0
    assert (result.coulomb >= 0.0).all()
    assert (result.viscous >= 0.0).all()
    # the identified model is a RobotModel computed torque accepts as it is
    ctkit.simulate(result.model, ComputedTorque(result.model, 100.0, 20.0), _reference(), 0.05)


def _reference() -> SumOfSinusoids:
    return SumOfSinusoids.excitation(np.zeros(2), 0.2, 2.0)


def test_log_cholesky_parametrisation_round_trip_and_jacobian():
    rng = np.random.default_rng(0)
    z = rng.standard_normal(10)
    x, jacobian = log_cholesky_jacobian(z)
    assert is_consistent(x)
    assert to_log_cholesky(x) == pytest.approx(z, abs=1e-12)
    numeric = np.column_stack(
        [
            (from_log_cholesky(z + 1e-6 * e) - from_log_cholesky(z - 1e-6 * e)) / 2e-6
            for e in np.eye(10)
        ]
    )
    assert np.abs(jacobian - numeric).max() < 1e-7
    body = pin.Inertia.FromDynamicParameters(x)
    assert np.allclose(body.toPseudoInertia().toMatrix(), _pseudo(x))


def _pseudo(x: np.ndarray) -> np.ndarray:
    from ctkit.identification.consistent import pseudo_inertia_of

    return pseudo_inertia_of(x)


def test_recording_without_accelerations_gives_the_parameters_within_the_filter_error(arm, plant):
    run = _run(arm, plant, 2.0)  # RK4: the recorded q, q̇ are the continuous plant's
    true = None
    for recording in (
        Recording.from_result(run),
        dataclasses.replace(Recording.from_result(run), v=None),
    ):
        result = identify(arm, recording, friction=("viscous",))
        true = result.base.of(_true(plant, coulomb=False)) if true is None else true
        # filter and central differences: q̈ errors ~ 1e-6 of the signal (ZOH, O(dt²)), edges
        assert np.abs(result.values - true).max() < 2e-4 * np.abs(true).max()
        assert result.cutoff == pytest.approx(20.0 * 1.5, rel=0.2)
    with pytest.raises(InvalidParameterError, match="attenuates"):
        prepare(Recording.from_result(run), cutoff=1.0)


def test_optimised_excitation_is_better_conditioned_and_inside_the_limits(arm):
    kwargs = {"period": 4.0, "harmonics": 3, "acceleration_limit": 10.0, "margin": 0.1}
    start = optimise_excitation(arm, max_iterations=0, **kwargs)
    best = optimise_excitation(arm, max_iterations=15, **kwargs)
    base = structural_base(arm)
    assert excitation_condition(arm, best, 4.0, base=base) < 0.5 * excitation_condition(
        arm, start, 4.0, base=base
    )
    states = best.sample(np.linspace(0.0, 4.0, 4001))
    limits = arm.limits
    assert (states.q >= limits.lower + 0.1 - 1e-9).all()
    assert (states.q <= limits.upper - 0.1 + 1e-9).all()
    assert (np.abs(states.v) <= limits.velocity).all()
    assert (np.abs(states.a) <= 10.0 + 1e-9).all()
    assert np.allclose(best.omegas, 2 * np.pi / 4.0 * np.arange(1, 4))


def test_validation_table_and_cli_on_a_csv_written_here(arm, plant, tmp_path, capsys):
    run = _run(arm, plant, 2.0)
    held_out = _run(arm, plant, 2.0, seed=1)
    for name, result in (("log", run), ("held", held_out)):
        table = np.column_stack([result.t, result.q, result.tau])
        np.savetxt(
            tmp_path / f"{name}.csv", table, delimiter=",", header="time,p1,p2,u1,u2", comments=""
        )
    columns = ["t=time", "q=p1,p2", "tau=u1,u2"]
    log, held = str(tmp_path / "log.csv"), str(tmp_path / "held.csv")
    assert (
        main(
            [
                "identify",
                log,
                "--robot",
                "planar2dof",
                "--held-torque",
                "--columns",
                *columns,
                "--validate",
                held,
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "10 base parameters" in out
    assert "I1yy + 1·m2" in out
    assert "held-out log" in out
    recording = dataclasses.replace(
        read_recording(held, {"t": "time", "q": ["p1", "p2"], "tau": ["u1", "u2"]}), held=True
    )
    result = identify(
        arm,
        dataclasses.replace(
            read_recording(log, {"t": "time", "q": ["p1", "p2"], "tau": ["u1", "u2"]}), held=True
        ),
    )
    validation = result.validate(recording)
    assert (validation.identified < 0.01 * validation.file).all()
    assert f"{validation.file[0]:.4g}" in out
    with pytest.raises(RecordingError, match="p1"):
        read_recording(log, {"t": "time", "q": "position", "tau": ["u1", "u2"]})
    assert main(["identify", log, "--robot", "planar2dof"]) == 2
    assert "no column 't'" in capsys.readouterr().err


def test_viscous_and_coulomb_friction_of_the_plant_are_identified(arm, plant):
    friction = pytest.importorskip("ctkit.sim.friction")  # the plant's Coulomb model (issue 21)
    reference = SumOfSinusoids.excitation(np.zeros(2), 0.8, 2.0, harmonics=3)
    start = reference.sample(0.0)
    run = ctkit.simulate(
        plant,
        ComputedTorque(arm, 100.0, 20.0),
        reference,
        4.0,
        q0=start.q,
        v0=start.v,
        friction=friction.JointFriction(FRICTION, [1.0, 0.5]),
    )
    result = identify(arm, run, consistent=False)
    # the rows next to reversals left out (REVERSAL_PERIODS): without that, +8 % and −4 %
    assert result.viscous == pytest.approx(FRICTION, rel=5e-3)
    assert result.coulomb == pytest.approx([1.0, 0.5], rel=5e-3)
