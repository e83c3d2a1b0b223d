"""Direct force control against the closed forms of its equilibrium and of its sampled transient."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

import ctkit
from ctkit.actuators import SeriesElasticActuator
from ctkit.controllers import DirectForceControl, JointTorqueLoop
from ctkit.controllers.direct_force import force_projector
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.gains import torque_loop_gains
from ctkit.taskspace import ContactPlane
from ctkit.trajectory import SetPoint

GRAVITY = 9.81  # [m/s²], the models' |g⃗|
K_PLANE = 2e4  # [N/m]
F_D = 10.0  # [N]

_INERTIA = '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
_LIMIT = '<limit lower="-1" upper="1" effort="100" velocity="10"/>'
SLIDER = f"""<robot name="slider">
<link name="base"><inertial><mass value="1"/>{_INERTIA}</inertial></link>
<link name="carriage"><inertial><mass value="1"/>{_INERTIA}</inertial></link>
<link name="pad"><inertial><mass value="{{mass}}"/>{_INERTIA}</inertial></link>
<joint name="slide" type="prismatic"><parent link="base"/><child link="carriage"/>
<axis xyz="1 0 0"/>{_LIMIT}</joint>
<joint name="lift" type="prismatic"><parent link="carriage"/><child link="pad"/>
<axis xyz="0 0 1"/>{_LIMIT}</joint></robot>"""
PAD_MASS = 2.0  # [kg]: the lift joint's inertia (M = diag(3, 2): the two axes decouple)


@pytest.fixture(scope="module")
def slider(tmp_path_factory: pytest.TempPathFactory) -> ctkit.RobotModel:
    """An x-z Cartesian slider: a pad of 2 kg on a vertical joint on a horizontal one."""
    path = Path(tmp_path_factory.mktemp("slider")) / "slider.urdf"
    path.write_text(SLIDER.format(mass=PAD_MASS))
    return ctkit.load_robot(str(path))


def press(panda, plant, **gains):
    """The Panda's hand at home pressing down on the table through its own TCP for 1.5 s."""
    home = panda.home()
    z = panda.frame_pose(home).translation[2]
    table = ContactPlane([0.0, 0.0, z], [0.0, 0.0, 1.0], K_PLANE, 50.0)
    controller = DirectForceControl(panda, [0.0, 0.0, -F_D], **gains)
    return ctkit.simulate(
        plant, controller, SetPoint(home), 1.5, q0=home, contact=table, friction=None
    )


def test_exact_model_settles_on_the_desired_force_and_the_planes_static_penetration(panda):
    """At rest J_pᵀ (F_c − F) = g − ĝ = 0, so F = F_d whatever K_F, and δ = f_d / k."""
    result = press(panda, panda, force_kp=1.0, damping=5.0)
    force = result.signals["contact_force"][-1]
    np.testing.assert_allclose(force, [0.0, 0.0, F_D], atol=1e-4)
    assert result.signals["penetration"][-1] == pytest.approx(F_D / K_PLANE, rel=1e-4)
    np.testing.assert_allclose(result.signals["applied_force"], -result.signals["contact_force"])
    late = result.t >= 1.0
    assert np.abs(result.signals["force_error"][late]).max() < 2e-3


@pytest.mark.parametrize(("force_kp", "force_ki"), [(1.0, 20.0), (3.0, 40.0)])
def test_payload_error_leaves_delta_over_one_plus_k_f_and_the_integral_removes_it(
    panda, force_kp, force_ki
):
    """A payload m at the sensed point: Δg = J_pᵀ Δ, Δ = −m g⃗; P settles at f_d + m|g⃗|/(1 + K_F)."""
    mass = 0.5
    plant = panda.with_payload(mass)  # at the TCP, the sensed point
    proportional = press(panda, plant, force_kp=force_kp, damping=10.0)
    offset = mass * GRAVITY / (1.0 + force_kp)
    f = proportional.signals["contact_force"][-1, 2]
    assert f - F_D == pytest.approx(offset, rel=1e-4)
    assert proportional.signals["force_error"][-1, 2] == pytest.approx(offset, rel=1e-4)
    integral = press(panda, plant, force_kp=force_kp, force_ki=force_ki, damping=10.0)
    f = integral.signals["contact_force"][:, 2]
    assert abs(f[-1] - F_D) < 2e-3 * offset  # the integral took the offset out
    # and holds it: K_I ξ = Δ = m |g⃗| e_z (at rest F_c − F = Δ, and F = F_d)
    assert force_ki * integral.signals["force_integral"][-1, 2] == pytest.approx(
        mass * GRAVITY, rel=5e-3
    )


