"""Contact model, impedance and hybrid force/position control against it."""

from __future__ import annotations

import numpy as np
import pytest

import ctkit
from ctkit.controllers import (
    CartesianImpedance,
    ComputedTorque,
    HybridForceMotion,
    JointImpedance,
)
from ctkit.controllers.impedance import one_dof_impedance_torque
from ctkit.exceptions import InvalidParameterError
from ctkit.taskspace.contact import ContactPlane
from ctkit.taskspace.ik import solve_ik
from ctkit.trajectory import CartesianLine, SetPoint

WALL_X, K_WALL, K_D = 0.40, 2e4, 500.0


def test_plane_force_is_spring_damper_only_while_penetrating_with_coulomb_friction():
    plane = ContactPlane([0, 0, 1.0], [0, 0, 2.0], 1000.0, 20.0, friction=0.5, slip_velocity=1e-6)
    force, depth = plane.force(np.array([0.0, 0.0, 1.01]), np.array([0.0, 0.0, -1.0]))
    np.testing.assert_allclose(force, 0.0)  # above the plane: no force, however fast
    assert depth == pytest.approx(-0.01)
    force, depth = plane.force(np.array([0.3, 0.0, 0.99]), np.array([0.2, 0.0, -0.1]))
    f_n = 1000.0 * 0.01 + 20.0 * 0.1
    np.testing.assert_allclose(force, [-0.5 * f_n, 0.0, f_n], rtol=1e-6)
    # pulling away fast: the damper may not pull the robot into the surface
    force, _ = plane.force(np.array([0.0, 0.0, 0.999]), np.array([0.0, 0.0, 5.0]))
    np.testing.assert_allclose(force, 0.0)


def test_contact_torque_is_the_jacobian_transpose_of_the_force_at_the_offset_point(panda):
    plane = ContactPlane([0, 0, 0.6], [0, 0, 1], 1e4, 10.0, friction=0.2, offset=(0.0, 0.02, 0.05))
    attached = plane.attach(panda)
    rng = np.random.default_rng(0)
    q, v = panda.home() + 0.1 * rng.standard_normal(7), rng.standard_normal(7)
    reading, _ = attached.read(q, v)
    assert reading.penetration > 0.0
    # the contact point's velocity by finite differences: power balance τ·q̇ = F·ṗ
    h = 1e-6
    point_velocity = (
        attached.read(q + h * v, v)[0].point - attached.read(q - h * v, v)[0].point
    ) / (2 * h)
    assert attached.joint_torque(q, v) @ v == pytest.approx(
        reading.force @ point_velocity, rel=1e-6
    )


def test_one_dof_impedance_law_gives_the_target_impedance():
    """Plant m q̈ + d q̇ = τ + N_E under the law: m_d (q̈ − q̈_d) + d_d ė + k_d e = N_E."""
    rng = np.random.default_rng(2)
    m, d, m_d, d_d, k_d = 2.0, 0.5, 0.7, 3.0, 40.0
    for _ in range(5):
        q, v, q_d, v_d, a_d, n_e = rng.standard_normal(6)
        tau = one_dof_impedance_torque(
            q, v, q_d, v_d, n_e, m=m, d=d, m_d=m_d, d_d=d_d, k_d=k_d, a_d=a_d
        )
        a = (tau + n_e - d * v) / m
        assert m_d * (a - a_d) + d_d * (v - v_d) + k_d * (q - q_d) == pytest.approx(n_e)


def test_joint_impedance_yields_k_d_times_the_deflection_at_rest():
    """At rest the plant needs τ = g + τ_D and the law gives g + K_d (q_d − q), so K_d e = τ_D."""
    arm = ctkit.load_robot("planar2dof")
    k_d = np.array([200.0, 100.0])
    tau_d = np.array([3.0, -2.0])
    result = ctkit.simulate(
        arm, JointImpedance(arm, k_d, 40.0), SetPoint([0.4, -0.6]), 4.0, disturbance=tau_d
    )
    np.testing.assert_allclose(k_d * ([0.4, -0.6] - result.q[-1]), tau_d, rtol=1e-4)
    stiff = ctkit.simulate(arm, ComputedTorque(arm, 400, 40), SetPoint([0.4, -0.6]), 0.5)
    assert np.abs(stiff.error[-1]).max() < np.abs(result.error[-1]).max()


def test_joint_impedance_with_desired_inertia_reads_the_contact_force_and_saves(tmp_path):
    """Planar arm pushed into a floor: τ_ext = J_pᵀ F from the sensor; at rest K_d e = −τ_ext."""
    arm = ctkit.load_robot("planar2dof")
    floor = ContactPlane([0.0, 0.0, -0.2], [0.0, 0.0, 1.0], 1e4, 20.0)
    q_d = np.array([-0.6, 0.9])  # the tip's set-point lies below the floor
    k_d = 150.0
    controller = JointImpedance(arm, k_d, 30.0, inertia=0.5)
    result = ctkit.simulate(arm, controller, SetPoint(q_d), 3.0, q0=[-0.2, 0.4], contact=floor)
    force = result.signals["contact_force"][-1]
    assert force[2] > 1.0  # really pressing
    jacobian = arm.frame_jacobian(result.q[-1])[:3]
    np.testing.assert_allclose(result.signals["external_torque"][-1], jacobian.T @ force, atol=1e-9)
    np.testing.assert_allclose(k_d * (q_d - result.q[-1]), -jacobian.T @ force, rtol=1e-3)
    saved = ctkit.SimulationResult.load(result.save(tmp_path / "press.npz"))
    np.testing.assert_allclose(saved.signals["contact_force"], result.signals["contact_force"])


