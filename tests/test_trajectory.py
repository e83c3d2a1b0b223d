from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.trajectory import (
    JointReference,
    JointSample,
    Quintic,
    SetPoint,
    Sinusoid,
    SumOfSinusoids,
    Waypoints,
)

STEP = 1e-6


def random_waypoints(rng: np.random.Generator, count: int = 6, dof: int = 3) -> Waypoints:
    times = np.concatenate([[rng.uniform(-1.0, 1.0)], rng.uniform(0.3, 1.5, count - 1)]).cumsum()
    return Waypoints(times, rng.uniform(-1.0, 1.0, (count, dof)))


def references() -> list[JointReference]:
    rng = np.random.default_rng(1234)
    dof = 3
    waypoints = random_waypoints(rng, dof=dof)
    given = rng.uniform(-1.0, 1.0, (5, dof))
    given[[0, -1]] = 0.0
    return [
        Sinusoid(
            rng.uniform(0.1, 1.0, dof),
            rng.uniform(0.5, 5.0, dof),
            rng.uniform(-np.pi, np.pi, dof),
            rng.uniform(-1.0, 1.0, dof),
        ),
        SetPoint(rng.uniform(-1.0, 1.0, dof)),
        Quintic(rng.uniform(-1.0, 1.0, dof), rng.uniform(-1.0, 1.0, dof), 1.7, t_start=0.4),
        waypoints,
        Waypoints(
            np.cumsum(rng.uniform(0.3, 1.5, 5)), rng.uniform(-1.0, 1.0, (5, dof)), velocities=given
        ),
        SumOfSinusoids.excitation(rng.uniform(-1.0, 1.0, dof), 0.5, 1.3, harmonics=3, seed=5),
    ]


def knots(reference: JointReference) -> FloatArray:
    if isinstance(reference, Waypoints):
        return reference.times
    if isinstance(reference, Quintic):
        return np.array([reference.t_start, reference.duration])
    return np.zeros(0)


def probe_times(reference: JointReference) -> FloatArray:
    rng = np.random.default_rng(99)
    ends = knots(reference)
    inside = np.concatenate([ends - 10 * STEP, ends + 10 * STEP])
    return np.concatenate([rng.uniform(-2.0, 8.0, 200), inside])


@pytest.mark.parametrize("reference", references(), ids=repr)
def test_derivatives_match_finite_differences(reference: JointReference) -> None:
    t = probe_times(reference)
    ahead, behind = reference.sample(t + STEP), reference.sample(t - STEP)
    now = reference.sample(t)
    np.testing.assert_allclose(now.v, (ahead.q - behind.q) / (2 * STEP), rtol=0, atol=1e-6)
    np.testing.assert_allclose(now.a, (ahead.v - behind.v) / (2 * STEP), rtol=0, atol=1e-5)


@pytest.mark.parametrize("reference", references(), ids=repr)
def test_scalar_sample_is_row_of_array_sample(reference: JointReference) -> None:
    t = probe_times(reference)[:20]
    batch = reference.sample(t)
    assert isinstance(batch, JointSample)
    assert all(part.shape == (t.size, reference.dof) for part in batch)
    for i, time in enumerate(t):
        single = reference.sample(float(time))
        assert all(part.shape == (reference.dof,) for part in single)
        for part, rows in zip(single, batch, strict=True):
            np.testing.assert_allclose(part, rows[i], rtol=0, atol=1e-15)
    assert all(part.shape == (0, reference.dof) for part in reference.sample(np.zeros(0)))


@pytest.mark.parametrize(
    "reference", [r for r in references() if math.isfinite(r.duration)], ids=repr
)
def test_constant_after_duration(reference: JointReference) -> None:
    q, v, a = reference.sample(reference.duration + np.array([0.0, 0.5, 10.0]))
    np.testing.assert_allclose(q, np.broadcast_to(q[0], q.shape), rtol=0, atol=0)
    assert not v.any()
    assert not a.any()


def test_lab_reference() -> None:
    reference = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])
    assert reference.dof == 2
    assert reference.duration == math.inf
    q, v, a = reference.sample(0.5)
    np.testing.assert_allclose(q, [0.1, 0.1 * np.cos(np.pi / 2)], atol=1e-15)
    np.testing.assert_allclose(v, [0.1 * np.pi * np.cos(np.pi / 2), -0.1 * np.pi], atol=1e-15)
    np.testing.assert_allclose(a, [-0.1 * np.pi**2, 0.0], atol=1e-15)
    t = np.linspace(0.0, 3.0, 31)
    q = reference.sample(t).q
    np.testing.assert_allclose(q[:, 0], 0.1 * np.sin(np.pi * t), atol=1e-15)
    np.testing.assert_allclose(q[:, 1], 0.1 * np.cos(np.pi * t), atol=1e-15)


