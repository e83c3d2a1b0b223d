"""simulate + ComputedTorque: closed-loop behaviour against analytic error dynamics."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import failing_load
from scipy.linalg import expm

import ctkit
from ctkit import RobotModel, ShapeError, SimulationDivergedError, SimulationError
from ctkit.controllers import ComputedTorque, Controller
from ctkit.exceptions import InvalidParameterError, UnstableGainsError
from ctkit.trajectory import JointSample, SetPoint, Sinusoid

LAB_REFERENCE = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])


class ZeroTorque(Controller):
    """τ = 0: the arm swings freely."""

    def __init__(self, nv: int) -> None:
        self.nv = nv

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        return np.zeros(self.nv)


def energy(robot: RobotModel, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.array(
        [robot.kinetic_energy(a, b) + robot.potential_energy(a) for a, b in zip(q, v, strict=True)]
    )


@pytest.mark.parametrize("zeta", [1.0, 0.3, 2.0])
def test_ct_pd_error_follows_the_analytic_second_order_solution(
    lab: RobotModel, zeta: float
) -> None:
    """Perfect model, fast sampling: ë + Kd ė + Kp e = 0 exactly, so e(t) = [1 0] exp(A t) x0."""
    omega_n = 10.0
    kp, kd = omega_n**2, 2 * zeta * omega_n
    q0, v0 = np.array([0.05, -0.02]), np.array([0.0, 0.3])
    result = ctkit.simulate(
        lab, ComputedTorque(lab, kp, kd), LAB_REFERENCE, 1.0, dt=1e-4, q0=q0, v0=v0, plant_dt=1e-4
    )
    A = np.array([[0.0, 1.0], [-kp, -kd]])
    ref0 = LAB_REFERENCE.sample(0.0)
    for j in range(2):
        x0 = np.array([ref0.q[j] - q0[j], ref0.v[j] - v0[j]])
        expected = np.array([(expm(A * t) @ x0)[0] for t in result.t[::100]])
        np.testing.assert_allclose(result.error[::100, j], expected, atol=2e-4 * np.abs(x0).max())


def test_pd_leaves_the_steady_state_error_minv_tau_d_over_kp(lab: RobotModel) -> None:
    """ë + Kd ė + Kp e = M⁻¹ τ_D, so at rest Kp e = M(q)⁻¹ τ_D."""
    q_d = np.array([0.4, -0.6])
    tau_d = np.array([1.0, 1.0])
    result = ctkit.simulate(
        lab, ComputedTorque(lab, 100.0, 20.0), SetPoint(q_d), 3.0, disturbance=tau_d
    )
    e_final = result.error[-1]
    expected = np.linalg.solve(lab.mass_matrix(result.q[-1]), tau_d) / 100.0
    np.testing.assert_allclose(e_final, expected, rtol=1e-6)
    assert np.abs(e_final).max() > 1e-3  # a real, visible offset


def test_pid_removes_the_steady_state_error(lab: RobotModel) -> None:
    q_d = np.array([0.4, -0.6])
    result = ctkit.simulate(
        lab, ComputedTorque(lab, 300.0, 30.0, 1000.0), SetPoint(q_d), 4.0, disturbance=1.0
    )
    assert np.abs(result.error[-1]).max() < 1e-6
    # the integrator holds the disturbance: ë + Kd ė + Kp e + Ki ε = M⁻¹ τ_D, so Ki ε = M⁻¹ τ_D
    integral = result.signals["integral_error"][-1]
    expected = np.linalg.solve(lab.mass_matrix(result.q[-1]), np.ones(2))
    np.testing.assert_allclose(1000.0 * integral, expected, rtol=1e-4)


def test_sampled_ct_pd_matches_the_discrete_time_error_dynamics() -> None:
    """With a zero-order hold the error obeys x_{k+1} = (A_d − B_d K) x_k, not the continuous law.

    A_d = [[1, T], [0, 1]], B_d = [T²/2, T]: the acceleration command is held over each period.
    It is exact up to the drift of M(q) within a period (gravity off here, so that is all).
    """
    arm = ctkit.load_robot("planar2dof", gravity=[0.0, 0.0, 0.0])
    T, kp, kd = 0.05, 100.0, 20.0
    q_d = np.array([0.3, 0.5])
    x0 = np.array([0.01, 0.0])
    result = ctkit.simulate(
        arm,
        ComputedTorque(arm, kp, kd),
        SetPoint(q_d),
        1.0,
        dt=T,
        q0=q_d - x0[0],
        integrator="adaptive",
    )
    phi = np.array([[1 - T**2 / 2 * kp, T - T**2 / 2 * kd], [-T * kp, 1 - T * kd]])
    A = np.array([[0.0, 1.0], [-kp, -kd]])
    discrete = np.array([(np.linalg.matrix_power(phi, k) @ x0)[0] for k in range(len(result.t))])
    continuous = np.array([(expm(A * t) @ x0)[0] for t in result.t])
    for j in range(2):
        off_discrete = np.abs(result.error[:, j] - discrete).max()
        off_continuous = np.abs(result.error[:, j] - continuous).max()
        assert off_discrete < 0.02 * x0[0]
        assert off_discrete < 0.1 * off_continuous  # sampling really matters


def test_lab_sampling_at_100_ms_does_not_converge_and_slower_diverges(lab: RobotModel) -> None:
    """At T = 0.1 s the sampled loop is marginal: A_d − B_d K has the eigenvalue −1."""
    ref = LAB_REFERENCE
    fast = ctkit.simulate(lab, ComputedTorque(lab, 100.0, 20.0), ref, 6.0, dt=0.001, q0=np.zeros(2))
    slow = ctkit.simulate(lab, ComputedTorque(lab, 100.0, 20.0), ref, 6.0, dt=0.1, q0=np.zeros(2))
    late = slow.t >= 4.0
    assert np.abs(slow.error[late]).max() > 50 * np.abs(fast.error[fast.t >= 4.0]).max()
    with pytest.raises(SimulationDivergedError) as info:
        ctkit.simulate(
            lab, ComputedTorque(lab, 100.0, 20.0), ref, 30.0, dt=0.15, q0=np.zeros(2), max_state=1e3
        )
    partial = info.value.result
    assert partial is not None
    assert partial.status == "diverged"
    assert 0 < partial.t[-1] < 30.0
    assert np.all(np.isfinite(partial.q))
    assert info.value.time > partial.t[-1]


def test_free_frictionless_arm_conserves_energy(lab: RobotModel) -> None:
    result = ctkit.simulate(lab, ZeroTorque(2), SetPoint([0.0, 0.0]), 3.0, q0=[0.0, 0.0])
    E = energy(lab, result.q, result.v)
    assert np.abs(E - E[0]).max() < 1e-6 * 9.81 * 3  # chaotic double pendulum, RK4 at 1 ms
    assert np.abs(result.v).max() > 1.0  # it really moved


def test_free_panda_conserves_energy_with_adaptive_integration() -> None:
    panda = ctkit.load_robot("panda")
    result = ctkit.simulate(  # (conservation needs the rigid plant: not the file's damping)
        panda,
        ZeroTorque(7),
        SetPoint(panda.home()),
        0.5,
        dt=0.01,
        integrator="adaptive",
        friction=None,
    )
    E = energy(panda, result.q, result.v)
    assert np.abs(E - E[0]).max() < 1e-6


def test_viscous_friction_dissipates_energy(lab: RobotModel) -> None:
    result = ctkit.simulate(lab, ZeroTorque(2), SetPoint([0.0, 0.0]), 2.0, friction=0.5)
    assert np.all(np.diff(energy(lab, result.q, result.v)) <= 1e-9)


def test_integrators_agree(lab: RobotModel) -> None:
    runs = {
        name: ctkit.simulate(
            lab,
            ComputedTorque(lab, 100.0, 20.0),
            LAB_REFERENCE,
            1.0,
            dt=0.01,
            q0=np.zeros(2),
            integrator=name,
            plant_dt=1e-3,
        )
        for name in ("rk4", "adaptive", "euler")
    }
    np.testing.assert_allclose(runs["rk4"].q, runs["adaptive"].q, atol=1e-9)
    np.testing.assert_allclose(runs["euler"].q, runs["adaptive"].q, atol=1e-3)


def test_torque_is_held_between_samples_and_saturated(lab: RobotModel) -> None:
    result = ctkit.simulate(
        lab,
        ComputedTorque(lab, 2500.0, 100.0),
        LAB_REFERENCE,
        1.0,
        q0=np.zeros(2),
        torque_limit=35.0,
    )
    assert np.abs(result.tau).max() <= 35.0
    assert np.abs(result.tau_cmd).max() > 35.0
    np.testing.assert_array_equal(result.tau, np.clip(result.tau_cmd, -35.0, 35.0))
    assert result.metrics().time_in_saturation[0] > 0
    urdf = ctkit.simulate(
        lab, ComputedTorque(lab, 2500.0, 100.0), LAB_REFERENCE, 0.1, torque_limit="urdf"
    )
    np.testing.assert_allclose(urdf.torque_limit, [500.0, 500.0])


def test_time_varying_disturbance_is_applied_and_logged(lab: RobotModel) -> None:
    def load(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.array([np.sin(t), 0.5])

    result = ctkit.simulate(
        lab, ComputedTorque(lab, 100.0, 20.0), SetPoint([0.2, 0.1]), 1.0, disturbance=load
    )
    np.testing.assert_allclose(result.disturbance[:, 0], np.sin(result.t))
    np.testing.assert_allclose(result.disturbance[:, 1], 0.5)
    assert np.abs(result.error[-1]).max() > 1e-3


def test_integral_signal_is_the_running_sum_of_the_error(lab: RobotModel) -> None:
    dt = 1e-3
    result = ctkit.simulate(
        lab, ComputedTorque(lab, 300.0, 30.0, 1000.0), LAB_REFERENCE, 0.5, dt=dt, q0=np.zeros(2)
    )
    expected = np.vstack([np.zeros(2), np.cumsum(result.error[:-1], axis=0) * dt])
    np.testing.assert_allclose(result.signals["integral_error"], expected, atol=1e-15)
    kp, kd, ki = 300.0, 30.0, 1000.0
    a_cmd = result.a_ref + kd * result.velocity_error + kp * result.error + ki * expected
    np.testing.assert_allclose(result.signals["a_cmd"], a_cmd, atol=1e-9)


@pytest.mark.parametrize("name", ["panda", "ur5", "kinova"])
def test_ct_pid_tracks_on_urdf_arms(name: str) -> None:
    arm = ctkit.load_robot(name)
    offset = arm.difference(arm.neutral(), arm.home())
    ref = Sinusoid(0.2, 2.0, phase=np.arange(arm.nv), offset=offset)
    result = ctkit.simulate(
        arm,
        ComputedTorque(arm, 400.0, 40.0, 2000.0),
        ref,
        1.0,
        q0=arm.integrate(arm.neutral(), ref.sample(0.0).q),
        v0=ref.sample(0.0).v,
    )
    assert result.q.shape == (1001, arm.nq)
    assert np.abs(result.error).max() < 1e-3


def test_controller_failure_keeps_the_run_so_far(lab: RobotModel) -> None:
    class Breaks(ZeroTorque):
        def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
            if t > 0.25:
                raise RuntimeError("sensor lost")
            return np.zeros(2)

    with pytest.raises(SimulationError, match="sensor lost") as info:
        ctkit.simulate(lab, Breaks(2), SetPoint([0.0, 0.0]), 1.0)
    partial = info.value.result
    assert partial is not None
    assert partial.status == "failed"
    assert partial.t[-1] == pytest.approx(0.25)


def test_wrong_inputs_name_the_argument(lab: RobotModel) -> None:
    ct = ComputedTorque(lab, 100.0, 20.0)
    with pytest.raises(ShapeError, match="q0"):
        ctkit.simulate(lab, ct, LAB_REFERENCE, 1.0, q0=np.zeros(3))
    with pytest.raises(ShapeError, match="disturbance"):
        ctkit.simulate(lab, ct, LAB_REFERENCE, 1.0, disturbance=[1.0, 2.0, 3.0])
    with pytest.raises(ShapeError, match="reference"):
        ctkit.simulate(lab, ct, Sinusoid(0.1, 1.0, dof=3), 1.0)
    with pytest.raises(ShapeError, match="controller"):
        ctkit.simulate(lab, ComputedTorque(ctkit.load_robot("ur5"), 1.0, 2.0), LAB_REFERENCE, 1.0)
    with pytest.raises(InvalidParameterError, match="integrator"):
        ctkit.simulate(lab, ct, LAB_REFERENCE, 1.0, integrator="rk45")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="dt"):
        ctkit.simulate(lab, ct, LAB_REFERENCE, 1.0, dt=0.0)
    with pytest.raises(InvalidParameterError, match="torque_limit"):
        ctkit.simulate(lab, ct, LAB_REFERENCE, 1.0, torque_limit=-1.0)

    class WrongSize(ZeroTorque):
        def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
            return np.zeros(3)

    with pytest.raises(ShapeError, match=r"WrongSize.compute\(\) result"):
        ctkit.simulate(lab, WrongSize(2), LAB_REFERENCE, 1.0)


def test_gains_are_validated_when_the_controller_is_built(lab: RobotModel) -> None:
    with pytest.raises(UnstableGainsError, match="Kd"):
        ComputedTorque(lab, kp=100.0, kd=2.0, ki=500.0)  # Kd Kp = 200 < Ki
    with pytest.raises(InvalidParameterError, match="kp"):
        ComputedTorque(lab, kp=-100.0, kd=20.0)
    with pytest.raises(ShapeError, match="kd"):
        ComputedTorque(lab, kp=100.0, kd=[1.0, 2.0, 3.0])
    coupled = ComputedTorque(lab, kp=[[100.0, 10.0], [10.0, 100.0]], kd=np.diag([20.0, 20.0]))
    result = ctkit.simulate(lab, coupled, SetPoint([0.1, 0.1]), 2.0, q0=np.zeros(2))
    assert np.abs(result.error[-1]).max() < 1e-4


def test_a_failing_disturbance_keeps_the_samples_logged_before(lab: RobotModel) -> None:
    load = failing_load(after=0.5)
    with pytest.raises(SimulationError, match="load cell unplugged") as info:
        ctkit.simulate(
            lab, ComputedTorque(lab, 100.0, 20.0), SetPoint([0.1, 0.1]), 1.0, disturbance=load
        )
    partial = info.value.result
    assert partial is not None
    assert 0.5 <= partial.t[-1] < 0.51
    np.testing.assert_array_equal(partial.disturbance, 1.0)


def test_a_disturbance_that_changes_shape_mid_run_keeps_the_result(lab: RobotModel) -> None:
    def load(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.zeros(2) if t < 0.2 else np.zeros(3)

    with pytest.raises(SimulationError, match="disturbance") as info:
        ctkit.simulate(
            lab, ComputedTorque(lab, 100.0, 20.0), SetPoint([0.1, 0.1]), 1.0, disturbance=load
        )
    assert info.value.result is not None
    assert info.value.result.t[-1] == pytest.approx(0.199, abs=1.5e-3)


def test_initial_state_must_be_a_finite_valid_configuration(lab: RobotModel) -> None:
    ct = ComputedTorque(lab, 100.0, 20.0)
    with pytest.raises(InvalidParameterError, match="q0"):
        ctkit.simulate(lab, ct, LAB_REFERENCE, 1.0, q0=[np.nan, 0.0])
    with pytest.raises(InvalidParameterError, match="v0"):
        ctkit.simulate(lab, ct, LAB_REFERENCE, 1.0, v0=[np.inf, 0.0])
    kinova = ctkit.load_robot("kinova")
    with pytest.raises(InvalidParameterError, match=r"cos θ, sin θ"):
        ctkit.simulate(
            kinova,
            ComputedTorque(kinova, 100.0, 20.0),
            Sinusoid(0.1, 1.0, dof=6),
            1.0,
            q0=np.zeros(9),
        )


def test_controller_model_must_match_the_plants_configuration_size() -> None:
    kinova, ur5 = ctkit.load_robot("kinova"), ctkit.load_robot("ur5")
    with pytest.raises(ShapeError, match="nq = 9"):
        ctkit.simulate(kinova, ComputedTorque(ur5, 100.0, 20.0), Sinusoid(0.1, 1.0, dof=6), 1.0)


def test_gravity_of_the_wrong_shape_is_refused() -> None:
    with pytest.raises(ShapeError, match="gravity"):
        ctkit.load_robot("planar2dof", gravity=(0.0, -9.81))


def test_a_run_that_failed_at_its_first_sample_still_saves(lab: RobotModel, tmp_path) -> None:
    class Fails(ZeroTorque):
        def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
            raise RuntimeError("no encoder")

    with pytest.raises(SimulationError) as info:
        ctkit.simulate(lab, Fails(2), SetPoint([0.0, 0.0]), 1.0)
    partial = info.value.result
    assert partial is not None
    assert len(partial.t) == 0
    loaded = ctkit.SimulationResult.load(partial.save(tmp_path / "empty.csv"))
    assert loaded.q.shape == (0, 2)
