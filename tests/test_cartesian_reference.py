"""Cartesian references: exact derivatives (finite differences), SO(3) maps, and validation."""

from __future__ import annotations

import numpy as np
import pytest

from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.trajectory import (
    CartesianCircle,
    CartesianLine,
    CartesianSample,
    PoseToPose,
    PoseWaypoints,
)
from ctkit.trajectory.so3 import exp3, log3, orientation_error

H = 1e-5


def finite_difference_twist(reference, t):
    """Central differences of position and rotation: [ṗ; ω] with ω = log(R(t+h) R(t−h)ᵀ)/2h."""
    plus, minus = reference.sample(t + H), reference.sample(t - H)
    linear = (plus.position - minus.position) / (2 * H)
    angular = log3(plus.rotation @ np.swapaxes(minus.rotation, -1, -2)) / (2 * H)
    return np.concatenate((linear, angular), axis=-1)


def finite_difference_acceleration(reference, t):
    return (reference.sample(t + H).velocity - reference.sample(t - H).velocity) / (2 * H)


def rotation_about(axis, angle):
    axis = np.asarray(axis, float)
    return exp3(angle * axis / np.linalg.norm(axis))


REFERENCES = {
    "line": CartesianLine([0.1, -0.2, 0.3], [0.4, 0.2, 0.1], 1.5, start_time=0.2),
    "circle": CartesianCircle([0.5, 0.0, 0.4], 0.1, 2.0, normal=(1.0, 1.0, 0.5), ramp=1.0),
    "pose_to_pose": PoseToPose(
        ([0.3, 0.1, 0.5], rotation_about([0, 1, 0], 0.3)),
        ([0.5, -0.2, 0.3], rotation_about([1, 2, -1], 2.5)),
        2.0,
    ),
    "waypoints": PoseWaypoints(
        [0.0, 1.0, 2.5],
        [
            ([0.0, 0.0, 0.0], np.eye(3)),
            ([0.1, 0.0, 0.2], rotation_about([0, 0, 1], 1.0)),
            ([0.1, 0.3, 0.2], rotation_about([1, 0, 0], -0.7)),
        ],
    ),
}


@pytest.mark.parametrize("name", sorted(REFERENCES))
def test_twist_and_classical_acceleration_match_finite_differences(name):
    reference = REFERENCES[name]
    t = np.linspace(0.05, 2.9, 37) + 0.0123  # off the waypoint times, where the jerk jumps
    sample = reference.sample(t)
    np.testing.assert_allclose(sample.velocity, finite_difference_twist(reference, t), atol=1e-7)
    np.testing.assert_allclose(
        sample.acceleration, finite_difference_acceleration(reference, t), atol=1e-5
    )


@pytest.mark.parametrize("name", sorted(REFERENCES))
def test_scalar_sample_equals_row_of_array_sample_and_rotations_are_proper(name):
    reference = REFERENCES[name]
    times = np.array([0.0, 0.7, 1.9])
    batch = reference.sample(times)
    one = reference.sample(0.7)
    assert isinstance(one, CartesianSample)
    for field_batch, field_one in zip(batch, one, strict=True):
        np.testing.assert_allclose(field_batch[1], field_one)
    np.testing.assert_allclose(
        batch.rotation @ np.swapaxes(batch.rotation, 1, 2), np.eye(3)[None].repeat(3, 0), atol=1e-12
    )


