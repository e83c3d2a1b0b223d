"""Cost per call of the Slotine–Li regressor Y(q, q̇, q̇_r, q̈_r), two exact routes compared.

Usage::

    python benchmarks/bench_regressor.py [--quick] [--robot NAME ...]

* **two regressor calls** — :func:`ctkit.identification.slotine_li_regressor`: two calls of
  Pinocchio's ``computeJointTorqueRegressor`` combined by the polarisation identity (what ctkit
  uses);
* **parameter directions** — one column per inertial parameter: M, C and g of a model whose only
  body inertia is that parameter direction, ``M_p q̈_r + C_p q̇_r + g_p`` (CRBA, Coriolis matrix and
  gravity per column: 10·(njoints − 1) of each);
* **M, C, g once** — the reference torque M q̈_r + C q̇_r + g itself with known parameters, for
  scale.

Each is timed as the median over repeats of the time per call [µs] (``time.perf_counter_ns``);
the two routes must agree to round-off, and their largest difference is printed.
"""

from __future__ import annotations

import argparse
import functools
import statistics
import time
from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin

import ctkit
from ctkit.identification.regressor import slotine_li_regressor

FloatArray = np.typing.NDArray[np.float64]


def median_us(function: Callable[[], object], calls: int, repeats: int) -> float:
    """The median over ``repeats`` batches of ``calls`` calls of the time per call [µs]."""
    function()
    times = []
    for _ in range(repeats):
        start = time.perf_counter_ns()
        for _ in range(calls):
            function()
        times.append((time.perf_counter_ns() - start) / calls / 1e3)
    return statistics.median(times)


def columns_by_parameter_direction(
    arm: ctkit.RobotModel, q: FloatArray, v: FloatArray, v_ref: FloatArray, a_ref: FloatArray
) -> FloatArray:
    """Y column by column: f(e_0 + e_k) − f(e_0), f(p) = M_p q̈_r + C_p q̇_r + g_p of body p."""
    model = arm.model.copy()
    data = model.createData()
    unit = np.eye(10)
    columns = []
    for joint in range(1, model.njoints):
        for j in range(1, model.njoints):
            model.inertias[j] = pin.Inertia.Zero()
        torques = []
        for k in range(10):
            parameters = unit[0] if k == 0 else unit[0] + unit[k]
            model.inertias[joint] = pin.Inertia.FromDynamicParameters(parameters)
            mass = pin.crba(model, data, q)
            mass = np.triu(mass) + np.triu(mass, 1).T
            torques.append(
                mass @ a_ref
                + pin.computeCoriolisMatrix(model, data, q, v) @ v_ref
                + pin.computeGeneralizedGravity(model, data, q)
            )
        columns += [torques[0]] + [t - torques[0] for t in torques[1:]]
    return np.column_stack(columns)


def reference_torque(
    arm: ctkit.RobotModel, q: FloatArray, v: FloatArray, v_ref: FloatArray, a_ref: FloatArray
) -> FloatArray:
    """M q̈_r + C(q, q̇) q̇_r + g with the model's own parameters [N·m]."""
    torque: FloatArray = (
        arm.mass_matrix(q) @ a_ref + arm.coriolis_matrix(q, v) @ v_ref + arm.gravity(q)
    )
    return torque


def time_robot(name: str, calls: int, repeats: int) -> str:
    """One table row: the three timings [µs] and the routes' largest difference on ``name``."""
    arm = ctkit.load_robot(name)
    rng = np.random.default_rng(0)
    q = arm.random_configuration(rng)
    v, v_ref, a_ref = rng.standard_normal((3, arm.nv))
    state = (arm, q, v, v_ref, a_ref)
    fast = median_us(functools.partial(slotine_li_regressor, *state), calls, repeats)
    slow = median_us(
        functools.partial(columns_by_parameter_direction, *state), max(1, calls // 20), repeats
    )
    once = median_us(functools.partial(reference_torque, *state), calls, repeats)
    difference = np.abs(slotine_li_regressor(*state) - columns_by_parameter_direction(*state)).max()
    return f"{name:<12}{fast:>19.1f} µs{slow:>20.1f} µs{once:>12.1f} µs{difference:>19.2e}"


def main(argv: Sequence[str] | None = None) -> int:
    """Time both routes on each robot and print a table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="few repeats (smoke test)")
    parser.add_argument("--robot", nargs="*", default=["planar2dof", "ur5", "panda"])
    args = parser.parse_args(argv)
    calls, repeats = (20, 3) if args.quick else (500, 15)
    print(f"{'robot':<12}{'two regressor calls':>22}{'parameter directions':>23}", end="")
    print(f"{'M, C, g once':>15}{'max |difference|':>19}")
    for name in args.robot:
        print(time_robot(name, calls, repeats))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
