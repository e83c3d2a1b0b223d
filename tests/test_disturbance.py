"""The tabulated disturbance τ_D(t): np.interp per joint, the same on every path.

:class:`~ctkit.sim.TabulatedDisturbance` is evaluated by the Python loop as a plant term and by
the compiled kernel from its table, at every RK4 stage and Euler substep time, with the one
formula of :func:`numpy.interp`: the two paths agree bit for bit on the load, and the runs to the
kernel's usual round-off. A disturbance function stays in Python, and the reason names it.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.controllers import ComputedTorque, PDGravity
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.sim import TabulatedDisturbance, compiled
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import Sinusoid

STATUS = compiled.kernel_status()
needs_kernel = pytest.mark.skipif(
    not STATUS.available and os.environ.get("CTKIT_REQUIRE_KERNEL") != "1",
    reason=f"the compiled kernel is not available: {STATUS.reason}",
)
RTOL = 1e-12


def table(nv: int = 2, rows: int = 9, end: float = 0.25) -> TabulatedDisturbance:
    """A load that changes within the control period (uneven rows, a jump, a sign change)."""
    times = np.sort(np.random.default_rng(4).uniform(0.0, end, rows))
    times[0] = 0.013  # (constant before the first row)
    values = np.sin(np.outer(np.arange(rows), np.arange(1, nv + 1))) * np.linspace(1.0, 2.0, nv)
    values[rows // 2] += 3.0
    return TabulatedDisturbance(times, values)


def test_it_is_numpys_interp_per_joint() -> None:
    load = table(3)
    rng = np.random.default_rng(0)
    t = np.concatenate(
        (rng.uniform(-0.1, 0.4, 500), load.times, [load.times[0], load.times[-1], 1e9, -1e9])
    )
    got = load.at(t)
    for j in range(3):
        expected = np.interp(t, load.times, load.values[:, j])
        assert np.array_equal(got[:, j], expected)  # bit for bit
    for x in t[:20]:
        assert np.array_equal(load(float(x), None, None), got[t == x][0])
    one = TabulatedDisturbance([0.5], [[1.0, 2.0]])
    assert np.array_equal(one.at([0.0, 0.5, 9.0]), np.array([[1.0, 2.0]] * 3))


def test_the_table_is_validated() -> None:
    with pytest.raises(InvalidParameterError, match="increase strictly"):
        TabulatedDisturbance([0.0, 0.2, 0.1], np.zeros((3, 2)))
    with pytest.raises(InvalidParameterError, match="increase strictly"):
        TabulatedDisturbance([0.0, 0.1, 0.1], np.zeros((3, 2)))
    with pytest.raises(InvalidParameterError, match="finite"):
        TabulatedDisturbance([0.0, np.nan], np.zeros((2, 2)))
    with pytest.raises(InvalidParameterError, match="finite"):
        TabulatedDisturbance([0.0, 1.0], [[0.0, 0.0], [np.inf, 0.0]])
    with pytest.raises(ShapeError, match="one row per time"):
        TabulatedDisturbance([0.0, 1.0], np.zeros((3, 2)))
    with pytest.raises(ShapeError, match="times"):
        TabulatedDisturbance([], np.zeros((0, 2)))
    load = TabulatedDisturbance([0.0, 1.0], [1.0, 3.0])  # (one joint)
    assert load.nv == 1
    assert np.array_equal(load(0.25), [1.5])
    with pytest.raises(ValueError, match="read-only"):
        load.values[0, 0] = 2.0


def test_sample_tabulates_a_function_of_time() -> None:
    grid = np.linspace(0.0, 1.0, 11)
    load = TabulatedDisturbance.sample(lambda t: [np.sin(t), t * t], grid)
    assert np.array_equal(load.values, np.stack([np.sin(grid), grid * grid], axis=1))
    constant = TabulatedDisturbance.sample(lambda t: 2.0 * t, grid, nv=3)
    assert constant.values.shape == (11, 3)
    assert np.array_equal(constant.values[:, 2], 2.0 * grid)
    with pytest.raises(ShapeError):
        TabulatedDisturbance.sample(lambda t: np.zeros(1 + int(t > 0.5)), grid)


def sine(plant: ctkit.RobotModel) -> Sinusoid:
    return Sinusoid(0.3, np.pi, offset=plant.home(), dof=plant.nv)


def both(plant: ctkit.RobotModel, load: TabulatedDisturbance, **o: Any) -> list[Any]:
    out = []
    for mode in ("python", "compiled"):
        with compiled.engine(mode):  # type: ignore[arg-type]
            out.append(
                ctkit.simulate(
                    plant, ComputedTorque(plant, 100, 20), sine(plant), 0.2, **o, disturbance=load
                )
            )
    return out


@needs_kernel
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("robot", ["lab", "panda"])
def test_the_kernel_interpolates_at_every_stage_as_python_does(
    request: pytest.FixtureRequest, robot: str, integrator: str
) -> None:
    plant: ctkit.RobotModel = request.getfixturevalue(robot)
    load = table(plant.nv, rows=40, end=0.2)
    a, b = both(plant, load, integrator=integrator, plant_dt=2.5e-4)
    assert (a.engine, b.engine) == ("python", "compiled")
    assert np.array_equal(a.disturbance, b.disturbance)
    assert np.array_equal(a.disturbance, load.at(a.t))
    for name in ("q", "v"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.abs(x - y).max() <= RTOL * max(1.0, np.abs(x).max()), name
    # the load acts: the same run without it differs
    with compiled.engine("compiled"):
        free = ctkit.simulate(
            plant,
            ComputedTorque(plant, 100, 20),
            sine(plant),
            0.2,
            integrator=integrator,
            plant_dt=2.5e-4,
        )
    assert np.abs(free.q - b.q).max() > 1e-6


@needs_kernel
def test_a_table_equals_the_function_it_tabulates(lab: ctkit.RobotModel) -> None:
    """The table on the kernel = its own __call__ as a Python disturbance function."""
    load = table()
    with compiled.engine("compiled"):
        fast = ctkit.simulate(lab, PDGravity(lab, 60, 8), sine(lab), 0.2, disturbance=load)
    with compiled.engine("python"):
        slow = ctkit.simulate(
            lab, PDGravity(lab, 60, 8), sine(lab), 0.2, disturbance=lambda t, q, v: load(t)
        )
    assert np.array_equal(fast.disturbance, slow.disturbance)
    assert np.abs(fast.q - slow.q).max() <= RTOL


@needs_kernel
def test_a_batch_of_tables(lab: ctkit.RobotModel) -> None:
    loads = [table(rows=5), None, table(rows=12), 0.5]
    runs = {}
    for mode in ("python", "compiled"):
        with compiled.engine(mode):  # type: ignore[arg-type]
            runs[mode] = ctkit.simulate_batch(
                lab,
                [ComputedTorque(lab, 100, 20) for _ in loads],
                sine(lab),
                0.2,
                disturbances=loads,
                threads=2,
            )
    assert [r.engine for r in runs["compiled"]] == ["compiled"] * 4
    for kernel, lockstep in zip(runs["compiled"], runs["python"], strict=True):
        assert np.array_equal(kernel.disturbance, lockstep.disturbance)
        assert np.abs(kernel.q - lockstep.q).max() <= RTOL


def my_load(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.full(2, 0.1 * t)


def test_a_disturbance_function_is_named_with_the_fix(lab: ctkit.RobotModel) -> None:
    spec = build_spec(
        lab, ComputedTorque(lab, 100, 20), sine(lab), 0.05, RunOptions(), disturbance=my_load
    )
    reason = compiled.unsupported_reason(spec)
    assert reason is not None
    assert "the disturbance function my_load (a Python function" in reason
    assert "TabulatedDisturbance(times, values)" in reason
    assert "TabulatedDisturbance.sample" in reason
    tabulated = build_spec(
        lab,
        ComputedTorque(lab, 100, 20),
        sine(lab),
        0.05,
        RunOptions(),
        disturbance=TabulatedDisturbance.sample(lambda t: 0.1 * t, spec.t, nv=2),
    )
    assert compiled.unsupported_reason(tabulated) is None


def test_a_table_of_other_joints_is_refused(lab: ctkit.RobotModel) -> None:
    load = table(nv=3)
    spec = build_spec(
        lab, ComputedTorque(lab, 100, 20), sine(lab), 0.05, RunOptions(), disturbance=load
    )
    assert "of 3 joints on a plant of 2" in str(compiled.unsupported_reason(spec))
    with compiled.engine("python"), pytest.raises(ShapeError, match="disturbance"):
        ctkit.simulate(lab, ComputedTorque(lab, 100, 20), sine(lab), 0.05, disturbance=load)


@needs_kernel
def test_the_table_adds_after_the_other_terms(lab: ctkit.RobotModel) -> None:
    """Friction (viscous and Coulomb) and the joint stops, then the load: the terms' order."""
    from ctkit.sim.friction import JointFriction

    load = table(rows=30, end=0.2)
    a, b = both(
        lab,
        load,
        friction=JointFriction([0.2, 0.1], [0.3, 0.2]),
        joint_limits="urdf",
        integrator="rk4",
    )
    assert (a.engine, b.engine) == ("python", "compiled")
    assert np.array_equal(a.disturbance, b.disturbance)
    assert np.abs(a.q - b.q).max() <= RTOL * max(1.0, np.abs(a.q).max())
