"""The loop's fast paths compute what the general code computes, bit for bit.

* RK4 with state on one scenario of a Euclidean plant runs its stages on s = (x, q, q̇) as one
  array (``ctkit.sim.steppers``): entry by entry the operations of :func:`rk4_period`'s three
  updates, so the two agree exactly (a series elastic actuator's motors, a DC motor's currents).
* A MuJoCo run takes the last finished run's ``MjData``, reset, instead of a new one
  (:meth:`MujocoPlant.new_data`): a run repeats bit for bit on a fresh plant and on a used one,
  also after a run that MuJoCo found unstable.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import ctkit
from ctkit.actuators import DCMotor, SeriesElasticActuator
from ctkit.controllers import ComputedTorque
from ctkit.exceptions import SimulationDivergedError
from ctkit.sim.serial import single_plant
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.sim.steppers import make_stepper, rk4_period
from ctkit.trajectory import SetPoint, Sinusoid

SOFT = np.array([1e4, 1e4, 1e4, 1e4, 3e3, 3e3, np.inf])  # (the last joint rigid)
INERTIA = np.array([0.2, 0.2, 0.2, 0.2, 0.05, 0.05, 0.05])


@pytest.fixture(scope="module")
def panda() -> ctkit.RobotModel:
    return ctkit.load_robot("panda")


@pytest.mark.parametrize(
    "actuator",
    [
        SeriesElasticActuator(SOFT, 0.02 * np.sqrt(np.where(np.isinf(SOFT), 1.0, SOFT)), INERTIA),
        DCMotor(1.0, 1e-3, 0.1, 0.1, gear_ratio=50.0),  # (L/R = 1 ms: its currents are state)
    ],
    ids=["sea", "dc-motor"],
)
@pytest.mark.parametrize("n_sub", [1, 3])
def test_flat_rk4_is_rk4_period_bit_for_bit(panda, actuator, n_sub) -> None:
    reference = Sinusoid(0.1, 2.0, offset=panda.home())
    options = RunOptions(actuator=actuator)
    spec = build_spec(panda, ComputedTorque(panda, 100.0, 20.0), reference, 0.01, options)
    plant = single_plant(spec)
    assert plant.stateful
    assert plant.is_euclidean
    flat = make_stepper(plant, "rk4", 1e-3, n_sub)
    to_torque = plant.input_torque
    general = functools.partial(
        rk4_period,
        plant.acceleration,
        plant.plus,
        n_sub=n_sub,
        h=1e-3 / n_sub,
        rates=plant.state_rates,
    )
    rng = np.random.default_rng(3)
    q, v, x = panda.home() + 0.05, np.full(panda.nv, 0.2), plant.x0 + 0.01
    a, b, c = q, v, x
    for k in range(5):
        u = rng.normal(0.0, 5.0, panda.nv)
        q, v, x = flat(k * 1e-3, q, v, x, u)
        torque = u if to_torque is None else to_torque(u)
        a, b, c = general(k * 1e-3, a, b, c, torque, u=u)
        np.testing.assert_array_equal(q, a)
        np.testing.assert_array_equal(v, b)
        np.testing.assert_array_equal(x, c)
    assert np.any(q != panda.home() + 0.05)  # (it moved: the comparison is not of the start)
    # the fast path ran: its q is a view of its s = (x, q, q̇), the general path's a new array
    assert q.base is not None
    assert q.base.shape == (x.size + q.size + v.size,)


def test_a_mujoco_run_repeats_bit_for_bit_on_a_used_plant(panda) -> None:
    pytest.importorskip("mujoco")
    from ctkit.mujoco import MujocoPlant

    reference = Sinusoid(0.2, 2.0, offset=panda.home())

    def run(plant: MujocoPlant) -> ctkit.SimulationResult:
        law = ComputedTorque(panda, 100.0, 20.0)
        return ctkit.simulate(plant, law, reference, 0.05, progress=False)

    used = MujocoPlant(panda, integrator="RK4", timestep=5e-4)
    first = run(used)
    # an unstable run (CT sampled far too slowly for its gains) between the two
    with pytest.raises(SimulationDivergedError):
        ctkit.simulate(
            used,
            ComputedTorque(panda, 4e4, 10.0),
            SetPoint(panda.home()),
            2.0,
            dt=1e-2,
            q0=panda.home() + 0.01,
            max_state=1e300,
            progress=False,
        )
    again = run(used)
    fresh = run(MujocoPlant(panda, integrator="RK4", timestep=5e-4))
    for result in (again, fresh):
        assert result.status == "completed"
        np.testing.assert_array_equal(result.q, first.q)
        np.testing.assert_array_equal(result.v, first.v)
        np.testing.assert_array_equal(result.tau, first.tau)
