"""Inverse kinematics: the joint trajectory realises the Cartesian one at all three levels."""

from __future__ import annotations

import numpy as np
import pytest

import ctkit
from ctkit.exceptions import FrameNotFoundError, InvalidParameterError
from ctkit.taskspace.ik import solve_ik
from ctkit.taskspace.task import FrameTask
from ctkit.trajectory import CartesianCircle, CartesianLine, PoseToPose


def test_planar_ik_meets_position_velocity_and_acceleration_of_the_circle(arm):
    circle = CartesianCircle([1.2, 0.0, 0.3], 0.3, 2.0, normal=(0, 1, 0), ramp=0.5)
    t = np.arange(0.0, 1.0, 2e-3)
    sol = solve_ik(arm, circle, t, [0.3, 1.2], task="planar")
    assert sol.max_residual < 1e-9
    task = FrameTask(arm, "planar")
    ref = circle.sample(t)
    for k in range(0, t.size, 50):
        state = task.measure(sol.q[k], sol.v[k])
        np.testing.assert_allclose(state.velocity, ref.velocity[k, [0, 2]], atol=1e-9)
        np.testing.assert_allclose(
            state.jacobian @ sol.a[k] + state.jacobian_dot_v, ref.acceleration[k, [0, 2]], atol=1e-8
        )
    # the reference stays in one IK branch: velocities are the derivatives of the positions
    np.testing.assert_allclose(np.gradient(sol.q, t, axis=0)[2:-2], sol.v[2:-2], atol=2e-4)


def test_panda_pose_ik_tracks_and_the_posture_only_moves_the_null_space(panda):
    home = panda.home()
    start = panda.frame_pose(home)
    end = (start.translation + np.array([0.05, -0.1, 0.05]), start.rotation)
    motion = PoseToPose(start, end, 1.0)
    t = np.arange(0.0, 1.2, 5e-3)
    posture = home + np.array([0.4, 0.0, -0.4, 0.0, 0.0, 0.0, 0.0])
    free = solve_ik(panda, motion, t, home, task="pose", posture_gain=0.0)
    pulled = solve_ik(panda, motion, t, home, task="pose", posture=posture, posture_gain=2.0)
    for sol in (free, pulled):
        assert sol.max_residual < 1e-8
    distance_free = np.linalg.norm(free.q[-1] - posture)
    distance_pulled = np.linalg.norm(pulled.q[-1] - posture)
    assert distance_pulled < 0.8 * distance_free


def test_ik_keeps_joints_inside_their_limits(panda):
    home = panda.home()
    start = panda.frame_pose(home).translation
    # far beyond reach: the solution must saturate at the limits, never cross them
    line = CartesianLine(start, start + np.array([1.5, 0.0, 0.8]), 0.5)
    sol = solve_ik(panda, line, np.arange(0.0, 0.6, 1e-2), home)
    lower, upper = panda.limits.lower, panda.limits.upper
    assert np.all(sol.q >= lower - 1e-12)
    assert np.all(sol.q <= upper + 1e-12)
    assert np.all(np.isfinite(sol.v))
    assert np.all(np.isfinite(sol.a))


def test_ik_through_the_stretched_singularity_stays_finite(arm):
    # the line ends at full reach (q2 = 0): damping keeps velocities bounded
    line = CartesianLine([1.2, 0.0, 0.5], [2.0, 0.0, 0.0], 1.0)
    sol = solve_ik(arm, line, np.arange(0.0, 1.2, 5e-3), [0.3, 1.0], task="planar")
    assert np.all(np.isfinite(sol.q))
    assert sol.sigma_min.min() < 0.05
    assert np.abs(sol.v).max() < 50.0


def test_ik_reference_samples_equal_the_solution_at_the_grid(arm):
    circle = CartesianCircle([1.2, 0.0, 0.3], 0.3, 2.0, normal=(0, 1, 0))
    t = np.arange(0.0, 0.5, 1e-2)
    sol = solve_ik(arm, circle, t, [0.3, 1.2], task="planar")
    sample = sol.reference.sample(t[7])
    np.testing.assert_allclose(sample.q, sol.q[7])
    np.testing.assert_allclose(sample.v, sol.v[7])
    assert sol.reference.cartesian is circle


def test_ik_validates_its_arguments(arm):
    circle = CartesianCircle([1.2, 0.0, 0.3], 0.3, 2.0, normal=(0, 1, 0))
    with pytest.raises(InvalidParameterError, match="task"):
        solve_ik(arm, circle, [0.0, 1.0], task="orientation")
    with pytest.raises(FrameNotFoundError, match="tip"):
        solve_ik(arm, circle, [0.0, 1.0], frame="tool")
    with pytest.raises(InvalidParameterError, match="increase"):
        solve_ik(arm, circle, [0.0, 0.0])
    with pytest.raises(InvalidParameterError, match="planar"):
        FrameTask(ctkit.load_robot("panda"), "planar")