def test_sinusoid_scalars_need_dof() -> None:
    q = Sinusoid(0.2, 1.0, offset=0.5, dof=4).sample(0.0).q
    np.testing.assert_allclose(q, np.full(4, 0.5))
    with pytest.raises(InvalidParameterError, match="dof"):
        Sinusoid(0.2, 1.0)
    with pytest.raises(InvalidParameterError, match="dof"):
        Sinusoid(0.2, 1.0, dof=0)


def test_setpoint() -> None:
    q, v, a = SetPoint([0.1, -0.2]).sample([0.0, 5.0])
    np.testing.assert_array_equal(q, [[0.1, -0.2], [0.1, -0.2]])
    assert not v.any()
    assert not a.any()


def test_quintic_boundaries() -> None:
    rng = np.random.default_rng(7)
    q_start, q_end = rng.uniform(-1.0, 1.0, 4), rng.uniform(-1.0, 1.0, 4)
    reference = Quintic(q_start, q_end, 2.0, t_start=1.0)
    assert reference.duration == 3.0
    q, v, a = reference.sample([-5.0, 1.0, 2.0, 3.0, 9.0])
    np.testing.assert_allclose(
        q, [q_start, q_start, (q_start + q_end) / 2, q_end, q_end], atol=1e-15
    )
    np.testing.assert_allclose(v[[0, 1, 3, 4]], 0.0, atol=1e-15)
    np.testing.assert_allclose(a, 0.0, atol=1e-14)
    np.testing.assert_allclose(v[2], 15 / 8 * (q_end - q_start) / 2.0, atol=1e-15)


def test_waypoints_pass_through_and_rest_at_ends() -> None:
    reference = random_waypoints(np.random.default_rng(3))
    q, v, a = reference.sample(reference.times)
    np.testing.assert_allclose(q, reference.positions, atol=1e-14)
    np.testing.assert_allclose(v, reference.velocities, atol=1e-14)
    np.testing.assert_allclose(a, reference.accelerations, atol=1e-13)
    assert not v[[0, -1]].any()
    assert not a[[0, -1]].any()
    before = reference.sample(reference.times[0] - 1.0)
    np.testing.assert_array_equal(before.q, reference.positions[0])


def test_waypoints_continuous_at_interior_waypoints() -> None:
    reference = random_waypoints(np.random.default_rng(4), count=8)
    interior = reference.times[1:-1]
    left = reference.sample(np.nextafter(interior, -np.inf))
    right = reference.sample(interior)
    for from_left, from_right in zip(left, right, strict=True):
        np.testing.assert_allclose(from_left, from_right, rtol=0, atol=1e-10)


