"""Cartesian computed torque: analytic task-error dynamics, null-space invariance, singularities."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

import ctkit
from ctkit.controllers import CartesianComputedTorque, ComputedTorque, Posture
from ctkit.exceptions import InvalidParameterError
from ctkit.taskspace.ik import solve_ik
from ctkit.trajectory import CartesianCircle, CartesianLine, PoseToPose, SetPoint

CIRCLE_2DOF = CartesianCircle([1.2, 0.0, 0.3], 0.3, 2.0, normal=(0, 1, 0), ramp=0.5)


def analytic_error(kp, kd, e0, de0, t):
    a = np.array([[0.0, 1.0], [-kp, -kd]])
    return np.array([(expm(a * s) @ np.array([e0, de0]))[0] for s in t])


@pytest.mark.parametrize("inverse", ["pseudo", "dynamic"])
def test_square_task_error_follows_the_analytic_second_order_solution(arm, inverse):
    """Perfect model, square J: ë + Kd ė + Kp e = 0 for each task coordinate (x and z)."""
    kp, kd = 64.0, 12.0
    start = solve_ik(arm, CIRCLE_2DOF, [0.0, 1e-3], [0.3, 1.2], task="planar").q[0]
    q0 = start + np.array([0.03, -0.05])
    controller = CartesianComputedTorque(arm, kp, kd, task="planar", inverse=inverse)
    result = ctkit.simulate(arm, controller, CIRCLE_2DOF, 0.8, dt=5e-4, plant_dt=5e-4, q0=q0)
    error = result.signals["x_ref"] - result.signals["x"]
    np.testing.assert_allclose(error, result.signals["task_error"], atol=1e-12)
    for axis in range(2):
        expected = analytic_error(kp, kd, error[0, axis], 0.0, result.t[::40])
        np.testing.assert_allclose(error[::40, axis], expected, atol=5e-3 * np.abs(error[0]).max())
    assert np.abs(error[0]).max() > 0.02  # a real initial error, which then decays


def test_ur5_pose_task_position_error_is_analytic_and_orientation_error_nearly_so():
    """Square 6x6 J: the position rows obey ë + Kd ė + Kp e = 0 exactly; the orientation rows
    obey it for the twist error, so e_o = log(R_d Rᵀ) follows it to first order in ‖e_o‖."""
    ur5 = ctkit.load_robot("ur5")
    home = ur5.home() + np.array([0.0, 0.2, -0.4, 0.0, 0.3, 0.0])
    pose = ur5.frame_pose(home)
    hold = PoseToPose(pose, pose, 1.0)
    q0 = home + np.array([0.02, -0.02, 0.03, 0.02, -0.02, 0.03])
    kp, kd = 100.0, 20.0
    controller = CartesianComputedTorque(ur5, kp, kd, task="pose")
    result = ctkit.simulate(ur5, controller, hold, 0.6, dt=5e-4, plant_dt=5e-4, q0=q0)
    error = result.signals["task_error"]
    for axis in range(6):
        expected = analytic_error(kp, kd, error[0, axis], 0.0, result.t[::50])
        tolerance = (5e-3 if axis < 3 else 3e-2) * np.abs(error[0]).max()
        np.testing.assert_allclose(error[::50, axis], expected, atol=tolerance)
    assert np.abs(error[0, 3:]).max() > 0.01


def test_planar_task_uses_the_plane_the_arm_moves_in(arm):
    from ctkit.taskspace.task import FrameTask

    task = FrameTask(arm, "planar")
    assert task.rows.tolist() == [0, 2]  # the lab arm turns about y: it moves in x-z
    assert task.dim == 2


def test_operational_space_form_gives_the_same_torque_as_the_dynamically_consistent_law(panda):
    rng = np.random.default_rng(1)
    q = panda.home() + 0.2 * rng.standard_normal(7)
    v = rng.standard_normal(7)
    target = panda.frame_pose(panda.home())
    reference = PoseToPose(
        target, (target.translation + np.array([0.0, 0.1, 0.0]), target.rotation), 1.0
    )
    torques = []
    for formulation in ("inverse_dynamics", "operational_space"):
        controller = CartesianComputedTorque(
            panda, 100.0, 20.0, task="pose", inverse="dynamic", formulation=formulation
        )
        controller.reset(0.0, panda.home(), np.zeros(7))
        torques.append(controller.compute_task(0.3, q, v, reference.sample(0.3)))
    np.testing.assert_allclose(torques[0], torques[1], rtol=1e-8, atol=1e-8)


def test_panda_null_space_posture_leaves_the_end_effector_error_unchanged(panda):
    home = panda.home()
    pose = panda.frame_pose(home)
    circle = CartesianCircle(
        pose.translation + np.array([0.0, 0.05, 0.0]),
        0.05,
        1.0,
        rotation=pose.rotation,
        start_angle=-np.pi / 2,
    )
    q0 = home + 0.01
    posture = home + np.array([0.5, 0.0, -0.5, 0.0, 0.3, 0.0, 0.0])
    runs = {}
    for label, kp0, kd0 in (("off", 0.0, 0.0), ("on", 100.0, 20.0)):
        controller = CartesianComputedTorque(
            panda, 400.0, 40.0, task="position", posture=Posture(posture, kp0, kd0)
        )
        runs[label] = ctkit.simulate(panda, controller, circle, 0.6, q0=q0)
    off, on = runs["off"], runs["on"]
    # identical up to the sampling: J(q) changes over a held period as the posture moves q
    scale = np.abs(off.signals["task_error"]).max()
    difference = np.abs(on.signals["task_error"] - off.signals["task_error"]).max()
    assert difference < 1e-2 * scale
    # ... while the joints really moved differently, towards the posture
    assert np.abs(on.q - off.q).max() > 0.05
    assert np.linalg.norm(on.q[-1] - posture) < np.linalg.norm(off.q[-1] - posture)


def test_two_dof_singularity_is_damped_and_logged_without_nan(arm):
    """Start stretched (q2 = 0) and be pulled beyond reach: bounded torque, damping on, no NaN."""
    line = CartesianLine([2.0, 0.0, 0.0], [2.3, 0.0, 0.2], 0.5)
    controller = CartesianComputedTorque(arm, 100.0, 20.0, task="planar")
    result = ctkit.simulate(arm, controller, line, 1.0, q0=[0.0, 0.0])
    assert result.status == "completed"
    for values in (result.q, result.tau, result.signals["manipulability"]):
        assert np.all(np.isfinite(values))
    assert result.signals["sigma_min"][0] == pytest.approx(0.0, abs=1e-12)
    assert result.signals["damping"][0] > 0.0
    assert result.signals["manipulability"].min() < 1e-3


def test_ik_route_records_task_signals_for_a_joint_controller(arm):
    t = np.arange(0.0, 1.001, 1e-3)
    solution = solve_ik(arm, CIRCLE_2DOF, t, [0.3, 1.2], task="planar")
    result = ctkit.simulate(arm, ComputedTorque(arm, 400.0, 40.0), solution.reference, 1.0)
    assert result.signals["x"].shape == (t.size, 2)
    np.testing.assert_allclose(result.signals["x"], result.signals["x_ref"], atol=1e-4)


def test_cartesian_run_fills_the_joint_columns_with_the_inverse_kinematics(arm):
    controller = CartesianComputedTorque(arm, 100.0, 20.0, task="planar")
    result = ctkit.simulate(arm, controller, CIRCLE_2DOF, 0.5, q0=None)
    # starting on the path (q0 from the IK) the joint error and task error both stay tiny
    assert np.abs(result.error).max() < 1e-4
    assert np.abs(result.signals["task_error"]).max() < 1e-4


def test_references_and_controllers_must_match(arm):
    with pytest.raises(InvalidParameterError, match="solve_ik"):
        ctkit.simulate(arm, ComputedTorque(arm, 100.0, 20.0), CIRCLE_2DOF, 0.1)
    with pytest.raises(InvalidParameterError, match="Cartesian reference"):
        ctkit.simulate(
            arm, CartesianComputedTorque(arm, 1.0, 1.0, task="planar"), SetPoint([0.0, 0.0]), 0.1
        )
    with pytest.raises(InvalidParameterError, match="positive definite"):
        CartesianComputedTorque(arm, [100.0, 0.0], 20.0, task="planar")
    with pytest.raises(InvalidParameterError, match="inverse"):
        CartesianComputedTorque(arm, 1.0, 1.0, task="planar", inverse="transpose")