def sampled_force(
    k: float,
    d: float,
    kv: float,
    kf: float,
    ki: float,
    steps: int,
    dt: float,
    mass: float = PAD_MASS,
):
    """The slider's normal force at the samples, from the exact discretisation of the loop.

    Penetration δ, ṡ = A s + B u over each period, s = (δ, δ̇), A = [[0, 1], [−k/m, −d/m]],
    B = (0, 1/m), u_k = f_d + K_F e_k + K_I ξ_k − K_v δ̇_k held, f_k = k δ_k + d δ̇_k,
    e_k = f_d − f_k, ξ_{k+1} = ξ_k + dt e_k while f_k ≠ 0.
    """
    a = np.array([[0.0, 1.0], [-k / mass, -d / mass]])
    b = np.array([0.0, 1.0 / mass])
    block = np.zeros((3, 3))
    block[:2, :2], block[:2, 2] = a * dt, b * dt
    exact = expm(block)
    phi, gamma = exact[:2, :2], exact[:2, 2]
    s, xi, out = np.zeros(2), 0.0, np.empty(steps)
    for j in range(steps):
        f = k * s[0] + d * s[1]
        out[j] = f
        e = F_D - f
        u = F_D + kf * e + ki * xi - kv * s[1]
        if f != 0.0:
            xi += dt * e
        s = phi @ s + gamma * u
    return out


@pytest.mark.parametrize("ki", [0.0, 20.0])
def test_the_force_transient_is_the_sampled_linear_loops_closed_form(slider, ki):
    k, d, kv, kf = 2e3, 5.0, 20.0, 1.0
    plane = ContactPlane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], k, d)  # touching at rest at q = 0
    controller = DirectForceControl(slider, [0, 0, -F_D], force_kp=kf, force_ki=ki, damping=kv)
    result = ctkit.simulate(
        slider, controller, SetPoint([0.0, 0.0]), 1.0, contact=plane, friction=None, plant_dt=2.5e-4
    )
    assert result.signals["penetration"][1:].min() > 0.0  # (the contact never opened)
    expected = sampled_force(k, d, kv, kf, ki, result.t.size, 1e-3)
    measured = result.signals["contact_force"][:, 2]
    assert np.ptp(measured) > 5.0  # a real transient (overshoot of the step to f_d)
    np.testing.assert_allclose(measured, expected, atol=1e-4)
    np.testing.assert_allclose(result.q[:, 0], 0.0, atol=1e-12)  # the free axis never moved


def test_the_continuous_characteristic_polynomial_gives_the_sampled_poles():
    """m δ⃛ + (K_v + (1+K_F) d) δ̈ + ((1+K_F) k + K_I d) δ̇ + K_I k δ = K_I f_d: poles e^{s dt}."""
    k, d, kv, kf, ki, dt = 2e3, 5.0, 20.0, 1.0, 20.0, 1e-4
    continuous = np.roots([PAD_MASS, kv + (1 + kf) * d, (1 + kf) * k + ki * d, ki * k])
    a = np.array([[0.0, 1.0], [-k / PAD_MASS, -d / PAD_MASS]])
    b = np.array([0.0, 1.0 / PAD_MASS])
    block = np.zeros((3, 3))
    block[:2, :2], block[:2, 2] = a * dt, b * dt
    exact = expm(block)
    phi, gamma = exact[:2, :2], exact[:2, 2]
    # state (δ, δ̇, ξ); the plant's own −f is in A: u = F_c − K_v δ̇ with F_c = f_d + K_F e + K_I ξ
    feedback = np.array([-kf * k, -kf * d - kv, ki])
    loop = np.zeros((3, 3))
    loop[:2, :2] = phi + np.outer(gamma, feedback[:2])
    loop[:2, 2] = gamma * feedback[2]
    loop[2] = [-dt * k, -dt * d, 1.0]
    sampled = np.log(np.linalg.eigvals(loop).astype(complex)) / dt
    key = lambda z: (round(z.real, 3), z.imag)  # noqa: E731
    np.testing.assert_allclose(sorted(sampled, key=key), sorted(continuous, key=key), rtol=2e-2)


def test_a_run_without_a_force_sensor_is_refused(panda):
    controller = DirectForceControl(panda, [0.0, 0.0, -F_D])
    with pytest.raises(InvalidParameterError, match="no contact") as raised:
        ctkit.simulate(panda, controller, SetPoint(panda.home()), 0.1)
    assert "ContactPlane" in str(raised.value)
    with pytest.raises(InvalidParameterError, match="use_force_sensor"):  # a hand-written loop
        controller.compute(0.0, panda.home(), np.zeros(7), SetPoint(panda.home()).sample(0.0))