def test_waypoints_heuristic() -> None:
    times = [0.0, 1.0, 2.0, 4.0, 5.0]
    positions = np.array([[0.0], [1.0], [3.0], [2.0], [2.0]])
    reference = Waypoints(times, positions)
    np.testing.assert_allclose(reference.velocities[:, 0], [0.0, 1.5, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(reference.accelerations[:, 0], [0.0, 0.0, -0.5, 0.0, 0.0])


def test_waypoints_no_overshoot_for_monotone_data() -> None:
    rng = np.random.default_rng(5)
    for _ in range(50):
        steps = rng.uniform(0.2, 1.5, 6)
        slopes = rng.uniform(1.0, 2.0, (6, 2)) * np.array([1.0, -1.0])
        times = np.concatenate([[0.0], steps.cumsum()])
        positions = np.vstack([np.zeros(2), (slopes * steps[:, None]).cumsum(axis=0)])
        q = Waypoints(times, positions).sample(np.linspace(-0.5, times[-1] + 0.5, 5000)).q
        assert np.all(np.diff(q[:, 0]) >= -1e-12)
        assert np.all(np.diff(q[:, 1]) <= 1e-12)


def test_waypoints_no_overshoot_at_extrema() -> None:
    rng = np.random.default_rng(6)
    for _ in range(50):
        steps = rng.uniform(0.2, 1.5, 6)
        slopes = rng.uniform(1.0, 2.0, (6, 3)) * rng.choice([-1.0, 1.0], (6, 3))
        times = np.concatenate([[0.0], steps.cumsum()])
        positions = np.vstack([np.zeros(3), (slopes * steps[:, None]).cumsum(axis=0)])
        reference = Waypoints(times, positions)
        for k in range(steps.size):
            q = reference.sample(np.linspace(times[k], times[k + 1], 500)).q
            low = np.minimum(positions[k], positions[k + 1])
            high = np.maximum(positions[k], positions[k + 1])
            assert np.all(q >= low - 1e-12)
            assert np.all(q <= high + 1e-12)


def test_waypoints_honour_given_velocities() -> None:
    velocities = np.array([[0.0, 0.0], [2.0, -1.0], [-0.5, 3.0], [0.0, 0.0]])
    times = np.array([0.0, 1.0, 1.5, 3.0])
    reference = Waypoints(times, np.zeros((4, 2)), velocities=velocities)
    np.testing.assert_allclose(reference.sample(times).v, velocities, atol=1e-14)
    assert "velocities=" in repr(reference)


def test_repr_shows_parameters() -> None:
    assert repr(Sinusoid(0.1, 2.0, dof=2)) == (
        "Sinusoid(amplitude=0.1, omega=2.0, phase=0.0, offset=0.0, dof=2)"
    )
    assert repr(SetPoint([1.0, 2.0])) == "SetPoint(q=[1.0, 2.0])"
    assert repr(Quintic([0.0], [1.0], 2.0)) == (
        "Quintic(q_start=[0.0], q_end=[1.0], duration=2.0, t_start=0.0)"
    )
    assert repr(Waypoints([0.0, 1.0], [[0.0], [1.0]])) == (
        "Waypoints(times=[0.0, 1.0], positions=[[0.0], [1.0]])"
    )


@pytest.mark.parametrize(
    ("build", "error", "argument"),
    [
        (lambda: Sinusoid([0.1, 0.2], [1.0, 2.0, 3.0]), ShapeError, "omega"),
        (lambda: Sinusoid(0.1, 1.0, phase=[0.0, 1.0], dof=3), ShapeError, "phase"),
        (lambda: Sinusoid([[0.1]], 1.0), ShapeError, "amplitude"),
        (lambda: Sinusoid(0.1, np.nan, dof=1), InvalidParameterError, "omega"),
        (lambda: SetPoint(0.5), ShapeError, "q"),
        (lambda: Quintic([0.0, 0.0], [1.0], 1.0), ShapeError, "q_end"),
        (lambda: Quintic([0.0], [1.0], 0.0), InvalidParameterError, "duration"),
        (lambda: Quintic([0.0], [1.0], -1.0), InvalidParameterError, "duration"),
        (lambda: Waypoints([0.0, 1.0, 1.0], np.zeros((3, 2))), InvalidParameterError, "times"),
        (lambda: Waypoints([0.0, 2.0, 1.0], np.zeros((3, 2))), InvalidParameterError, "times"),
        (lambda: Waypoints([0.0], np.zeros((1, 2))), ShapeError, "times"),
        (lambda: Waypoints([0.0, 1.0], np.zeros((3, 2))), ShapeError, "positions"),
        (lambda: Waypoints([0.0, 1.0], np.zeros(2)), ShapeError, "positions"),
        (
            lambda: Waypoints([0.0, 1.0], np.zeros((2, 2)), velocities=np.zeros((2, 3))),
            ShapeError,
            "velocities",
        ),
        (
            lambda: Waypoints([0.0, 1.0], np.zeros((2, 1)), velocities=[[1.0], [0.0]]),
            InvalidParameterError,
            "velocities",
        ),
    ],
)
def test_invalid_construction(
    build: Callable[[], object], error: type[Exception], argument: str
) -> None:
    with pytest.raises(error, match=rf"^{argument}\b") as caught:
        build()
    if isinstance(caught.value, ShapeError):
        assert caught.value.argument == argument
    else:
        assert isinstance(caught.value, InvalidParameterError)
        assert caught.value.parameter == argument


def test_shape_error_reports_expected_and_given() -> None:
    with pytest.raises(ShapeError) as caught:
        Sinusoid([0.1, 0.2], [1.0, 2.0, 3.0])
    assert caught.value.expected == "scalar or (2,)"
    assert caught.value.given == (3,)


@pytest.mark.parametrize(
    ("t", "error"),
    [
        (np.zeros((2, 3)), ShapeError),
        (np.nan, InvalidParameterError),
        ([0.0, np.inf], InvalidParameterError),
        ("soon", InvalidParameterError),
    ],
)
def test_invalid_time(t: object, error: type[Exception]) -> None:
    with pytest.raises(error, match=r"^t\b"):
        SetPoint([0.0]).sample(t)  # type: ignore[arg-type]
