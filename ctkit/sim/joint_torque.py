"""Joint torque sensing: the torque each joint's transmission passes to its link, at the samples.

A joint torque sensor sits between the actuator (motor and gear) and the link. It measures

* on an elastic joint (a :class:`~ctkit.actuators.SeriesElasticActuator`'s spring), the spring
  torque τ_s = K (θ − q) + D (θ̇ − q̇) — a function of the state, continuous in time;
* on a rigid joint, the torque the actuator transmits to the link,

      τ_J = τ_m − B q̈ − B_m q̇,

  the motor torque less what the rotor's inertia B and the motor's damping B_m take (θ = q).
  B and B_m are a rigid SEA joint's or a :class:`~ctkit.actuators.GearedDrive`'s (N² J_m, N² B_m);
  an ideal torque source (no ``actuator=``) has none, so its sensor reads τ_J = τ_m. The file's
  joint friction, the stops, gravity compensation and the disturbance act on the link side.

The sensor is read at the control sample t_k, before the controller's new command acts: τ_m is
the input held over the period that ends at t_k (u_{k−1}; 0 at t_0, nothing was commanded
before the run), q̈ the plant's acceleration at t_k under it (t_k⁻: where the command jumps, a
sampled sensor reads the torque just before). No noise or bias here (:mod:`ctkit.sensing` adds
them, one mechanism for every sensor).

Every plant driven by torque has one: ``RunContext.joint_torque_sensor`` (``None`` for a DC
motor, whose input is a voltage: its torque is the ``motor_torque`` signal). Both loops refresh
it from the true state at every sample before ``compute`` (one call, :meth:`JointTorqueSensor.
refresh`); the values are computed when read (a rigid joint with rotor inertia costs one ABA
then). A run with a series elastic actuator logs them as ``signals["joint_torque"]``,
``["motor_position"]`` and ``["motor_velocity"]`` ``(steps, nv)``, the values the controller
could read at each sample. In a batch each scenario's sensor reads its own row ``(nv,)`` of the
batch's (:attr:`JointTorqueSensor.batch`, whose methods return ``(B, nv)``), so a controller
computes in a batch what it computes alone.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ctkit._validation import FloatArray
from ctkit.exceptions import SimulationError
from ctkit.model import RobotModel
from ctkit.sim.elastic import ElasticJoints

if TYPE_CHECKING:
    from ctkit.sim.plant import Plant

__all__ = ["JointTorqueSensor", "Refresh", "transmitted_torque"]

Refresh = Callable[[int, float, FloatArray, FloatArray, FloatArray, FloatArray], None]
"""``refresh(k, t, q, v, x, u)``: the sensor at sample k from the true state and the last input."""


def transmitted_torque(
    u: FloatArray,
    v: FloatArray,
    a: FloatArray | None,
    inertia: FloatArray,
    damping: FloatArray,
) -> FloatArray:
    """τ_J = u − B q̈ − B_m q̇ [N·m] on rigid joints (``a`` ``None``: B = 0), any leading shape."""
    out = u - damping * v
    return np.asarray(out if a is None else out - inertia * a)


class JointTorqueSensor:
    """The joint torque sensor of one scenario's plant (or, :attr:`batch`, a batch's).

    Attributes:
        nv: the plant's velocity size.
        elastic: the elastic joints (a series elastic actuator's), or ``None``.
        inertia: B on the rigid joints ``(nv,)`` [kg·m²] (0 on the elastic ones).
        damping: B_m on the rigid joints ``(nv,)`` [N·m·s/rad] (0 on the elastic ones).
        logs: whether the run logs the values (a series elastic actuator's).
        batch: in a batch, the batch's sensor (methods ``(B, nv)``); ``None`` in a serial run.
        row: in a batch, this scenario's row of :attr:`batch`.
    """

    def __init__(
        self,
        plant: RobotModel,
        elastic: ElasticJoints | None = None,
        inertia: FloatArray | None = None,
        damping: FloatArray | None = None,
        *,
        logs: bool = False,
    ) -> None:
        """The sensor of ``plant`` (as simulated) with its actuator's rigid B, B_m and springs."""
        nv = plant.nv
        self.nv = nv
        self.elastic = elastic if elastic else None
        self.inertia: FloatArray = np.zeros(nv) if inertia is None else inertia
        self.damping: FloatArray = np.zeros(nv) if damping is None else damping
        self.logs = logs
        self.batch: JointTorqueSensor | None = None
        self.row = 0
        self._euclidean = plant.is_euclidean
        self._neutral = plant.neutral()
        self._difference = plant.unchecked.difference
        self._rigid_inertia = bool(np.any(self.inertia > 0.0))
        self._plant: Plant | None = None
        self._columns = slice(0, 0)
        self._acceleration_log: FloatArray | None = None
        self._sample: tuple[int, float, FloatArray, FloatArray, FloatArray, FloatArray] | None = (
            None
        )
        self._cache: dict[str, FloatArray] = {}

    # ------------------------------------------------------------------ the loops
    def attach(self, plant: Plant, steps: int) -> Refresh:
        """Bind the sensor to the loop's ``plant`` (one scenario's) and return its refresh.

        A logging sensor with rotor inertia on rigid joints logs q̈(t_k⁻) ``(steps, [B,] nv)``
        at every sample (the signals need it).
        """
        self._plant = plant
        if self.elastic is not None:
            for term, (a, b) in zip(plant.stateful, plant.state_columns, strict=True):
                if isinstance(term, ElasticJoints):
                    self._columns = slice(a, b)
        if self.logs and self._rigid_inertia:
            lead = plant.x0.shape[:-1]
            self._acceleration_log = np.zeros((steps, *lead, self.nv))
        return self.refresh

    @classmethod
    def of_batch(
        cls, sensors: Sequence[JointTorqueSensor | None], plant: Plant, steps: int
    ) -> tuple[JointTorqueSensor | None, Refresh | None]:
        """The batch's sensor over the scenarios' (each then reads its row), and its refresh.

        ``(None, None)`` when the scenarios have none (a DC motor's plant).
        """
        first = sensors[0]
        if first is None:
            return None, None
        whole = cls.__new__(cls)
        whole.__dict__.update(first.__dict__)
        whole._cache = {}
        whole._sample = None
        refresh = whole.attach(plant, steps)
        for b, sensor in enumerate(sensors):
            if sensor is not None:
                sensor.batch, sensor.row = whole, b
                if whole._acceleration_log is not None:
                    sensor._acceleration_log = whole._acceleration_log[:, b]
        return whole, refresh

    def refresh(
        self, k: int, t: float, q: FloatArray, v: FloatArray, x: FloatArray, u: FloatArray
    ) -> None:
        """Sample k at time ``t`` [s]: the true state (q, q̇, x) and the input held until now."""
        self._sample = (k, t, q, v, x, np.array(u))
        self._cache = {}
        if self._acceleration_log is not None:
            self._acceleration_log[k] = self._acceleration()

    # ------------------------------------------------------------------ the readings
    def joint_torque(self) -> FloatArray:
        """τ_s on elastic joints, the transmitted τ_J on rigid ones ``(nv,)`` [N·m]."""
        return self._read("joint_torque")

    def motor_position(self) -> FloatArray:
        """θ on elastic joints, the joint's coordinate on rigid ones ``(nv,)`` [rad]."""
        return self._read("motor_position")

    def motor_velocity(self) -> FloatArray:
        """θ̇ on elastic joints, q̇ on rigid ones ``(nv,)`` [rad/s]."""
        return self._read("motor_velocity")

    def _read(self, name: str) -> FloatArray:
        if self.batch is not None:
            return np.array(self.batch._read(name)[self.row])
        value = self._cache.get(name)
        if value is None:
            if self._sample is None:
                raise SimulationError(
                    "the joint torque sensor is read before the run's first sample (read it in "
                    "compute, not in prepare or reset)"
                )
            _, _, q, v, x, u = self._sample
            own = None if self.elastic is None else x[..., self._columns]
            self._cache = self.values(q, v, own, u, self._acceleration_or_none())
            value = self._cache[name]
        return np.array(value)

    def _acceleration(self) -> FloatArray:
        """q̈(t_k⁻) under the input held until t_k (one ABA of the plant)."""
        if self._plant is None or self._sample is None:
            raise SimulationError("the joint torque sensor is read outside a simulation loop")
        _, t, q, v, x, u = self._sample
        plant = self._plant
        torque = u if plant.input_torque is None else plant.input_torque(u)
        return np.asarray(plant.acceleration(t, q, v, torque, x))

    def _acceleration_or_none(self) -> FloatArray | None:
        if not self._rigid_inertia:
            return None
        if self._acceleration_log is not None and self._sample is not None:
            return np.asarray(self._acceleration_log[self._sample[0]])
        return self._acceleration()

    def values(
        self,
        q: FloatArray,
        v: FloatArray,
        own: FloatArray | None,
        u: FloatArray,
        a: FloatArray | None,
    ) -> dict[str, FloatArray]:
        """The three readings from the state, the input held and q̈ (``None``: no rotor inertia).

        ``own`` is the elastic joints' state columns (``None`` without); any leading shape (one
        sample, a batch, a run's samples).
        """
        torque = transmitted_torque(u, v, a, self.inertia, self.damping)
        position = q if self._euclidean else self._coordinates(q)
        velocity = v
        elastic = self.elastic
        if elastic is not None and own is not None:
            n, index = elastic.size, elastic.v_index
            spring = elastic.spring_torque(q, v, own)
            if elastic.whole:
                torque, position, velocity = spring, own[..., :n], own[..., n:]
            else:
                torque, position, velocity = torque.copy(), position.copy(), velocity.copy()
                torque[..., index] = spring
                position[..., index] = own[..., :n]
                velocity[..., index] = own[..., n:]
        return {
            "joint_torque": np.asarray(torque),
            "motor_position": np.asarray(position),
            "motor_velocity": np.asarray(velocity),
        }

    def _coordinates(self, q: FloatArray) -> FloatArray:
        """The joint coordinates θ with q = neutral ⊕ θ, for any leading shape of ``q``."""
        rows = q.reshape(-1, q.shape[-1])
        out = np.array([self._difference(self._neutral, row) for row in rows])
        return out.reshape(*q.shape[:-1], self.nv)

    def signals(
        self,
        q: FloatArray,
        v: FloatArray,
        u: FloatArray,
        states: FloatArray | None,
    ) -> dict[str, FloatArray]:
        """The readings at a run's samples ``(n, nv)``: what :meth:`refresh` gave at each.

        ``u`` is the applied input at the samples (the reading at sample k takes u_{k−1});
        ``states`` the elastic joints' logged states ``(n, 2 n_E)``.
        """
        n = q.shape[0]
        held = np.zeros_like(u)
        held[1:] = u[: n - 1]
        log = self._acceleration_log
        a = None if log is None else log[:n]
        return self.values(q, v, states, held, a)
