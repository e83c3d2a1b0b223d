"""The plant side of an actuator inside :func:`ctkit.simulate`: input, stepper and motor logs.

The arm's model gets the reflected inertia (:func:`ctkit.actuators.actuated_model`) and its
viscous friction the reflected damping N² B_m. The controller's command u, held over each control
period, then acts as follows:

* geared drive: u is the joint torque, τ = u;
* reduced-order DC motor: u is the voltage, τ = (N K_m / R) u − (N² K_m K_b / R) q̇, i.e. a
  constant torque over the period plus a back-EMF damping added to the friction, so the plain
  RK4 / Euler / adaptive steppers of ``simulate`` integrate it unchanged;
* full DC motor: u is the voltage and the armature currents are integrated with the arm,
  L di/dt = u − R i − N K_b q̇ and τ = N K_m i (see :meth:`ActuatedPlant.stepper`).

The constant part of the disturbance τ_D is a joint torque, so it is subtracted here, after the
voltage has become a torque.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ctkit._validation import FloatArray
from ctkit.actuators import Actuator, DCMotor, actuated_model, joint_actuation
from ctkit.exceptions import InvalidParameterError
from ctkit.model import RobotModel

Acceleration = Callable[[float, FloatArray, FloatArray, FloatArray], FloatArray]
Step = Callable[[float, FloatArray, FloatArray, FloatArray], tuple[FloatArray, FloatArray]]

SIGNAL_NAMES = ("motor_current", "motor_torque")


class ActuatedPlant:
    """An actuator bound to one simulated arm: its model, damping, input limit and logs.

    Attributes:
        actuator: the actuator model.
        params: its parameters in joint coordinates.
        model: the arm with the reflected inertia on the diagonal of M.
        damping: the viscous damping the actuator adds [N·m·s/rad], ``(nv,)``.
        is_motor: whether the input is a voltage (a DC motor).
        electrical: whether the armature currents are states (full DC model).
        current: the armature currents i [A] at the current sample (full model).
        logs: the motor signals per sample, by name (DC motors only).
    """

    def __init__(
        self,
        actuator: Actuator,
        plant: RobotModel,
        steps: int,
        controller_signals: tuple[str, ...],
    ) -> None:
        """Bind ``actuator`` to ``plant`` for a run of ``steps`` samples.

        Raises:
            ShapeError: a per-joint parameter does not fit the plant's ``nv``.
            InvalidParameterError: ``actuator`` is not an actuator, or the controller declares a
                signal of the same name as a motor signal.
        """
        nv = plant.nv
        self.actuator = actuator
        self.params = joint_actuation(actuator, nv)
        self.model = actuated_model(plant, actuator)
        self.is_motor = isinstance(actuator, DCMotor)
        self.electrical = isinstance(actuator, DCMotor) and actuator.order == "full"
        self.damping = self.params.reflected_damping + (
            self.params.back_emf_damping if self.is_motor and not self.electrical else 0.0
        )
        clash = sorted(set(controller_signals) & set(SIGNAL_NAMES)) if self.is_motor else []
        if clash:
            raise InvalidParameterError(
                "controller", clash, "its signal names clash with the DC motor's signals"
            )
        self.current = np.zeros(nv)
        self.logs = {name: np.zeros((steps, nv)) for name in SIGNAL_NAMES} if self.is_motor else {}

    def command_limit(self, torque_limit: FloatArray | None) -> FloatArray | None:
        """The saturation of the plant's input: the torque limit, or a DC motor's voltage limit.

        Raises:
            InvalidParameterError: a torque limit was given for a voltage-driven plant.
        """
        if not isinstance(self.actuator, DCMotor):
            return torque_limit
        if torque_limit is not None:
            raise InvalidParameterError(
                "torque_limit",
                torque_limit.tolist(),
                "a DC-motor plant is driven by voltage: give its limit as "
                "DCMotor(..., voltage_limit=...) instead",
            )
        return self.actuator.voltage_limits(self.model.nv)

    def record(self, k: int, u: FloatArray, v: FloatArray) -> None:
        """Log the armature current and the joint torque at sample ``k`` (DC motors only)."""
        if not self.is_motor:
            return
        p = self.params
        current = self.current if self.electrical else (u - p.back_emf * v) / p.resistance
        self.logs["motor_current"][k] = current
        self.logs["motor_torque"][k] = p.torque_per_amp * current

    def signals(self, count: int) -> dict[str, FloatArray]:
        """The motor logs of the first ``count`` samples, by name."""
        return {name: log[:count] for name, log in self.logs.items()}

    def stepper(
        self,
        base: Step,
        acceleration: Acceleration,
        integrator: str,
        dt: float,
        n_sub: int,
        tolerances: tuple[float, float],
        disturbance: FloatArray | None,
    ) -> Step:
        """The function advancing (q, v) over one control period under the held command u.

        Args:
            base: simulate's stepper of (q, v) under a constant net joint torque.
            acceleration: simulate's a(t, q, v, τ_net) (friction, disturbance functions, ABA).
            integrator: ``"rk4"``, ``"euler"`` or ``"adaptive"``.
            dt: the control period [s].
            n_sub: simulate's number of substeps per period.
            tolerances: ``(rtol, atol)`` of the adaptive integrator.
            disturbance: the constant τ_D [N·m], or ``None``.

        Without current states the command becomes the constant joint torque
        τ = ``torque_per_volt`` · u − τ_D and ``base`` integrates it. With them (full DC model):

        * ``"rk4"``: classical RK4 on (q, v, i) with substeps no longer than min(L/R), so that
          the electrical pole −R/L stays inside RK4's stability region;
        * ``"euler"``: semi-implicit Euler, v then q then the current by backward Euler,
          i ← (L i + h (u − N K_b v)) / (L + h R), stable for any step;
        * ``"adaptive"``: ``solve_ivp`` (DOP853) on (δ, v, i), which takes steps of order L/R.
        """
        p = self.params
        dist = np.zeros(self.model.nv) if disturbance is None else disturbance
        if not self.electrical:
            gain = p.torque_per_volt
            return lambda t, q, v, u: base(t, q, v, gain * u - dist)
        kt, ke, res, ind = p.torque_per_amp, p.back_emf, p.resistance, p.inductance
        plus = (lambda q, d: q + d) if self.model.is_euclidean else self.model.unchecked.integrate

        def current_rate(u: FloatArray, v: FloatArray, i: FloatArray) -> FloatArray:
            return (u - res * i - ke * v) / ind

        def euler(
            t: float, q: FloatArray, v: FloatArray, u: FloatArray
        ) -> tuple[FloatArray, FloatArray]:
            h, i = dt / n_sub, self.current
            for n in range(n_sub):
                v = v + h * acceleration(t + n * h, q, v, kt * i - dist)
                q = plus(q, h * v)
                i = (ind * i + h * (u - ke * v)) / (ind + h * res)
            self.current = i
            return q, v

        rk4_sub = max(n_sub, math.ceil(dt / float(np.min(ind / res)) - 1e-9))

        def rk4(
            t: float, q: FloatArray, v: FloatArray, u: FloatArray
        ) -> tuple[FloatArray, FloatArray]:
            h, i = dt / rk4_sub, self.current
            half, sixth = 0.5 * h, h / 6.0
            for n in range(rk4_sub):
                ts = t + n * h
                a1, di1 = acceleration(ts, q, v, kt * i - dist), current_rate(u, v, i)
                v2, i2 = v + half * a1, i + half * di1
                a2 = acceleration(ts + half, plus(q, half * v), v2, kt * i2 - dist)
                di2 = current_rate(u, v2, i2)
                v3, i3 = v + half * a2, i + half * di2
                a3 = acceleration(ts + half, plus(q, half * v2), v3, kt * i3 - dist)
                di3 = current_rate(u, v3, i3)
                v4, i4 = v + h * a3, i + h * di3
                a4 = acceleration(ts + h, plus(q, h * v3), v4, kt * i4 - dist)
                di4 = current_rate(u, v4, i4)
                q = plus(q, sixth * (v + 2.0 * (v2 + v3) + v4))
                v = v + sixth * (a1 + 2.0 * (a2 + a3) + a4)
                i = i + sixth * (di1 + 2.0 * (di2 + di3) + di4)
            self.current = i
            return q, v

        def adaptive(
            t: float, q: FloatArray, v: FloatArray, u: FloatArray
        ) -> tuple[FloatArray, FloatArray]:
            from scipy.integrate import solve_ivp

            nv = v.shape[0]

            def rhs(s: float, x: FloatArray) -> FloatArray:
                vs, i = x[nv : 2 * nv], x[2 * nv :]
                a = acceleration(s, plus(q, x[:nv]), vs, kt * i - dist)
                return np.concatenate((vs, a, current_rate(u, vs, i)))

            x0 = np.concatenate((np.zeros(nv), v, self.current))
            rtol, atol = tolerances
            sol = solve_ivp(rhs, (t, t + dt), x0, method="DOP853", rtol=rtol, atol=atol)
            if not sol.success:
                raise FloatingPointError(f"solve_ivp failed: {sol.message}")
            x = sol.y[:, -1]
            self.current = x[2 * nv :]
            return plus(q, x[:nv]), x[nv : 2 * nv]

        return {"euler": euler, "rk4": rk4, "adaptive": adaptive}[integrator]