def test_a_joint_damping_the_period_cannot_carry_is_refused(panda):
    """Held −K_v q̇_k: q̇ ← (I − dt M⁻¹ K_v) q̇ per period, unstable once dt λ_max(M⁻¹ K_v) >= 2."""
    home = panda.home()
    rate = np.linalg.eigvals(np.linalg.solve(panda.mass_matrix(home), 10.0 * np.eye(7))).real.max()
    assert 1e-3 * rate < 2.0 < 2e-3 * rate  # (the Panda's light wrist: 1.5 and 3.1)
    table = ContactPlane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], K_PLANE)
    controller = DirectForceControl(panda, [0.0, 0.0, -F_D], damping=10.0)
    with pytest.raises(InvalidParameterError, match=r"dt λ_max\(M⁻¹ K_v\) = 3.07"):
        ctkit.simulate(panda, controller, SetPoint(home), 0.01, dt=2e-3, contact=table)
    ctkit.simulate(panda, controller, SetPoint(home), 0.01, dt=1e-3, contact=table)  # runs


def test_batch_is_serial(slider):
    plane = ContactPlane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 2e3, 5.0)
    forces = (5.0, 12.0)
    controllers = [
        DirectForceControl(slider, [0, 0, -f], force_ki=20.0, damping=20.0) for f in forces
    ]
    batch = ctkit.simulate_batch(
        slider, controllers, SetPoint([0.0, 0.0]), 0.5, contact=plane, friction=None, threads=1
    )
    for f, batched in zip(forces, batch, strict=True):
        alone = DirectForceControl(slider, [0, 0, -f], force_ki=20.0, damping=20.0)
        serial = ctkit.simulate(
            slider, alone, SetPoint([0.0, 0.0]), 0.5, contact=plane, friction=None
        )
        np.testing.assert_allclose(batched.q, serial.q, rtol=0, atol=1e-12)
        for name in DirectForceControl.signal_names:
            np.testing.assert_allclose(batched.signals[name], serial.signals[name], atol=1e-9)
    assert batch[0].signals["contact_force"][-1, 2] != batch[1].signals["contact_force"][-1, 2]


def test_a_force_along_one_direction_with_a_hold_of_the_others(slider):
    """A tangential load D on the free axis: the hold settles at K_h (x_h − x) = D, f = f_d."""
    plane = ContactPlane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 2e3, 5.0)
    k_h, load = 1e3, 2.0
    controller = DirectForceControl(
        slider,
        [0, 0, -F_D],
        force_ki=40.0,
        damping=80.0,  # poles −25 and −10 ± 38.7j (see the module's third-order polynomial)
        directions=[0.0, 0.0, 2.0],
        hold_stiffness=k_h,
        hold_damping=50.0,
    )
    np.testing.assert_allclose(controller.projector, np.diag([0.0, 0.0, 1.0]))
    result = ctkit.simulate(
        slider,
        controller,
        SetPoint([0.0, 0.0]),
        1.5,
        contact=plane,
        friction=None,
        disturbance=[load, 0.0],  # M q̈ + N = τ − τ_D: pushes the carriage towards −x
    )
    assert result.q[-1, 0] == pytest.approx(-load / k_h, rel=1e-3)
    assert result.signals["contact_force"][-1, 2] == pytest.approx(F_D, rel=1e-3)
    np.testing.assert_allclose(result.signals["force_error"][:, :2], 0.0)  # along n only


def test_anti_windup_no_integral_in_free_space_and_none_while_saturated(slider):
    plane = ContactPlane([0.0, 0.0, -0.01], [0.0, 0.0, 1.0], 2e3, 5.0)  # 1 cm below the pad
    controller = DirectForceControl(
        slider, [0, 0, -F_D], force_ki=40.0, damping=80.0, force_limit=15.0
    )
    result = ctkit.simulate(
        slider,
        controller,
        SetPoint([0.0, 0.0]),
        1.0,
        contact=plane,
        friction=None,
        torque_limit=[100.0, 15.0],
    )
    touching = result.signals["contact_force"][:, 2] > 0.0
    first = int(np.argmax(touching))
    assert 0 < first < result.t.size - 100
    np.testing.assert_allclose(result.signals["force_integral"][: first + 1], 0.0)  # approach
    command = np.linalg.norm(result.signals["force_command"], axis=1)
    assert command.max() == pytest.approx(15.0)  # cut at F_max ...
    cut = command >= 15.0 - 1e-9
    saturated = np.any(result.tau != result.tau_cmd, axis=1)
    assert (cut & touching).any()  # (both in contact too)
    assert (saturated & touching).any()
    xi = result.signals["force_integral"][:, 2]
    frozen = (cut | saturated)[:-1]
    np.testing.assert_allclose(np.diff(xi)[frozen], 0.0)  # ... and ξ frozen while cut or clipped
    assert abs(result.signals["contact_force"][-1, 2] - F_D) < 0.05  # it still settles