def test_line_starts_and_ends_at_rest_at_its_end_points():
    line = CartesianLine([0.0, 0.0, 0.0], [0.3, 0.0, -0.4], 2.0)
    start, end = line.sample(0.0), line.sample(5.0)
    np.testing.assert_allclose(start.position, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(end.position, [0.3, 0.0, -0.4])
    for sample in (start, end):
        np.testing.assert_allclose(sample.velocity, 0.0)
        np.testing.assert_allclose(sample.acceleration, 0.0)
    assert line.duration == 2.0


def test_circle_keeps_its_radius_plane_and_full_speed_after_the_ramp():
    circle = CartesianCircle([0.5, 0.1, 0.4], 0.05, 2.0, normal=(0, 0, 2), ramp=1.0)
    s = circle.sample(np.linspace(0.0, 6.0, 101))
    np.testing.assert_allclose(np.linalg.norm(s.position - circle.center, axis=1), 0.05)
    np.testing.assert_allclose(s.position[:, 2], 0.4)
    late = circle.sample(np.linspace(1.0, 6.0, 11))
    np.testing.assert_allclose(np.linalg.norm(late.velocity[:, :3], axis=1), 0.05 * np.pi)
    np.testing.assert_allclose(circle.sample(0.0).velocity, 0.0)
    # one lap at full speed takes one period
    np.testing.assert_allclose(circle.sample(3.0).position, circle.sample(5.0).position, atol=1e-12)


def test_pose_to_pose_follows_the_so3_geodesic_with_a_fixed_axis():
    r0, r1 = rotation_about([0, 0, 1], 0.2), rotation_about([1, 1, 0], 2.0)
    motion = PoseToPose(([0, 0, 0], r0), ([1, 0, 0], r1), 1.0)
    np.testing.assert_allclose(motion.sample(1.0).rotation, r1, atol=1e-12)
    axis = log3(r0.T @ r1)
    angles = motion.sample(np.linspace(0.05, 0.95, 7))
    body = log3(np.swapaxes(angles.rotation, 1, 2) @ r1 @ r1.T @ r0)  # R(s)ᵀ R0 = exp(−s axis)
    np.testing.assert_allclose(np.cross(body, axis), 0.0, atol=1e-12)
    # ω is along R0·axis throughout
    np.testing.assert_allclose(np.cross(angles.velocity[:, 3:], r0 @ axis), 0.0, atol=1e-12)


def test_so3_log_inverts_exp_including_near_pi():
    rng = np.random.default_rng(3)
    omegas = rng.normal(size=(50, 3))
    omegas *= (rng.uniform(0.0, np.pi - 1e-3, 50) / np.linalg.norm(omegas, axis=1))[:, None]
    np.testing.assert_allclose(log3(exp3(omegas)), omegas, atol=1e-9)
    near = np.array([0.0, 1.0, 0.0]) * (np.pi - 1e-7)
    np.testing.assert_allclose(exp3(log3(exp3(near))), exp3(near), atol=1e-9)
    np.testing.assert_allclose(log3(np.eye(3)), 0.0)


def test_orientation_error_is_the_world_rotation_vector_to_the_target():
    r = rotation_about([1, 0, 0], 0.4)
    rotation_world = np.array([0.0, 0.1, -0.2])
    target = exp3(rotation_world) @ r
    np.testing.assert_allclose(orientation_error(r, target), rotation_world, atol=1e-12)


def test_invalid_references_raise_ctkit_errors():
    with pytest.raises(ShapeError, match="start"):
        CartesianLine([0, 0], [1, 0, 0], 1.0)
    with pytest.raises(InvalidParameterError, match="duration"):
        CartesianLine([0, 0, 0], [1, 0, 0], 0.0)
    with pytest.raises(InvalidParameterError, match="normal"):
        CartesianCircle([0, 0, 0], 0.1, 1.0, normal=(0, 0, 0))
    with pytest.raises(InvalidParameterError, match="rotation"):
        PoseToPose(([0, 0, 0], np.eye(3)), ([1, 0, 0], 2 * np.eye(3)), 1.0)
    with pytest.raises(InvalidParameterError, match="increase"):
        PoseWaypoints([0.0, 0.0], [([0, 0, 0], np.eye(3)), ([1, 0, 0], np.eye(3))])
    with pytest.raises(ShapeError):
        REFERENCES["line"].sample(np.zeros((2, 2)))
