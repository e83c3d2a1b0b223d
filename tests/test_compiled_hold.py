"""Slotine–Li's zero-order hold correction in the compiled kernel, against the Python loop.

``SlotineLiAdaptive(..., hold_correction=True)`` adapts on r − r_hold with

    r_hold,k+1 = r_hold,k + dt M̂⁻¹ [½ (τ_{k+1} − τ_k) − (K_v + k M̂) r_hold,k],

M̂ = M(q; π̂) from the regressor (:func:`ctkit.identification.mass_matrix_of`), r_hold = 0 where M̂
is not positive definite, τ_k the command issued (saturated, before a delay line). The kernel
sums the same M̂ over the body Jacobians (Σ J_iᵀ I_i(π̂) J_i, one pass where the regressor columns
take nv + 1), factors it with Eigen's LLT and solves the two triangles where numpy uses LAPACK's
Cholesky and two general (LU) solves, and its products are Eigen's against BLAS's: the paths
agree to round-off, the state within 1e-12 relative (tests/test_compiled_families.py's bound),
not bit for bit.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.controllers import Controller, SlotineLiAdaptive
from ctkit.controllers.adaptive import adaptive_law_reason
from ctkit.exceptions import SimulationDivergedError, SimulationError
from ctkit.identification import ParameterSet, mass_matrix_of
from ctkit.sim import compiled
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import SetPoint, Sinusoid

STATUS = compiled.kernel_status()
needs_kernel = pytest.mark.skipif(
    not STATUS.available and os.environ.get("CTKIT_REQUIRE_KERNEL") != "1",
    reason=f"the compiled kernel is not available: {STATUS.reason}",
)
RTOL = 1e-12


@pytest.fixture(scope="module")
def kinova() -> ctkit.RobotModel:
    """A 6-DOF arm with three continuous joints: nq = 9 != nv = 6."""
    return ctkit.load_robot("kinova")


def sine(plant: ctkit.RobotModel, amplitude: float = 0.3) -> Sinusoid:
    """A sinusoid about the home pose (in joint coordinates: q_d = neutral ⊕ θ_d)."""
    offset = plant.difference(plant.neutral(), plant.home())
    return Sinusoid(amplitude, np.pi, offset=offset, dof=plant.nv)


def held(plant: ctkit.RobotModel, **options: Any) -> SlotineLiAdaptive:
    """Slotine–Li with the hold correction, from half of every link, adapting fast."""
    options.setdefault("phi0", 0.5 * np.ones(plant.nv))
    options.setdefault("hold_correction", True)
    return SlotineLiAdaptive(
        plant, 5.0, options.pop("kv", 3.0), options.pop("gamma", 2.0), **options
    )


def both(
    plant: ctkit.RobotModel,
    make: Callable[[], Controller],
    reference: Any,
    duration: float,
    **o: Any,
) -> tuple[Any, Any, list[Controller]]:
    """The run (or its SimulationError) on the Python path and on the compiled one, and the two
    controllers as each path left them."""
    out: list[Any] = []
    controllers: list[Controller] = []
    for mode in ("python", "compiled"):
        controller = make()
        controllers.append(controller)
        with compiled.engine(mode):  # type: ignore[arg-type]
            try:
                out.append(ctkit.simulate(plant, controller, reference, duration, **o))
            except SimulationError as exc:
                out.append(exc)
    return out[0], out[1], controllers


def assert_same(a: ctkit.SimulationResult, b: ctkit.SimulationResult) -> None:
    """The same samples, status and message; the state within RTOL relative, φ̂ and r close."""
    assert (a.status, a.message, len(a.t)) == (b.status, b.message, len(b.t))
    assert (a.engine, b.engine) == ("python", "compiled")
    for name in ("q", "v"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.abs(x - y).max(initial=0.0) <= RTOL * max(1.0, np.abs(x).max(initial=0.0)), name
    for name in ("tau", "tau_cmd", "error"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.allclose(x, y, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(x).max())), name
    assert a.signals.keys() == b.signals.keys() >= {"phi_hat", "r"}
    for name in a.signals:
        assert np.allclose(a.signals[name], b.signals[name], rtol=1e-9, atol=1e-12), name


def assert_left_alike(python: Controller, kernel: Controller) -> None:
    """φ̂, r, r_hold, r − r_hold and the held τ as the Python loop leaves them (to round-off)."""
    assert isinstance(python, SlotineLiAdaptive)
    assert isinstance(kernel, SlotineLiAdaptive)
    for name in ("phi_hat", "_r", "_r_hold", "_r_adapt", "_tau_held"):
        x, y = getattr(python, name), getattr(kernel, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert np.allclose(x, y, rtol=1e-9, atol=1e-12), name
    assert python._dt == kernel._dt


def uncorrected(plant: ctkit.RobotModel, **o: Any) -> Any:
    """The same run without the correction, on the kernel (it must differ: the test can fail)."""
    with compiled.engine("compiled"):
        return ctkit.simulate(plant, held(plant, hold_correction=False), sine(plant), 0.3, **o)


# ---------------------------------------------------------------------- kernel = Python


@needs_kernel
@pytest.mark.parametrize("robot", ["lab", "panda"])
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_the_hold_correction_matches_the_python_loop(
    request: pytest.FixtureRequest, robot: str, integrator: str
) -> None:
    plant: ctkit.RobotModel = request.getfixturevalue(robot)
    a, b, left = both(plant, lambda: held(plant), sine(plant), 0.3, integrator=integrator)
    assert_same(a, b)
    assert_left_alike(*left)
    plain = uncorrected(plant, integrator=integrator)
    # the correction acts: φ̂ adapts on another r (the tracking itself is the same law's)
    assert not np.allclose(plain.signals["phi_hat"], b.signals["phi_hat"], rtol=1e-6, atol=0.0)


@needs_kernel
def test_a_payload_on_the_panda_with_the_inertia_rate_and_saturation(
    panda: ctkit.RobotModel,
) -> None:
    """π_known (the arm), k M̂ r through M(q; π̂), and a limit that clips now and then: the
    correction is fed the issued (saturated) torque on both paths. (Under a limit that clips at
    every sample Δτ carries the clipped excess, the estimate runs away and M̂⁻¹ grows
    ill-conditioned: the two solvers' round-off then grows past 1e-12, to 1e-9 in 0.3 s.)"""

    def make() -> Controller:
        return SlotineLiAdaptive(
            panda, 5.0, 0.0, 0.2, "payload", inertia_rate=10.0, hold_correction=True
        )

    plant = panda.with_payload(1.0)
    a, b, left = both(plant, make, sine(panda), 0.3, torque_limit=30.0)
    assert_same(a, b)
    assert_left_alike(*left)
    assert not np.array_equal(b.tau, b.tau_cmd)  # (the limit clipped)
    assert np.abs(b.signals["phi_hat"][-1]).max() > 0.0  # (it adapted)


@needs_kernel
def test_the_correction_under_a_command_delay_holds_the_issued_torque(
    lab: ctkit.RobotModel,
) -> None:
    """A delay line: the law advances on u_k (the issued command), the plant gets u_{k-d}."""
    a, b, left = both(lab, lambda: held(lab), sine(lab), 0.3, delay=2, torque_limit=30.0)
    assert_same(a, b)
    assert_left_alike(*left)


@needs_kernel
def test_the_projection_of_the_masses_and_a_non_definite_estimate(lab: ctkit.RobotModel) -> None:
    """Ten parameters per link from negative masses: M̂ is not positive definite at first, so
    r_hold restarts at 0 (on both paths), then the projection clips the masses."""
    p = ParameterSet.inertial(lab)
    phi0 = p.nominal.copy()
    phi0[list(p.mass_indices)] = -0.5
    inertia = mass_matrix_of(lab, lab.home(), p.known + p.basis @ phi0)
    assert np.linalg.eigvalsh(inertia).min() < 0.0  # (the branch where r_hold = 0 is taken)
    for project in (False, True):

        def make(project: bool = project) -> Controller:
            return SlotineLiAdaptive(
                lab,
                5.0,
                3.0,
                5.0,
                "inertial",
                phi0,
                nonnegative_masses=project,
                hold_correction=True,
            )

        a, b, left = both(lab, make, sine(lab), 0.3)
        assert_same(a, b)
        assert_left_alike(*left)


@needs_kernel
def test_continuous_joints_and_divergence(lab: ctkit.RobotModel, kinova: ctkit.RobotModel) -> None:
    def make() -> Controller:  # (a light wrist: K_v small, the stiffness through k M̂)
        return held(kinova, kv=0.01, gamma=0.5, phi0=np.full(6, 0.9), inertia_rate=20.0)

    a, b, left = both(kinova, make, sine(kinova, 0.2), 0.15)
    assert_same(a, b)
    assert_left_alike(*left)
    a, b, left = both(
        lab,
        lambda: SlotineLiAdaptive(lab, 50.0, 200.0, 0.0, phi0=[10.0, 10.0], hold_correction=True),
        SetPoint([0.5, 0.5]),
        3.0,
        dt=0.05,
        q0=[0.6, 0.4],
        max_state=1e3,
    )
    assert isinstance(a, SimulationDivergedError)
    assert isinstance(b, SimulationDivergedError)
    assert (str(a), a.time) == (str(b), b.time)
    assert_same(a.result, b.result)
    assert_left_alike(*left)


@needs_kernel
@pytest.mark.parametrize("threads", [1, 2])
def test_serial_batch_and_kernel_agree(panda: ctkit.RobotModel, threads: int) -> None:
    """Python serial runs = a kernel batch of three payloads and gains = kernel serial runs."""
    plants = [panda, panda.with_payload(0.5), panda.with_payload(1.0)]
    gammas = (0.5, 1.0, 2.0)
    serial: list[ctkit.SimulationResult] = []
    for plant, gamma in zip(plants, gammas, strict=True):
        with compiled.engine("python"):
            serial.append(ctkit.simulate(plant, held(panda, gamma=gamma), sine(panda), 0.15))
    with compiled.engine("compiled"):
        controllers: list[Controller] = [held(panda, gamma=g) for g in gammas]
        batch = ctkit.simulate_batch(plants, controllers, sine(panda), 0.15, threads=threads)
        alone = ctkit.simulate(plants[2], held(panda, gamma=gammas[2]), sine(panda), 0.15)
    for x, y in zip(serial, batch, strict=True):
        assert_same(x, y)
    for name in ("q", "v", "tau"):  # (the kernel alone and in a batch: the same arithmetic)
        assert np.array_equal(getattr(alone, name), getattr(batch[2], name)), name
    assert np.array_equal(alone.signals["phi_hat"], batch[2].signals["phi_hat"])


# ---------------------------------------------------------------------- the recursion itself


@needs_kernel
def test_the_first_hold_step_is_half_the_change_through_the_estimated_inertia(
    lab: ctkit.RobotModel,
) -> None:
    """After two samples r_hold = dt M̂(q₁; π̂₁)⁻¹ ½ (τ₁ − τ₀) (r_hold,0 = 0): the kernel's state
    against the closed form (π̂₁ the logged estimate, τ₀ the issued command)."""
    controller = held(lab)
    dt = 1e-3
    with compiled.engine("compiled"):
        result = ctkit.simulate(lab, controller, sine(lab), dt, dt=dt)  # (samples 0 and 1)
    assert len(result.t) == 2
    p = controller.parameters
    pi_hat = p.known + p.basis @ result.signals["phi_hat"][1]
    inertia = mass_matrix_of(lab, result.q[1], pi_hat)
    expected = dt * np.linalg.solve(inertia, 0.5 * (result.tau_cmd[1] - result.tau[0]))
    assert np.allclose(controller._r_hold, expected, rtol=1e-12, atol=0.0)
    assert np.abs(expected).min() > 0.0  # (the torque changed: a nonzero r_hold)
    assert np.array_equal(controller._tau_held, result.tau[0])
    assert np.allclose(controller._r_adapt, result.signals["r"][1] - expected, rtol=1e-12)


# ---------------------------------------------------------------------- the gate and the extension


def test_the_hold_correction_is_no_longer_refused(lab: ctkit.RobotModel) -> None:
    assert adaptive_law_reason(held(lab)) is None
    spec = build_spec(lab, held(lab), sine(lab), 0.05, RunOptions())
    assert compiled.unsupported_reason(spec) is None
    fields = compiled.scenario_fields(spec, held(lab).law())
    assert fields["hold_correction"] is True
    assert (
        compiled.scenario_fields(spec, held(lab, hold_correction=False).law())["hold_correction"]
        is False
    )
    replaced = held(lab)  # (the correction is the class's: a replaced one is the user's)
    replaced._hold_response = lambda q, change: change  # type: ignore[method-assign]
    assert "was replaced" in str(adaptive_law_reason(replaced))


@needs_kernel
def test_auto_takes_the_kernel(lab: ctkit.RobotModel) -> None:
    with compiled.engine("auto"):
        assert ctkit.simulate(lab, held(lab), sine(lab), 0.05).engine == "compiled"


@needs_kernel
def test_the_extension_refuses_a_hold_correction_without_its_law(lab: ctkit.RobotModel) -> None:
    core = pytest.importorskip("ctkit_kernel._core")
    assert core.INTERFACE == 6
    s = core.Scenario()
    s.nq, s.nv, s.steps = 2, 2, 10
    s.set_models(lab.model, lab.model)
    s.set_reference(np.zeros((10, 2)), np.zeros((10, 2)), np.zeros((10, 2)))
    s.set_logs(*[np.zeros((10, 2)) for _ in range(7)])
    s.q0, s.v0 = np.zeros(2), np.zeros(2)
    s.set_gains(np.ones(2), np.ones(2), np.zeros(2), [False, False])
    s.tracking, s.inertia_diag = np.zeros(2), np.ones(2)
    s.hold_correction = True  # (on the CT law)
    with pytest.raises(ValueError, match="hold_correction is Slotine-Li's"):
        core.run([s], 10, 1)
    assert s.hold_state is None  # (not started)
    s.law, s.parameters, s.basis, s.phi0 = 2, 2, np.zeros((20, 2)), np.ones(2)
    s.set_adaptive(np.ones(2), np.ones(2), np.ones(2))
    core.run([s], 10, 1)
    assert s.count == 10
    r_hold, tau_held = s.hold_state
    assert np.array_equal(r_hold, np.zeros(2))  # (M̂ = 0 from π = 0: not definite, r_hold = 0)
    assert tau_held is not None
    assert tau_held.shape == (2,)
    assert np.array_equal(s.adaptive_state, np.ones(2))  # (at rest on the reference: r = 0)
    assert core.Scenario().hold_state is None
