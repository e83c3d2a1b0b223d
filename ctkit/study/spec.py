"""`Study`: what a parameter study simulates, declared once and run anywhere.

A study names the robot (loaded by name, so that a Dask worker can load it too), the reference,
the duration, the scenarios (:mod:`ctkit.study.sweep`) and the controllers by name. Each
controller is a factory ``f(setup) -> Controller`` called per scenario with a
:class:`ScenarioSetup`: the nominal model, the plant and the outer-loop gains

    Kp = ωn²,    Kd = 2ζωn    (:func:`ctkit.gains.pd_gains`).

The loop as it runs on the bench (:mod:`ctkit.sensing`): ``sensors=``, ``delay=`` and
``friction=`` are study-wide, as :func:`ctkit.simulate` takes them; the command delay and the
encoders' bits may instead be swept per scenario (the ``delay`` and ``bits`` axes of
:data:`~ctkit.study.sweep.BENCH_PARAMETERS`). The noise of a study's sensors is seeded per
scenario (:func:`scenario_noise_seed`): scenario i draws its noise with the seed

    s_i = SeedSequence((s, i)).generate_state(1)[0]    (s: ``sensors.seed``),

independent streams fixed by the study seed and the scenario's index, so a batch, a worker
process, Dask and a resumed study all draw the same noise; ``common_noise=True`` gives every
scenario the stream of s itself instead (common random numbers, as one ``Sensors`` shared by a
batch: a sweep of delay or bits then compares like with like).

Built in: ``"exact CT"`` (computed torque on the plant itself: the payload known),
``"nominal CT"`` (computed torque on the nominal model: the payload unknown, approximate CT),
``"nominal CT-PID"`` (the same with integral action, :func:`ctkit.gains.pid_gains` at ωn, ζ, whose
integrator removes the constant part of the model error) and ``"nominal PD+gravity"`` (PD +
gravity on the nominal model, gains scaled by M_ii).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_vector, require_positive
from ctkit.controllers import ComputedTorque, Controller, PDGravity
from ctkit.exceptions import InvalidParameterError
from ctkit.gains import pd_gains, pid_gains
from ctkit.identification.estimate import average_inertia
from ctkit.model import RobotModel
from ctkit.robots import load_robot
from ctkit.sensing.encoders import bits_resolution
from ctkit.sensing.plan import plan_bench
from ctkit.sensing.sensors import Sensors, as_periods
from ctkit.sim.friction import FrictionOption, resolve_friction
from ctkit.sim.spec import resolve_torque_limit as torque_limit_for
from ctkit.study.fingerprint import describe
from ctkit.study.sweep import BENCH_PARAMETERS, Scenario, complete
from ctkit.trajectory import JointReference, Sinusoid

__all__ = [
    "DEFAULT_CONTROLLERS",
    "ControllerFactory",
    "ScenarioSetup",
    "Study",
    "exact_ct",
    "nominal_ct",
    "nominal_ct_pid",
    "scenario_noise_seed",
]


@dataclass(frozen=True)
class ScenarioSetup:
    """What a controller factory gets for one scenario.

    Attributes:
        nominal: the robot as loaded (the model a controller knows without the scenario's changes).
        plant: the simulated arm: the nominal one with the scenario's payload, scale, perturbation.
        kp: proportional gain Kp = ωn² ``(nv,)`` [1/s²].
        kd: derivative gain Kd = 2ζωn ``(nv,)`` [1/s].
        parameters: the scenario's complete parameters.
    """

    nominal: RobotModel
    plant: RobotModel
    kp: FloatArray
    kd: FloatArray
    parameters: Mapping[str, Any]


ControllerFactory = Callable[[ScenarioSetup], Controller]
"""A study's controller by name: a function from a scenario's setup to a new controller."""


def exact_ct(setup: ScenarioSetup) -> Controller:
    """Computed torque on the plant's own model (exact CT: τ = M(q) q̈_calc + N(q, q̇))."""
    return ComputedTorque(setup.plant, setup.kp, setup.kd)


def nominal_ct(setup: ScenarioSetup) -> Controller:
    """Computed torque on the nominal model (approximate CT: τ = M̂(q) q̈_calc + N̂(q, q̇))."""
    return ComputedTorque(setup.nominal, setup.kp, setup.kd)


def nominal_ct_pid(setup: ScenarioSetup) -> Controller:
    """Computed torque with a PID outer loop on the nominal model (poles of the PD pair and -ωn)."""
    p = setup.parameters
    gains = pid_gains(float(p["omega_n"]), float(p["zeta"]), dof=setup.nominal.nv)
    return ComputedTorque(setup.nominal, gains.kp, gains.kd, gains.ki)


def nominal_pd_gravity(setup: ScenarioSetup) -> Controller:
    """PD + gravity on the nominal model, τ = Kp e + Kd ė + ĝ(q), in torque units.

    The design's Kp = ωn², Kd = 2ζωn are scaled per joint by the nominal M_ii at the home pose,
    as an independent-joint design on J_i = M_ii would.
    """
    inertia = average_inertia(setup.nominal, setup.nominal.home()[None, :])
    return PDGravity(setup.nominal, inertia * setup.kp, inertia * setup.kd)


DEFAULT_CONTROLLERS: Mapping[str, ControllerFactory] = {
    "exact CT": exact_ct,
    "nominal CT": nominal_ct,
    "nominal CT-PID": nominal_ct_pid,
    "nominal PD+gravity": nominal_pd_gravity,
}
"""The controllers a :class:`Study` compares unless it names its own, by name."""


@dataclass(frozen=True)
class Study:
    """A declarative parameter study.

    Attributes:
        robot: the robot's registered name (:func:`ctkit.load_robot`).
        scenarios: the scenarios (:func:`~ctkit.study.grid`, :func:`~ctkit.study.random_sample`,
            or mappings of parameter names to values), completed with the defaults.
        duration: simulated time of every scenario [s].
        reference: the joint reference; by default a sinusoid of 0.1 rad at π rad/s about the
            robot's home configuration, phase-shifted by π/2 joint to joint.
        controllers: controller name -> factory; the scenarios' ``controller`` values name them.
        integrator: ``"euler"`` (semi-implicit) or ``"rk4"``.
        plant_dt: the longest plant step [s].
        torque_limit: the actuator saturation, as :func:`ctkit.simulate` takes it.
        initial_error: the initial position error e0 [rad], scalar or ``(nv,)``:
            q0 = q_d(0) − e0 (robots with nq == nv).
        max_state: a scenario stops as diverged when ‖(q, q̇)‖ exceeds this bound.
        batch_size: the most scenarios simulated in lockstep in one batch.
        friction: the plant's joint friction, as :func:`ctkit.simulate` takes it (``"file"``:
            the robot file's damping and friction).
        sensors: the sensors between plant and controller (:class:`ctkit.sensing.Sensors`),
            ``None``: ideal; its noise is seeded per scenario (see the module), and a scenario's
            ``bits`` (when not 0) sets its encoders' resolution.
        delay: the command's delay d [control periods] of every scenario (the ``delay`` axis
            instead sweeps it).
        common_noise: every scenario draws the noise of ``sensors.seed`` itself instead of its
            own seed (see the module).
    """

    robot: str
    scenarios: Sequence[Mapping[str, Any]]
    duration: float
    reference: JointReference | None = None
    controllers: Mapping[str, ControllerFactory] = field(
        default_factory=lambda: dict(DEFAULT_CONTROLLERS)
    )
    integrator: Literal["euler", "rk4"] = "euler"
    plant_dt: float = 1e-3
    torque_limit: float | ArrayLike | Literal["urdf"] | None = None
    initial_error: float | Sequence[float] = 0.0
    max_state: float = 1e4
    batch_size: int = 64
    friction: FrictionOption = "file"
    sensors: Sensors | None = None
    delay: int = 0
    common_noise: bool = False

    def __post_init__(self) -> None:
        """Complete and check the scenarios and settings, so that no bad value fails a batch.

        Raises:
            InvalidParameterError: no scenario; a scenario that is not a mapping, an unknown
                parameter or controller name, or a value out of its range (the message names the
                scenario: ``scenario 3: payload = -1.0: must be >= 0 [kg]``); a control period
                longer than the duration; a non-positive duration, ``plant_dt``, ``max_state`` or
                batch size; an unknown integrator; a factory that is not callable; a torque limit
                or initial error that does not fit the robot.
            ShapeError: ``initial_error`` or ``torque_limit`` of the wrong shape.
            RobotNotFoundError: ``robot`` is not a registered name.
        """
        if isinstance(self.scenarios, (str, bytes, Mapping)) or not isinstance(
            self.scenarios, Iterable
        ):
            raise InvalidParameterError(
                "scenarios", self.scenarios, "expected a list of scenarios (grid, random_sample)"
            )
        scenarios = [_scenario(index, s) for index, s in enumerate(self.scenarios)]
        if not scenarios:
            raise InvalidParameterError("scenarios", self.scenarios, "a study needs >= 1 scenario")
        scenarios = _with_bench_axes(scenarios)
        object.__setattr__(self, "scenarios", scenarios)
        require_positive(self.duration, "duration")
        for name, factory in self.controllers.items():
            if not callable(factory):
                raise InvalidParameterError(
                    f"controllers[{name!r}]", factory, "expected a factory f(setup) -> Controller"
                )
        for index, s in enumerate(scenarios):
            if s["controller"] not in self.controllers:
                hint = (
                    "; controllers= replaces the built-in ones: pass "
                    "{**DEFAULT_CONTROLLERS, ...} to keep them"
                    if s["controller"] in DEFAULT_CONTROLLERS
                    else ""
                )
                raise InvalidParameterError(
                    f"scenario {index}: controller",
                    s["controller"],
                    f"not one of the study's {sorted(self.controllers)}{hint}",
                )
            if float(s["dt"]) > self.duration:
                raise InvalidParameterError(
                    f"scenario {index}: dt",
                    s["dt"],
                    f"the control period must be <= the duration ({self.duration} s)",
                )
        require_positive(self.plant_dt, "plant_dt")
        require_positive(self.max_state, "max_state")
        if self.integrator not in ("euler", "rk4"):
            raise InvalidParameterError(
                "integrator", self.integrator, "expected 'euler' or 'rk4' (lockstep batches)"
            )
        if (
            isinstance(self.batch_size, (bool, np.bool_))
            or not isinstance(self.batch_size, (int, np.integer))
            or self.batch_size < 1
        ):
            raise InvalidParameterError("batch_size", self.batch_size, "must be a positive integer")
        object.__setattr__(self, "batch_size", int(self.batch_size))
        robot = nominal_robot(self.robot)
        self.initial_position(robot)
        torque_limit_for(self.torque_limit, robot)
        self._check_bench(robot)

    def _check_bench(self, robot: RobotModel) -> None:
        """Check ``friction``, ``sensors``, ``delay`` and the bench axes against the robot."""
        resolve_friction(self.friction, robot, float(self.scenarios[0]["dt"]), 1)
        if self.sensors is not None and not isinstance(self.sensors, Sensors):
            raise InvalidParameterError(
                "sensors", self.sensors, "expected a ctkit.sensing.Sensors(...) or None (ideal)"
            )
        object.__setattr__(self, "delay", as_periods(self.delay, "delay"))
        if not isinstance(self.common_noise, (bool, np.bool_)):
            raise InvalidParameterError("common_noise", self.common_noise, "expected True or False")
        swept = self.scenarios[0]
        if "delay" in swept and self.delay:
            raise InvalidParameterError(
                "delay",
                self.delay,
                "the scenarios sweep the delay (their delay axis): give it study-wide or as an "
                "axis, not both",
            )
        resolution = self.sensors is not None and bool(np.any(self.sensors.resolution))
        if resolution and any(int(s.get("bits", 0)) for s in self.scenarios):
            raise InvalidParameterError(
                "sensors",
                self.sensors,
                "the scenarios set their encoders' bits (the bits axis): give the encoders' "
                "resolution in sensors= or as the bits axis, not both",
            )
        # the sensors' per-joint sizes, and angle sensing on this robot (nq == nv)
        plan_bench(self.sensors, self.delay, robot.nv, 1, robot.is_euclidean)
        bits = max(int(s.get("bits", 0)) for s in self.scenarios)
        if bits:
            plan_bench(Sensors(bits=bits), 0, robot.nv, 1, robot.is_euclidean)

    def scenario_delay(self, index: int) -> int:
        """Scenario ``index``'s command delay [control periods]: its ``delay``, or the study's."""
        return int(self.scenarios[index].get("delay", self.delay))

    def scenario_sensors(self, index: int) -> Sensors | None:
        """Scenario ``index``'s sensors: the study's, its ``bits``, its noise seed (the module).

        ``None`` when the study has no sensors and the scenario no encoder bits (ideal).
        """
        bits = int(self.scenarios[index].get("bits", 0))
        sensors = self.sensors
        if sensors is None and not bits:
            return None
        base = Sensors() if sensors is None else sensors
        seed = base.seed
        if base.noisy and not self.common_noise:
            seed = scenario_noise_seed(base.seed, index)
        if not bits and seed == base.seed:
            return base  # (shared by the scenarios it fits: one noise stream, drawn once)
        return _rebuilt(base, bits_resolution(bits) if bits else base.resolution, seed)

    def initial_position(self, robot: RobotModel) -> FloatArray | None:
        """q0 = q_d(0) − e0, or ``None`` when the initial error is zero (start on the reference).

        Raises:
            InvalidParameterError: e0 is not finite, or non-zero on a robot with nq != nv.
            ShapeError: e0 is neither a scalar nor ``(nv,)``.
        """
        error = as_vector(self.initial_error, robot.nv, "initial_error")
        if not np.any(error != 0.0):
            return None
        if not robot.is_euclidean:
            raise InvalidParameterError(
                "initial_error", self.initial_error, f"needs nq == nv; {robot.name} has not"
            )
        return self.default_reference(robot).sample(0.0).q - error

    def fingerprint(self) -> str:
        """A hash of the study's declaration, to recognise the batches it saved.

        It covers the robot's name, the scenarios, the duration, the settings, the reference (its
        class and attributes) and each controller by name and by a description of its factory
        (:func:`ctkit.study.fingerprint.describe`): a function's code, defaults, closure values
        and the module-level data it reads; a ``functools.partial``'s function and arguments; a
        callable instance's ``__call__`` and attributes. It does not cover the robot's files, the
        code of library classes and functions a factory calls (ctkit's controllers), nor the
        versions of ctkit, Pinocchio and Python: after changing those, use a new directory.

        The bench's options (``friction``, ``sensors`` with its seed, ``delay``,
        ``common_noise``) are covered when they differ from their defaults, and the ``delay``
        and ``bits`` axes as the scenarios' parameters: a study without them has the
        fingerprint it had before they existed, and resumes its directories.
        """
        description = {
            "robot": self.robot,
            "scenarios": self.scenarios,
            "duration": self.duration,
            "reference": describe(self.reference),
            "controllers": {name: describe(f) for name, f in sorted(self.controllers.items())},
            "integrator": self.integrator,
            "plant_dt": self.plant_dt,
            "torque_limit": describe(self.torque_limit),
            "initial_error": describe(np.asarray(self.initial_error, dtype=np.float64)),
            "max_state": self.max_state,
            "batch_size": self.batch_size,
        }
        bench: dict[str, Any] = {
            "friction": describe(self.friction),
            "sensors": None if self.sensors is None else _describe_sensors(self.sensors),
            "delay": self.delay,
            "common_noise": bool(self.common_noise),
        }
        defaults: dict[str, Any] = {
            "friction": "file",
            "sensors": None,
            "delay": 0,
            "common_noise": False,
        }
        description.update({k: v for k, v in bench.items() if v != defaults[k]})
        text = json.dumps(description, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def batches(self) -> list[list[int]]:
        """The scenario indices of each batch: scenarios sharing ``dt``, in chunks of batch_size."""
        by_period: dict[float, list[int]] = {}
        for index, s in enumerate(self.scenarios):
            by_period.setdefault(float(s["dt"]), []).append(index)
        size = self.batch_size
        return [
            members[start : start + size]
            for members in by_period.values()
            for start in range(0, len(members), size)
        ]

    def default_reference(self, robot: RobotModel) -> JointReference:
        """The study's reference for ``robot`` (``reference``, or the default sinusoid)."""
        if self.reference is not None:
            return self.reference
        phase = 0.5 * math.pi * np.arange(robot.nv)
        return Sinusoid(0.1, math.pi, phase=phase, offset=robot.home())


def scenario_noise_seed(seed: int, index: int) -> int:
    """The noise seed of a study's scenario ``index``: SeedSequence((seed, index)) [0] (uint32).

    Args:
        seed: the study's sensors' seed (an integer >= 0).
        index: the scenario's index in the study (>= 0).
    """
    return int(np.random.SeedSequence((int(seed), int(index))).generate_state(1)[0])


_SENSOR_FIELDS = (
    "resolution",
    "position_noise",
    "position_bias",
    "velocity",
    "velocity_noise",
    "velocity_bias",
    "measurement_delay",
    "force_noise",
    "force_bias",
    "torque_noise",
    "torque_bias",
    "seed",
)  # what a Sensors is made of (its constructor's arguments, the resolution on the joint)


def _rebuilt(sensors: Sensors, resolution: FloatArray, seed: int) -> Sensors:
    """A copy of ``sensors`` with another joint resolution [rad] and noise seed."""
    given = {name: getattr(sensors, name) for name in _SENSOR_FIELDS}
    given.update(resolution=resolution, seed=seed)
    return Sensors(**given)


def _describe_sensors(sensors: Sensors) -> Any:
    """The fingerprint's description of a study's sensors (without their cached noise)."""
    return {name: describe(getattr(sensors, name)) for name in _SENSOR_FIELDS}


def _with_bench_axes(scenarios: list[Scenario]) -> list[Scenario]:
    """Every scenario with the bench parameters any of them states (at their defaults there)."""
    axes = [name for name in BENCH_PARAMETERS if any(name in s for s in scenarios)]
    if not axes:
        return scenarios
    return [complete({**{name: BENCH_PARAMETERS[name] for name in axes}, **s}) for s in scenarios]


@lru_cache(maxsize=8)
def nominal_robot(name: str) -> RobotModel:
    """The robot as loaded, once per process (workers reuse it across batches)."""
    return load_robot(name)


def _scenario(index: int, scenario: Any) -> Scenario:
    """The completed scenario; its errors name its index (``scenario 3: payload = ...``)."""
    try:
        return complete(scenario)
    except InvalidParameterError as exc:
        where = f"scenario {index}"
        name = where if exc.parameter == "scenario" else f"{where}: {exc.parameter}"
        raise InvalidParameterError(name, exc.value, exc.requirement) from None


def plant_for(
    nominal: RobotModel, scenario: Mapping[str, Any], cache: dict[tuple[float, ...], RobotModel]
) -> RobotModel:
    """The scenario's plant: payload, inertia scale and perturbation applied to the nominal model.

    Equal settings give the same object (from ``cache``), so that the batch pools them.
    """
    key = (
        float(scenario["payload"]),
        float(scenario["inertia_scale"]),
        float(scenario["perturbation"]),
        float(scenario["seed"]) if float(scenario["perturbation"]) > 0 else 0.0,
    )
    if key not in cache:
        plant = nominal
        payload, scale, perturbation, seed = key
        if scale != 1.0:
            plant = plant.scaled(scale)
        if perturbation > 0.0:
            plant = plant.perturbed(perturbation, int(seed))
        if payload > 0.0:
            plant = plant.with_payload(payload)
        cache[key] = plant
    return cache[key]


def setup_for(nominal: RobotModel, plant: RobotModel, scenario: Mapping[str, Any]) -> ScenarioSetup:
    """The factory input of one scenario: models and the PD gains from ωn and ζ."""
    gains = pd_gains(float(scenario["omega_n"]), float(scenario["zeta"]), dof=nominal.nv)
    return ScenarioSetup(nominal, plant, gains.kp, gains.kd, scenario)
