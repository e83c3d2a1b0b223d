"""The three kinds of force control of the notes on the 2-DOF lab arm, against their closed forms.

The lab arm's tip starts at rest 1 cm above a frictionless compliant floor (k = 5 kN/m, normal
+z) and presses on it: direct force control (exact model, a known payload mismatch, the SEA arm
with the joint torque loop), Cartesian impedance (planar task) and hybrid force/motion (planar
task: force along z, motion along x).
"""

from __future__ import annotations

import numpy as np
import pytest

import ctkit
from ctkit.actuators import SeriesElasticActuator
from ctkit.controllers import (
    CartesianImpedance,
    Controller,
    DirectForceControl,
    HybridForceMotion,
    JointTorqueLoop,
)
from ctkit.exceptions import InvalidParameterError
from ctkit.gains import torque_loop_gains
from ctkit.taskspace import ContactPlane
from ctkit.trajectory import CartesianLine, SetPoint

Q0 = np.array([-0.8, 1.4])
FLOOR_K = 5e3  # [N/m]
TARGET = 10.0  # [N]
GRAVITY = 9.81  # [m/s²], the bundled model's


@pytest.fixture(scope="module")
def floor(lab: ctkit.RobotModel) -> ContactPlane:
    """The floor 1 cm below the tip at Q0."""
    z = lab.frame_pose(Q0).translation[2] - 0.01
    return ContactPlane([0.0, 0.0, z], [0.0, 0.0, 1.0], FLOOR_K, 50.0)


def direct_law(arm: ctkit.RobotModel, kp: float = 1.0, ki: float = 0.0) -> DirectForceControl:
    """Direct force control along the floor normal, the floor direction held."""
    return DirectForceControl(
        arm,
        [0.0, 0.0, -TARGET],
        force_kp=kp,
        force_ki=ki,
        damping=5.0,
        directions=(0.0, 0.0, 1.0),
        hold_stiffness=200.0,
        hold_damping=20.0,
        force_limit=30.0,
    )


def press(
    plant: ctkit.RobotModel,
    controller: Controller,
    floor: ContactPlane,
    duration: float = 1.0,
    actuator: SeriesElasticActuator | None = None,
) -> ctkit.SimulationResult:
    """Run the direct force law from Q0 on the floor."""
    result = ctkit.simulate(
        plant,
        controller,
        SetPoint(Q0),
        duration,
        q0=Q0,
        contact=floor,
        friction=None,
        actuator=actuator,
    )
    assert result.status == "completed"
    return result


def normal_force(result: ctkit.SimulationResult) -> np.ndarray:
    """The force the floor exerts on the tip along +z [N], per sample."""
    return np.asarray(result.signals["contact_force"][:, 2])


def test_direct_force_with_the_exact_model_settles_on_the_desired_force(lab, floor):
    """At rest J_pᵀ (F_c − F) = g − ĝ = 0: F = F_d exactly, the proportional loop alone."""
    force = normal_force(press(lab, direct_law(lab), floor))
    assert force[-1] == pytest.approx(TARGET, abs=1e-3)
    assert force.max() > TARGET  # it did strike the floor (the settling is not trivial)


@pytest.mark.parametrize("kp", [1.0, 3.0])
def test_direct_force_payload_mismatch_presses_harder_by_delta_over_one_plus_kf(lab, floor, kp):
    """An unmodelled 0.5 kg at the tip: the P loop settles at F = F_d + m g / (1 + K_F)."""
    mass = 0.5
    force = normal_force(press(lab.with_payload(mass), direct_law(lab, kp=kp), floor))
    assert force[-1] == pytest.approx(TARGET + mass * GRAVITY / (1.0 + kp), abs=2e-3)


def test_direct_force_integral_removes_the_payload_offset(lab, floor):
    """K_I > 0: the integral takes Δ = m g, F → F_d."""
    force = normal_force(press(lab.with_payload(0.5), direct_law(lab, ki=20.0), floor, 1.5))
    assert force[-1] == pytest.approx(TARGET, abs=1e-2)


def test_impedance_force_is_the_target_stiffness_in_series_with_the_floor(lab, floor):
    """At rest F = K_d (x_d − x) along z, with F = k δ: F = K_d k δ_d / (K_d + k)."""
    stiffness, depth = 500.0, 0.03
    tip = lab.frame_pose(Q0).translation
    set_point = np.array([tip[0], 0.0, floor.point[2] - depth])
    controller = CartesianImpedance(lab, stiffness, 60.0, task="planar")
    result = ctkit.simulate(
        lab,
        controller,
        CartesianLine(tip, set_point, 0.3),
        1.0,
        q0=Q0,
        contact=floor,
        friction=None,
    )
    force = normal_force(result)[-1]
    assert force == pytest.approx(stiffness * FLOOR_K * depth / (stiffness + FLOOR_K), rel=1e-3)
    x = result.signals["x"][-1]  # planar task: (x, z)
    # the tip exerts −f e_z on the floor: K_d (x_d − x) along z
    assert -force == pytest.approx(stiffness * (set_point[2] - x[1]), rel=1e-3)
    assert x[0] == pytest.approx(tip[0], abs=1e-5)  # no force along the frictionless floor