def test_projector_and_argument_checks(panda):
    np.testing.assert_allclose(force_projector(None), np.eye(3))
    rows = [[1.0, 1.0, 0.0], [0.0, 0.0, 3.0]]
    p = force_projector(rows)
    np.testing.assert_allclose(p @ p, p, atol=1e-12)
    expected = [[0.5, 0.5, 0.0], [0.5, 0.5, 0.0], [0.0, 0.0, 1.0]]  # span{(1, 1, 0)/√2, e_z}
    np.testing.assert_allclose(p, expected, atol=1e-12)
    with pytest.raises(InvalidParameterError, match="directions"):
        force_projector([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    with pytest.raises(InvalidParameterError, match="directions"):
        force_projector([0.0, 0.0, 0.0])
    with pytest.raises(ShapeError, match="directions"):
        force_projector(np.ones((2, 2)))
    with pytest.raises(ShapeError, match="force"):
        DirectForceControl(panda, [0.0, -F_D])
    with pytest.raises(InvalidParameterError, match="outside the force directions"):
        DirectForceControl(panda, [1.0, 0.0, -F_D], directions=[0.0, 0.0, 1.0])
    with pytest.raises(InvalidParameterError, match="force_kp"):
        DirectForceControl(panda, [0.0, 0.0, -F_D], force_kp=-1.0)
    with pytest.raises(InvalidParameterError, match="damping"):
        DirectForceControl(panda, [0.0, 0.0, -F_D], damping=0.0)
    with pytest.raises(ShapeError, match="damping"):
        DirectForceControl(panda, [0.0, 0.0, -F_D], damping=np.ones(3))
    with pytest.raises(InvalidParameterError, match="force_limit"):
        DirectForceControl(panda, [0.0, 0.0, -F_D], force_limit=0.0)
    with pytest.raises(ctkit.exceptions.FrameNotFoundError):
        DirectForceControl(panda, [0.0, 0.0, -F_D], frame="no_such_frame")


def test_on_a_series_elastic_arm_inside_the_joint_torque_loop(slider):
    """SEA on the lift joint (K = 20 kN/m, B = 0.5 kg): τ_s = τ_d at rest, so F = F_d again.

    With the torque loop (K_τ = 4, ζ_τ = 0.7: ω_τ = √(5 K / B) = 447 rad/s, ten times the force
    loop's) the transient is that of the rigid slider with the shaped motor mass B_θ = B / 5
    added; without it (τ_m = τ_d) the same force loop on the spring is unstable.
    """
    k, d, kv, kf, ki = 2e3, 5.0, 80.0, 1.0, 40.0
    spring, motor = 2e4, 0.5
    sea = SeriesElasticActuator([np.inf, spring], 0.0, [motor, motor], 0.0)
    gains = torque_loop_gains(
        [np.inf, spring], [motor, motor], [1.0, np.sqrt(5 * spring / motor)], [1.0, 0.7]
    )
    np.testing.assert_allclose(gains.gain, [0.0, 4.0])
    plane = ContactPlane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], k, d)
    runs = {}
    for label, gain, derivative in (("loop", gains.gain, gains.derivative), ("bare", 0.0, 0.0)):
        inner = DirectForceControl(slider, [0, 0, -F_D], force_kp=kf, force_ki=ki, damping=kv)
        loop = JointTorqueLoop(inner, sea, gain, derivative)
        runs[label] = ctkit.simulate(
            slider, loop, SetPoint([0.0, 0.0]), 1.0, contact=plane, friction=None, actuator=sea
        )
    result = runs["loop"]
    force = result.signals["contact_force"][:, 2]
    assert force[-1] == pytest.approx(F_D, abs=1e-3)
    np.testing.assert_allclose(  # the spring carries the desired torque at rest
        result.signals["joint_torque"][-1], result.signals["desired_torque"][-1], atol=1e-3
    )
    rigid = sampled_force(k, d, kv, kf, ki, result.t.size, 1e-3, mass=PAD_MASS + motor / 5.0)
    assert np.abs(force - rigid).max() < 0.1 * np.ptp(rigid)  # (0.54 N of a 13.5 N peak)
    bare = runs["bare"].signals["contact_force"][:, 2]
    assert np.abs(bare[-200:] - F_D).max() > 100.0  # without the loop: growing oscillation