@pytest.mark.parametrize("inertia", [None, 2.0])
def test_cartesian_impedance_at_rest_against_the_wall_gives_k_d_times_the_set_point_penetration(
    panda, inertia
):
    home = panda.home()
    pose = panda.frame_pose(home)
    start = pose.translation
    set_point = np.array([WALL_X + 0.05, start[1], start[2]])  # 5 cm inside the wall
    wall = ContactPlane([WALL_X, 0.0, 0.0], [-1.0, 0.0, 0.0], K_WALL, 50.0)
    line = CartesianLine(start, set_point, 0.8, rotation=pose.rotation)
    controller = CartesianImpedance(panda, K_D, 60.0, inertia, task="position")
    result = ctkit.simulate(panda, controller, line, 2.0, q0=home, contact=wall)
    force = result.signals["contact_force"][-1]
    x = result.signals["x"][-1]
    np.testing.assert_allclose(force, K_D * (x - set_point), atol=0.02)  # the spring law, exactly
    penetration = set_point[0] - WALL_X
    # the wall gives a little: F = K_d δ k_w / (k_w + K_d), within 3 % of K_d δ
    assert -force[0] == pytest.approx(K_D * penetration * K_WALL / (K_WALL + K_D), rel=2e-3)
    assert -force[0] == pytest.approx(K_D * penetration, rel=0.03)
    np.testing.assert_allclose(result.signals["penetration"][-1], -force[0] / K_WALL, rtol=1e-3)
    if inertia is not None:  # the controller saw the same force through its sensor
        np.testing.assert_allclose(result.signals["measured_force"][-1], force, atol=1e-9)


def test_hybrid_holds_the_normal_force_while_tracking_the_line(panda):
    home = panda.home()
    rotation = panda.frame_pose(home).rotation
    z_table = 0.40
    line = CartesianLine(
        [0.35, -0.05, z_table], [0.35, 0.05, z_table], 1.5, rotation=rotation, start_time=0.5
    )
    q0 = solve_ik(panda, line, [0.0, 1e-3], home, task="pose").q[0]
    table = ContactPlane([0.0, 0.0, z_table], [0.0, 0.0, 1.0], K_WALL, 50.0, friction=0.1)
    controller = HybridForceMotion(panda, 400.0, 40.0, 10.0, (0, 0, 1), task="pose")
    result = ctkit.simulate(panda, controller, line, 2.5, q0=q0, contact=table)
    after = result.t >= 0.5
    normal = result.signals["contact_force"][after, 2]
    error = normal - 10.0
    assert np.sqrt(np.mean(error**2)) < 0.2
    assert np.abs(error).max() < 0.5
    assert abs(error[-1]) < 0.02  # the integrator removes the offset at rest
    np.testing.assert_allclose(
        result.signals["normal_force"], result.signals["contact_force"][:, 2]
    )
    tangential = (result.signals["x_ref"] - result.signals["x"])[after, :2]
    assert np.abs(tangential).max() < 4e-3
    assert result.signals["x"][-1, 1] == pytest.approx(0.05, abs=2e-3)


def test_hybrid_approach_through_free_space_does_not_wind_up_the_force_integrator(panda):
    home = panda.home()
    rotation = panda.frame_pose(home).rotation
    z_table = 0.40
    above = np.array([0.35, 0.0, z_table + 0.02])  # start 2 cm above the table
    hold = CartesianLine(above, above, 1.0, rotation=rotation)
    q0 = solve_ik(panda, hold, [0.0, 1e-3], home, task="pose").q[0]
    table = ContactPlane([0.0, 0.0, z_table], [0.0, 0.0, 1.0], K_WALL, 50.0)
    controller = HybridForceMotion(panda, 400.0, 40.0, 10.0, task="pose")
    result = ctkit.simulate(panda, controller, hold, 1.5, q0=q0, contact=table)
    normal = result.signals["contact_force"][:, 2]
    touch = np.argmax(normal > 0.0)
    assert 0.05 < result.t[touch] < 1.0
    np.testing.assert_allclose(result.signals["force_error"][:touch], 10.0)
    assert normal.max() < 20.0  # a bounded impact, no wound-up integral behind it
    assert normal[-1] == pytest.approx(10.0, abs=0.1)


def test_invalid_contact_and_force_arguments(panda):
    with pytest.raises(InvalidParameterError, match="stiffness"):
        ContactPlane([0, 0, 0], [0, 0, 1], 0.0)
    with pytest.raises(InvalidParameterError, match="normal"):
        ContactPlane([0, 0, 0], [0, 0, 0], 1.0)
    with pytest.raises(InvalidParameterError, match="contact"):
        ctkit.simulate(panda, ComputedTorque(panda, 1, 1), SetPoint(panda.home()), 0.1, contact=3)
    arm = ctkit.load_robot("planar2dof")
    with pytest.raises(InvalidParameterError, match="planar"):
        HybridForceMotion(arm, 10.0, 5.0, 1.0, (0, 1, 0), task="planar")