def test_hybrid_regulates_the_normal_force_while_the_tip_moves_along_the_floor(lab, floor):
    """Planar task: the PI loop holds f = f_d along z while x tracks a 5 cm stroke."""
    tip = lab.frame_pose(Q0).translation
    z = floor.point[2]
    stroke = CartesianLine([tip[0], 0.0, z], [tip[0] - 0.05, 0.0, z], 0.7, start_time=0.3)
    controller = HybridForceMotion(lab, 400.0, 40.0, TARGET, (0.0, 0.0, 1.0), task="planar")
    result = ctkit.simulate(lab, controller, stroke, 1.2, q0=Q0, contact=floor, friction=None)
    force = normal_force(result)
    assert force[-1] == pytest.approx(TARGET, abs=5e-3)
    assert result.signals["normal_force"][-1] == pytest.approx(force[-1], abs=1e-9)
    x = result.signals["x"][-1]
    assert x[0] == pytest.approx(tip[0] - 0.05, abs=1e-4)  # the stroke was done
    assert x[1] == pytest.approx(z - TARGET / FLOOR_K, abs=1e-5)  # penetration f_d / k


def test_sea_torque_loop_run_converges_to_the_rigid_run_as_the_springs_stiffen(lab, floor):
    """SEA + torque loop with K_τ fixed: as K → ∞ it tends to the rigid arm with B/(1 + K_τ).

    The loop τ_m = τ_d + K_τ (τ_d − τ_s) − D_τ K (θ̇ − q̇) gives (1 + K_τ) τ_s = (1 + K_τ) τ_d −
    B θ̈ − D_τ K (θ̇ − q̇); with ω_τ = √((1 + K_τ) K / B) the last term vanishes as K → ∞, leaving
    the rigid joint with the shaped motor inertia B/(1 + K_τ) on M's diagonal.
    """
    motor, shaping = 0.25, 4.0
    rigid_motor = SeriesElasticActuator(np.inf, 0.0, motor / (1.0 + shaping), 0.0, dof=2)
    rigid = press(lab, direct_law(lab), floor, actuator=rigid_motor)
    deviations = []
    for stiffness in (1e3, 4e3):
        sea = SeriesElasticActuator(stiffness, 0.0, motor, 0.0, dof=2)
        omega = np.sqrt((1.0 + shaping) * stiffness / motor)
        gains = torque_loop_gains(np.full(2, stiffness), np.full(2, motor), np.full(2, omega), 0.7)
        np.testing.assert_allclose(gains.gain, shaping)
        loop = JointTorqueLoop(direct_law(lab), sea, gains.gain, gains.derivative)
        np.testing.assert_allclose(loop.rigid_equivalent()[0], rigid_motor.motor_inertia)
        result = press(lab, loop, floor, actuator=sea)
        assert normal_force(result)[-1] == pytest.approx(TARGET, abs=1e-3)
        deviations.append(float(np.abs(result.q - rigid.q).max()))
    assert normal_force(rigid)[-1] == pytest.approx(TARGET, abs=1e-3)
    # measured 4.2e-3 and 1.2e-3 rad: ×3.4 smaller for ×4 stiffer springs
    assert deviations[1] < deviations[0] / 2.5


def test_direct_force_refuses_a_force_out_of_the_planar_arms_plane(lab, floor):
    """F_d along y (normal to the arm's x-z plane): J_pᵀ F_d = 0, no torque exerts it."""
    law = DirectForceControl(lab, [0.0, 3.0, -TARGET], damping=5.0)
    with pytest.raises(InvalidParameterError, match="cannot exert at q0"):
        press(lab, law, floor, 0.01)
    # in the plane, the default P = I runs: the y loop sees e_y = 0 throughout
    force = normal_force(press(lab, DirectForceControl(lab, [0.0, 0.0, -TARGET]), floor))
    assert force[-1] == pytest.approx(TARGET, abs=1e-3)


def test_a_wrapped_task_controller_takes_the_cartesian_reference_as_it_would_itself(lab, floor):
    """JointTorqueLoop(CartesianImpedance) on the SEA arm: simulate solves the path's IK for the
    wrapped law (the run equals the one given that IK's joint reference, bit for bit), and the
    Cartesian signals are the law's; a joint reference for the wrapped law is refused."""
    from ctkit.sim.task_run import task_controller
    from ctkit.taskspace import solve_ik

    tip = lab.frame_pose(Q0).translation
    path = CartesianLine(tip, [tip[0], 0.0, floor.point[2] - 0.02], 0.2)
    sea = SeriesElasticActuator(2e3, 5.0, 0.25, 0.1, dof=lab.nv)
    loop = torque_loop_gains(
        np.full(2, 2e3),
        np.full(2, 0.25),
        np.full(2, 200.0),
        0.7,
        motor_damping=0.1,
        spring_damping=5.0,
    )

    def wrapped() -> JointTorqueLoop:
        law = CartesianImpedance(lab, 500.0, 60.0, task="planar")
        return JointTorqueLoop(law, sea, loop.gain, loop.derivative)

    controller = wrapped()
    assert task_controller(controller) is controller.controller
    assert task_controller(JointTorqueLoop(direct_law(lab), sea, loop.gain)) is None
    options = {"q0": Q0, "contact": floor, "friction": None, "actuator": sea}
    by_path = ctkit.simulate(lab, controller, path, 0.3, **options)
    times = np.arange(by_path.t.size) * 1e-3
    ik = solve_ik(lab, path, times, Q0, task="planar").reference
    by_ik = ctkit.simulate(lab, wrapped(), ik, 0.3, **options)
    np.testing.assert_array_equal(by_path.q, by_ik.q)
    assert "x" in by_path.signals
    assert "x_ref" in by_path.signals
    with pytest.raises(InvalidParameterError, match="Cartesian reference"):
        ctkit.simulate(lab, wrapped(), SetPoint(Q0), 0.1, **options)
