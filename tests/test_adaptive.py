"""Slotine–Li adaptive control, its parameter sets, and the convergence report."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ctkit
from ctkit.controllers import ComputedTorque, SlidingMode, SlotineLiAdaptive
from ctkit.identification.adaptation import excitation
from ctkit.identification.parameters import ParameterSet, convergence
from ctkit.trajectory import JointSample, SetPoint, Sinusoid, SumOfSinusoids

LAB_REFERENCE = Sinusoid(1.0, 1.0, dof=2)  # q1 = q2 = sin t
LAB_MASSES = np.array([0.8, 2.3])


@pytest.fixture(scope="module")
def plant(arm: ctkit.RobotModel) -> ctkit.RobotModel:
    return arm.scaled(LAB_MASSES)


def lyapunov_terms(
    result: ctkit.SimulationResult, plant: ctkit.RobotModel
) -> tuple[np.ndarray, np.ndarray]:
    """½ rᵀ M r and ½ φ̃ᵀ φ̃ at every sample."""
    r = result.signals["r"]
    kinetic = np.array(
        [0.5 * ri @ plant.mass_matrix(qi) @ ri for ri, qi in zip(r, result.q, strict=True)]
    )
    return kinetic, 0.5 * np.sum((result.signals["phi_hat"] - LAB_MASSES) ** 2, axis=1)


# ---------------------------------------------------------------------- parameter sets


def test_link_scales_of_one_kilogram_links_are_the_masses(
    arm: ctkit.RobotModel, plant: ctkit.RobotModel
) -> None:
    scales = ParameterSet.link_scales(arm)
    assert scales.size == 2
    np.testing.assert_allclose(scales.values_of(plant), LAB_MASSES, atol=1e-12)
    np.testing.assert_allclose(scales.values_of(arm), scales.nominal, atol=1e-12)
    np.testing.assert_allclose(
        scales.known + scales.basis @ LAB_MASSES, plant.inertial_parameters(), atol=1e-12
    )


def test_payload_parameters_are_mass_first_moment_and_inertia_about_the_frame(
    panda: ctkit.RobotModel,
) -> None:
    com = np.array([0.01, -0.02, 0.05])
    inertia_com = np.array([[0.02, 0.001, 0.0], [0.001, 0.03, -0.002], [0.0, -0.002, 0.01]])
    loaded = panda.with_payload(2.0, com=com, inertia=inertia_com)
    payload = ParameterSet.payload(panda)
    phi = payload.values_of(loaded)
    about_frame = inertia_com + 2.0 * (com @ com * np.eye(3) - np.outer(com, com))
    (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = about_frame
    np.testing.assert_allclose(
        phi, [2.0, *(2.0 * com), ixx, ixy, iyy, ixz, iyz, izz], rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(
        payload.known + payload.basis @ phi, loaded.inertial_parameters(), atol=1e-12
    )
    np.testing.assert_array_equal(payload.values_of(panda), np.zeros(10))


def test_inertial_set_of_chosen_links_keeps_the_others_known(panda: ctkit.RobotModel) -> None:
    chosen = ParameterSet.inertial(panda, ["panda_joint7", "panda_link5"])
    assert chosen.size == 20
    assert chosen.names[0] == "panda_joint5 m [kg]"
    assert chosen.mass_indices == (0, 10)
    perturbed = panda.perturbed(0.2, seed=3)
    pi = perturbed.inertial_parameters()
    np.testing.assert_allclose(chosen.values_of(perturbed), np.r_[pi[40:50], pi[60:70]])
    with pytest.raises(ctkit.JointNotFoundError, match="panda_joint1"):
        ParameterSet.inertial(panda, ["no_such_link"])


@pytest.mark.parametrize("kind", ["link-scales", "inertial", "payload"])
def test_torque_with_true_parameters_is_the_plant_reference_torque_plus_kv_r(
    panda: ctkit.RobotModel, kind: str
) -> None:
    plant = {
        "link-scales": panda.scaled(np.linspace(0.5, 2.0, 7)),
        "inertial": panda.perturbed(0.3, seed=1),
        "payload": panda.with_payload(2.0, com=[0.0, 0.02, 0.05]),
    }[kind]
    controller = SlotineLiAdaptive(panda, lam=4.0, kv=3.0, gamma=0.0, parameters=kind)
    controller.phi0 = controller.parameters.values_of(plant)
    controller.reset(0.0, panda.home(), np.zeros(7))
    rng = np.random.default_rng(2)
    q, v = panda.random_configuration(rng), rng.standard_normal(7)
    ref = JointSample(panda.random_configuration(rng), *rng.standard_normal((2, 7)))
    e, e_dot = ref.q - q, ref.v - v
    v_r, a_r = ref.v + 4.0 * e, ref.a + 4.0 * e_dot
    expected = (
        plant.mass_matrix(q) @ a_r
        + plant.coriolis_matrix(q, v) @ v_r
        + plant.gravity(q)
        + 3.0 * (e_dot + 4.0 * e)
    )
    np.testing.assert_allclose(controller.compute(0.0, q, v, ref), expected, atol=1e-9)


# ---------------------------------------------------------------------- closed loop


def test_true_parameters_without_adaptation_give_the_exact_error_dynamics(
    arm: ctkit.RobotModel, plant: ctkit.RobotModel
) -> None:
    # With φ̂ = φ: M ṙ + C r = −K_v r, so ½ rᵀ M r decays at least as exp(−2 k_v t / λ_max(M)),
    # and e (ė = −Λe + r) follows: the tracking of exact computed torque.
    results = {
        name: ctkit.simulate(
            plant,
            SlotineLiAdaptive(arm, 5.0, 100.0, 0.0, phi0=phi0),
            LAB_REFERENCE,
            3.0,
            q0=np.zeros(2),
        )
        for name, phi0 in (("true", LAB_MASSES), ("nominal", np.ones(2)))
    }
    exact = results["true"]
    kinetic, _ = lyapunov_terms(exact, plant)
    lam_max = max(np.linalg.eigvalsh(plant.mass_matrix(q)).max() for q in exact.q)
    bound = kinetic[0] * np.exp(-2.0 * 100.0 * exact.t / lam_max)
    live = bound > 1e-8 * kinetic[0]
    assert np.all(kinetic[live] <= 1.001 * bound[live])
    np.testing.assert_array_equal(exact.signals["phi_hat"], np.tile(LAB_MASSES, (exact.t.size, 1)))
    late_exact = exact.metrics(window=(2.0, 3.0)).max_abs_error
    late_nominal = results["nominal"].metrics(window=(2.0, 3.0)).max_abs_error
    computed_torque = ctkit.simulate(
        plant, ComputedTorque(plant, 500.0, 105.0), LAB_REFERENCE, 3.0, q0=np.zeros(2)
    )  # exact CT with poles −5 and −100
    late_ct = computed_torque.metrics(window=(2.0, 3.0)).max_abs_error
    assert np.all(late_exact < 1e-4)
    assert np.all(late_ct < 1e-4)
    assert np.all(late_nominal > 30.0 * late_exact)


def test_inertia_feedback_with_true_parameters_is_computed_torque_plus_c_r(
    panda: ctkit.RobotModel,
) -> None:
    # τ = M(q̈_r + k r) + C q̇_r + g = M(q̈_d + (λ + k) ė + λk e) + C q̇ + g + C r
    loaded = panda.with_payload(2.0, com=[0.01, 0.0, 0.05])
    payload = ParameterSet.payload(panda)
    adaptive = SlotineLiAdaptive(
        panda, 5.0, 0.0, 0.0, payload, payload.values_of(loaded), inertia_rate=50.0
    )
    computed_torque = ComputedTorque(loaded, 250.0, 55.0)
    rng = np.random.default_rng(7)
    for _ in range(3):
        q, v = panda.random_configuration(rng), rng.standard_normal(7)
        ref = JointSample(q + 0.1 * rng.standard_normal(7), *rng.standard_normal((2, 7)))
        r = ref.v - v + 5.0 * (ref.q - q)
        difference = adaptive.compute(0.0, q, v, ref) - computed_torque.compute(0.0, q, v, ref)
        np.testing.assert_allclose(difference, loaded.coriolis_matrix(q, v) @ r, atol=1e-9)


@pytest.mark.parametrize(
    ("kv", "inertia_rate", "bound"),
    [(10.0, 0.0, 0.03), (0.0, 10.0, 0.04)],  # measured at dt/4: 0.019 and 0.034
)
def test_lyapunov_function_loses_exactly_the_dissipation_up_to_the_sampling_error(
    arm: ctkit.RobotModel, plant: ctkit.RobotModel, kv: float, inertia_rate: float, bound: float
) -> None:
    # V = ½ rᵀ M r + ½ φ̃ᵀ Γ⁻¹ φ̃ has V̇ = −rᵀ (K_v + k M) r, M the plant's: V(t) + ∫ rᵀ (K_v + k M) r
    # = V(0), to O(dt).
    drift = []
    for dt in (1e-3, 2.5e-4):
        result = ctkit.simulate(
            plant,
            SlotineLiAdaptive(arm, 5.0, kv, 10.0, phi0=np.zeros(2), inertia_rate=inertia_rate),
            LAB_REFERENCE,
            3.0,
            q0=np.zeros(2),
            dt=dt,
        )
        kinetic, estimate = lyapunov_terms(result, plant)
        v_total = kinetic + estimate / 10.0
        r = result.signals["r"]
        power = kv * np.sum(r**2, axis=1) + 2.0 * inertia_rate * kinetic
        dissipated = np.concatenate([[0.0], np.cumsum(power[:-1]) * dt])
        drift.append(np.abs(v_total + dissipated - v_total[0]).max() / v_total[0])
    assert drift[1] < bound
    assert drift[1] < 0.35 * drift[0]


def test_masses_converge_to_the_plant_under_the_lab_excitation(
    arm: ctkit.RobotModel, plant: ctkit.RobotModel
) -> None:
    controller = SlotineLiAdaptive(arm, 5.0, 100.0, 10.0, phi0=np.zeros(2))
    result = ctkit.simulate(plant, controller, LAB_REFERENCE, 8.0, q0=np.zeros(2))
    report = convergence(result.t, result.signals["phi_hat"], LAB_MASSES, rtol=0.02)
    assert report.converged.all()
    assert np.all(report.time < 4.0)
    assert np.all(report.relative_error < 0.005)
    assert np.all(result.metrics(window=(6.0, 8.0)).max_abs_error < 1e-3)


def test_projection_keeps_the_estimated_masses_non_negative(
    arm: ctkit.RobotModel, plant: ctkit.RobotModel
) -> None:
    runs = {
        projected: ctkit.simulate(
            plant,
            SlotineLiAdaptive(arm, 5.0, 10.0, 10.0, phi0=np.zeros(2), nonnegative_masses=projected),
            LAB_REFERENCE,
            6.0,
            q0=np.zeros(2),
        ).signals["phi_hat"]
        for projected in (False, True)
    }
    assert runs[False][:, 0].min() < -1.0  # without it m̂1 swings far below zero
    assert runs[True].min() == 0.0
    np.testing.assert_allclose(runs[True][-1], LAB_MASSES, rtol=0.02)


def test_panda_learns_an_unknown_payload_mass(panda: ctkit.RobotModel) -> None:
    loaded = panda.with_payload(2.0, com=[0.0, 0.0, 0.05])
    reference = SumOfSinusoids.excitation(panda.home(), 0.3, 2.0)
    gamma = np.r_[10.0, np.full(3, 2.0), np.full(6, 0.002)]
    controller = SlotineLiAdaptive(
        panda, 5.0, 50.0 * panda.mass_matrix(panda.home()), gamma, parameters="payload"
    )
    start = reference.sample(0.0)
    result = ctkit.simulate(loaded, controller, reference, 3.0, q0=start.q, v0=start.v)
    report = convergence(
        result.t, result.signals["phi_hat"], controller.parameters.values_of(loaded), rtol=0.05
    )
    assert report.converged[0]
    assert report.time[0] < 1.0
    assert abs(report.final[0] - 2.0) < 0.02


@pytest.mark.parametrize(("kv", "inertia_rate"), [(100.0, 0.0), (0.0, 50.0)])
def test_hold_correction_removes_the_sampling_drift_of_true_estimates(
    arm: ctkit.RobotModel, plant: ctkit.RobotModel, kv: float, inertia_rate: float
) -> None:
    # Started at the truth on the reference, φ̂ drifts only because the zero-order hold leaves
    # r = O(dt) correlated with Y; r_hold models that part (measured: 23 to 44 times less drift).
    start = LAB_REFERENCE.sample(0.0)
    drift = [
        np.abs(
            ctkit.simulate(
                plant,
                SlotineLiAdaptive(
                    arm,
                    5.0,
                    kv,
                    10.0,
                    phi0=LAB_MASSES,
                    inertia_rate=inertia_rate,
                    hold_correction=corrected,
                ),
                LAB_REFERENCE,
                8.0,
                q0=start.q,
                v0=start.v,
            ).signals["phi_hat"]
            - LAB_MASSES
        ).max()
        for corrected in (False, True)
    ]
    assert drift[0] > 1e-3
    assert drift[1] < 0.1 * drift[0]


def test_panda_adaptive_payload_ends_tracking_like_exact_computed_torque(
    panda: ctkit.RobotModel,
) -> None:
    # The design of examples/panda_payload.py: feedback k M̂(q) r with CT's poles (−5, −50),
    # Γ = α R̄⁻¹ from the reference's information matrix, and the hold correction. CT knows the
    # payload; the adaptive law starts from none. Over [18, 20] s: measured 0.99× CT here
    # (0.91–1.04× over the 2 s windows after 12 s); 1.25× leaves room for the last transients.
    # Then the learned payload, frozen (Γ = 0), on another motion: measured 1.03× CT; without
    # the hold correction the learned estimate carries the sampling bias and that is 21×.
    loaded = panda.with_payload(2.0, com=[0.0, 0.0, 0.05])
    payload = ParameterSet.payload(panda)
    true = payload.values_of(loaded)
    learning = SumOfSinusoids.excitation(panda.home(), 0.3, 2.0)
    gamma = excitation(panda, payload, learning, 20.0, inertia_rate=50.0).gain(20.0)
    adaptive = SlotineLiAdaptive(
        panda, 5.0, 0.0, gamma, payload, inertia_rate=50.0, hold_correction=True
    )
    start = learning.sample(0.0)
    # the estimate converges to the payload when the plant is the rigid model the regressor
    # describes: the file's joint damping (0.003 N·m·s/rad) is left out (friction=None)
    runs = [
        ctkit.simulate(loaded, law, learning, 20.0, q0=start.q, v0=start.v, friction=None)
        for law in (adaptive, ComputedTorque(loaded, 250.0, 55.0))
    ]
    errors = [run.metrics(window=(18.0, 20.0)).rms_error.max() for run in runs]
    estimates = runs[0].signals["phi_hat"]
    report = convergence(runs[0].t, estimates, true, rtol=0.05, atol=1e-3)
    assert errors[0] <= 1.25 * errors[1]
    assert report.converged.all()
    assert report.time[0] < 0.5
    # measured: m within 4e-5 kg, m·c within 4e-5 kg·m, I within 5e-5 kg·m² (I_xx)
    np.testing.assert_allclose(report.final, true, rtol=0, atol=1e-4)
    task = SumOfSinusoids.excitation(panda.home(), 0.3, 2.0, seed=1)
    start = task.sample(0.0)
    frozen = SlotineLiAdaptive(panda, 5.0, 0.0, 0.0, payload, estimates[-1], inertia_rate=50.0)
    task_errors = [
        ctkit.simulate(loaded, law, task, 10.0, q0=start.q, v0=start.v, friction=None)
        .metrics(window=(8.0, 10.0))
        .rms_error.max()
        for law in (frozen, ComputedTorque(loaded, 250.0, 55.0))
    ]
    assert task_errors[0] <= 1.5 * task_errors[1]


def test_excitation_measures_what_the_reference_excites(panda: ctkit.RobotModel) -> None:
    payload = ParameterSet.payload(panda)
    moving = SumOfSinusoids.excitation(panda.home(), 0.3, 2.0)
    stiff = excitation(panda, payload, moving, 4.0, kv=20.0)
    # K = K_v: R̄ ∝ K_v⁻¹; Γ = α R̄⁻¹ makes Γ R̄ = α I
    soft = excitation(panda, payload, moving, 4.0, kv=10.0)
    np.testing.assert_allclose(soft.information, 2.0 * stiff.information, rtol=1e-12)
    np.testing.assert_allclose(stiff.gain(3.0) @ stiff.information, 3.0 * np.eye(10), atol=1e-9)
    # at rest only gravity acts: m·c along gravity and m enter together and inertias not at all
    with pytest.raises(ctkit.InvalidParameterError, match="does not excite"):
        excitation(panda, payload, SetPoint(panda.home()), 1.0, inertia_rate=50.0)
    with pytest.raises(ctkit.InvalidParameterError, match="inertia_rate > 0"):
        excitation(panda, payload, moving, 1.0)


@pytest.mark.filterwarnings("ignore::ctkit.JointLimitWarning")  # a reference about 0, on purpose
def test_both_laws_track_on_an_arm_with_continuous_joints() -> None:
    # kinova: nq = 9, nv = 6, so e = q_d ⊖ q goes through Pinocchio's difference
    kinova = ctkit.load_robot("kinova")
    reference = SumOfSinusoids.excitation(np.zeros(6), 0.2, 1.0, harmonics=2)
    q0 = kinova.integrate(kinova.neutral(), np.full(6, 0.05))
    start_error = np.abs(kinova.difference(q0, kinova.integrate(kinova.neutral(), np.zeros(6))))
    inertia = np.diag(kinova.mass_matrix(q0))
    laws = (
        SlotineLiAdaptive(kinova, 5.0, 20.0 * kinova.mass_matrix(q0), 0.1),
        # K ∝ the joint inertias: a sampled boundary layer needs K·dt / (ε·M_ii) well below 1
        SlidingMode(kinova.scaled(0.7), 5.0, 45.0 * inertia, switching="sat", width=0.5),
    )
    for law in laws:
        result = ctkit.simulate(kinova, law, reference, 1.5, q0=q0)
        assert result.status == "completed"
        assert np.all(result.metrics(window=(1.0, 1.5)).max_abs_error < 0.2 * start_error.max())


def test_estimate_figure_needs_an_adaptive_run_and_one_name_per_estimate(
    arm: ctkit.RobotModel, plant: ctkit.RobotModel, tmp_path: Path
) -> None:
    from ctkit.plotting import plot_parameter_estimates

    adaptive = SlotineLiAdaptive(arm, 5.0, 100.0, 10.0, phi0=np.zeros(2))
    result = ctkit.simulate(plant, adaptive, LAB_REFERENCE, 0.2, q0=np.zeros(2))
    plot_parameter_estimates(result, adaptive.parameters.names, LAB_MASSES, tmp_path / "e.png")
    assert (tmp_path / "e.png").stat().st_size > 0
    with pytest.raises(ctkit.ShapeError, match="names"):
        plot_parameter_estimates(result, ["only one"])
    with pytest.raises(ctkit.ShapeError, match="true"):
        plot_parameter_estimates(result, adaptive.parameters.names, [1.0, 2.0, 3.0])
    other = ctkit.simulate(plant, SlidingMode(arm, 5.0, 1.0), LAB_REFERENCE, 0.1, q0=np.zeros(2))
    with pytest.raises(ctkit.InvalidParameterError, match="phi_hat"):
        plot_parameter_estimates(other, adaptive.parameters.names)


# ---------------------------------------------------------------------- reports and checks


def test_convergence_reports_when_each_estimate_entered_its_band_for_good() -> None:
    t = np.linspace(0.0, 5.0, 501)
    estimates = np.column_stack([2.0 * (1.0 - np.exp(-t)), np.full_like(t, 0.5), np.sin(t)])
    report = convergence(t, estimates, [2.0, 1.0, 0.0], rtol=0.05, atol=0.01)
    # band 0.05·2 + 0.01: 2e^−t <= 0.11 from t = ln(2/0.11); the second never gets there; sin t
    # ends at −0.96
    assert report.time[0] == pytest.approx(np.log(2.0 / 0.11), abs=0.01)
    assert report.converged.tolist() == [True, False, False]
    assert np.isinf(report.time[1:]).all()
    np.testing.assert_allclose(report.relative_error[:2], [np.exp(-5.0), 0.5], rtol=1e-9)
    assert "within at" in report.table(["a", "b", "c"])


def test_excitation_stays_within_its_amplitude_and_a_single_term_is_a_sinusoid() -> None:
    reference = SumOfSinusoids.excitation([0.1, -0.2, 0.3], amplitude=0.4, omega=1.5)
    q = reference.sample(np.linspace(0.0, 60.0, 6001)).q
    assert np.all(np.abs(q - [0.1, -0.2, 0.3]) <= 0.4 + 1e-12)
    assert np.all(np.ptp(q, axis=0) > 0.4)
    single = SumOfSinusoids([[0.3], [0.2]], [2.0], phases=[[0.0], [1.0]], offset=[0.5, 0.0])
    sinusoid = Sinusoid([0.3, 0.2], 2.0, phase=[0.0, 1.0], offset=[0.5, 0.0])
    t = np.linspace(0.0, 3.0, 7)
    for ours, theirs in zip(single.sample(t), sinusoid.sample(t), strict=True):
        np.testing.assert_allclose(ours, theirs, atol=1e-14)


def test_invalid_arguments_raise_with_the_fix(arm: ctkit.RobotModel) -> None:
    scaled = ctkit.ModelEstimate(arm, inertia=0.5)
    with pytest.raises(ctkit.InvalidParameterError, match="nominal"):
        SlotineLiAdaptive(scaled, 5.0, 10.0, 1.0)
    with pytest.raises(ctkit.InvalidParameterError, match="expected one of"):
        SlotineLiAdaptive(arm, 5.0, 10.0, 1.0, parameters="masses")
    with pytest.raises(ctkit.ShapeError, match="phi0"):
        SlotineLiAdaptive(arm, 5.0, 10.0, 1.0, phi0=np.zeros(3))
    with pytest.raises(ctkit.InvalidParameterError, match="diagonal"):
        SlotineLiAdaptive(arm, 5.0, 10.0, [[1.0, 0.5], [0.5, 1.0]], nonnegative_masses=True)
    with pytest.raises(ctkit.InvalidParameterError, match="positive definite"):
        SlotineLiAdaptive(arm, 5.0, 0.0, 1.0)
    with pytest.raises(ctkit.InvalidParameterError, match="inertia_rate"):
        SlotineLiAdaptive(arm, 5.0, 10.0, 1.0, inertia_rate=-1.0)
    with pytest.raises(ctkit.InvalidParameterError, match="another model"):
        SlotineLiAdaptive(
            arm, 5.0, 10.0, 1.0, parameters=ParameterSet.link_scales(ctkit.load_robot("ur5"))
        )
