"""The compiled closed loop: the computed-torque family at C++ speed, chosen automatically.

:func:`ctkit.simulate` and :func:`ctkit.simulate_batch` hand a run to the compiled kernel
(the ``ctkit-kernel`` extension, ``kernel/`` in the source tree) when every part of it is one the
kernel implements, and run the Python loop otherwise; the result is the same to round-off (the
tests hold the two paths to 1e-12), so the choice is invisible but for the time it takes.

The kernel implements

* controllers: the CT-like family of :mod:`ctkit.controllers.computed_torque` —
  :class:`~ctkit.controllers.ComputedTorque` (on the nominal model or an estimated
  :class:`~ctkit.RobotModel`, or a :class:`~ctkit.ModelEstimate` with any factors α_M, α_C,
  α_g, each term scaled as the estimate scales it), :class:`CTLike`'s
  inertia and nonlinear choices, PD/PID with either anti-windup, PD + gravity, independent-joint
  PID with its own saturation, feedforward + PD, the independent-joint feedforward, decoupled
  CT with or without its estimator — as their exact classes (a subclass may change the law:
  Python), with the observers :class:`~ctkit.controllers.DisturbanceEstimator` and
  :class:`~ctkit.controllers.MomentumObserver` (on its own model, any factors of a
  :class:`~ctkit.ModelEstimate`; compensating or only logged; their signals ``w_hat`` and
  ``tau_d_hat``: :mod:`ctkit.sim.compiled_observers`);
* the plant: ABA, the joint friction (viscous and regularised Coulomb,
  :class:`~ctkit.sim.friction.JointFriction`, the robot file's by default), the joint stops
  (:class:`~ctkit.sim.plant.JointStops`, ``joint_limits="urdf"``, with their signal
  ``limit_violation``), the gravity compensation of the file's ``gravcomp`` bodies
  (:class:`~ctkit.sim.plant.GravityCompensation`), the actuators
  :class:`~ctkit.actuators.GearedDrive` (N² J_m on M's diagonal, N² B_m in the friction) and
  :class:`~ctkit.actuators.DCMotor` (the reduced model's input gain N K_m / R; the full model's
  armature currents as state, :class:`~ctkit.sim.plant.Motor`, with their signals
  ``motor_current``, ``motor_torque``, ``motor_voltage`` and ``motor_voltage_cmd``, RK4 substeps
  no longer than L/R and Euler's implicit update of the currents) and
  :class:`~ctkit.actuators.SeriesElasticActuator` (the motors' state (θ, θ̇),
  :class:`~ctkit.sim.elastic.ElasticJoints`, Euler's symplectic update, the signals
  ``joint_torque``, ``motor_position`` and ``motor_velocity``; to round-off, as the Python term
  forms the springs' force as a matrix product; not one whose rigid joints have rotor inertia),
  each term's force added in the order of :attr:`~ctkit.sim.spec.RunSpec.terms` as its
  ``apply`` computes it, a constant
  disturbance (per scenario in a batch), a tabulated one
  (:class:`~ctkit.sim.disturbance.TabulatedDisturbance`, at every stage's time), the torque
  limit, continuous and other non-Euclidean
  joints (q ⊕ δ by Pinocchio's ``integrate``);
* integrators: semi-implicit Euler and RK4, with substeps; the zero-order hold;
* the sensing and delay of :mod:`ctkit.sensing` (``sensors=``, ``delay=``): the encoders'
  quantisation, the angle and velocity noise (the run's pre-drawn stream, the same numbers as
  the Python loop's) and bias, the measured velocity or the estimators
  :class:`~ctkit.sensing.BackwardDifference`, :class:`~ctkit.sensing.LowPassDifference` and
  :class:`~ctkit.sensing.AlphaBetaTracker` (their exact classes), the measurement delay and the
  command delay, each computed as :class:`~ctkit.sensing.bench.BenchLoop` computes it, bit for
  bit, and the joint torque sensors' reading with its bias and noise (the springs' τ_s, the
  rigid joints' τ_J = u − B_m q̇); the signals ``q_measured``, ``v_measured`` and
  ``joint_torque_measured``;
* the logs ``q``, ``v``, ``tau``, ``tau_cmd`` and the signals ``integral_error`` and ``a_cmd``,
  divergence with the run so far, a controller's non-finite command refused (before the torque
  limit) and named, Ctrl-C with the samples so far;
* the sliding-mode family (:class:`~ctkit.controllers.SlidingMode`, every switching function
  and boundary layer, any term-scaled :class:`~ctkit.ModelEstimate`, as its exact class): its
  law :class:`~ctkit.controllers.sliding_mode.SlidingLaw`, its signal ``s``;
* Slotine–Li adaptive control (:class:`~ctkit.controllers.SlotineLiAdaptive` on any parameter
  set, with or without the projection of the masses and the zero-order hold correction, as its
  exact class): its law :class:`~ctkit.controllers.adaptive.AdaptiveLaw` (the regressor by
  Pinocchio's ``computeJointTorqueRegressor``; the correction's M̂ = M(q; π̂) as Σ J_iᵀ I_i(π̂) J_i
  over the body Jacobians, its Cholesky factor and solves, to round-off), its signals ``phi_hat``
  and ``r``;
* the joint torque loop (:class:`~ctkit.controllers.JointTorqueLoop`, as its exact class) around
  any joint-space law above or below, and :class:`~ctkit.controllers.ElasticJointCT` (the loop
  around the rigid CT with the motors' dynamics fed forward from its table): their law
  :class:`~ctkit.controllers.torque_loop.TorqueLoopLaw`, a stage after the wrapped law's τ_d
  (:mod:`ctkit.sim.compiled_torque_loop`), the joint torque sensors' reading τ_s and θ̇ of the
  elastic joints at each sample (with their bias and noise), the signals ``desired_torque``,
  ``torque_error`` and ``motor_reference``;
* the voltage drive (:class:`~ctkit.controllers.VoltageDrive`, as its exact class) around any
  joint-space law above: its law :class:`~ctkit.controllers.voltage_drive.DriveLaw`, a stage
  after the inner law's clipped torque request, V = R τ_cmd/(N K_m) + K_b N ṽ, the inner law
  advanced on the torque the applied voltage stands for (:mod:`ctkit.sim.compiled_drive`), the
  signal ``torque_request``;
* the contact plane (:class:`~ctkit.taskspace.contact.ContactPlane`, the plant term
  :class:`~ctkit.sim.terms.ContactForce`: normal force, regularised Coulomb friction, the point's
  offset), J_pᵀ F at every plant stage, its logs ``contact_force`` and ``penetration`` and the
  logged τ_D, and the force sensor's reading with its bias and seeded noise
  (``force_measured``), to round-off (:mod:`ctkit.sim.compiled_contact`); the force-sensing
  joint-space laws :class:`~ctkit.controllers.DirectForceControl` and
  :class:`~ctkit.controllers.JointImpedance` (:data:`~ctkit.sim.compiled_contact.ForceLaw`);
* the task-space family (:mod:`ctkit.sim.compiled_task`):
  :class:`~ctkit.controllers.CartesianComputedTorque` (every task, inverse and formulation, the
  null-space posture), :class:`~ctkit.controllers.CartesianImpedance` (with or without M_d) and
  :class:`~ctkit.controllers.HybridForceMotion`, as their exact classes on a
  :class:`~ctkit.RobotModel`: their law :class:`~ctkit.controllers.task_feedback.TaskLaw` (the
  Cartesian reference sampled into tables at the control instants), their signals, to the
  round-off of the SVD and the matrix products; a joint law on an inverse-kinematics reference;

Everything else runs in Python: a controller of the user's own (or a subclass, or one whose
methods were replaced: :func:`unsupported_reason` names it), an observer of the user's own class,
a disturbance function (named by :func:`unsupported_reason`, with the table that takes its place
when it depends on time only; with or without a contact), a series elastic actuator with rotor
inertia on a rigid joint, a torque loop around a controller the kernel does not compute (or inside
another torque loop), a voltage drive around a torque loop, another drive or a task-space law (or
inside a torque loop), a plant term of the user's own (or a subclass of ctkit's), a velocity
estimator of the user's own class, the adaptive integrator, a per-sample callback. A batch uses
the kernel when all its scenarios can.

:func:`engine` forces a path (for tests and benchmarks); the environment variable
``CTKIT_ENGINE`` (``auto``, ``python`` or ``compiled``) sets the default. :func:`kernel_status`
says whether the kernel is there; when it is not (no compiler at install, or built against
another Pinocchio), the first run that could have used it warns once with a
:class:`~ctkit.exceptions.KernelUnavailableWarning`.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import os
import types
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, TypedDict

import numpy as np
import pinocchio as pin

from ctkit._validation import FloatArray
from ctkit.controllers import computed_torque as ct
from ctkit.controllers.adaptive import AdaptiveLaw, SlotineLiAdaptive, adaptive_law_reason
from ctkit.controllers.direct_force import DirectForceControl
from ctkit.controllers.impedance import JointImpedance
from ctkit.controllers.sliding_mode import SlidingLaw, SlidingMode, sliding_law_reason
from ctkit.controllers.task_feedback import PostureTaskController, TaskLaw, task_law_reason
from ctkit.controllers.torque_loop import JointTorqueLoop, TorqueLoopLaw, torque_loop_reason
from ctkit.controllers.voltage_drive import DriveLaw, VoltageDrive, voltage_drive_reason
from ctkit.exceptions import InvalidParameterError, KernelUnavailableWarning
from ctkit.sensing.estimators import AlphaBetaTracker, BackwardDifference, LowPassDifference
from ctkit.sensing.plan import BenchPlan
from ctkit.sensing.readings import Channel, MeasuredJointTorqueSensor
from ctkit.sim import (
    compiled_contact,
    compiled_drive,
    compiled_observers,
    compiled_task,
    engine_log,
)
from ctkit.sim import compiled_torque_loop as torque_loop
from ctkit.sim.elastic import ElasticJoints
from ctkit.sim.logs import Trace
from ctkit.sim.plant import GravityCompensation, JointStops, Motor
from ctkit.sim.progress import ProgressBar
from ctkit.sim.spec import RunSpec, check_substeps
from ctkit.sim.terms import Batch, stack_terms

if TYPE_CHECKING:  # the extension's stub (kernel/src/ctkit_kernel/_core.pyi): mypy checks the
    # scenario's fields and the module's functions against it
    from ctkit_kernel import _core

__all__ = [
    "ENGINES",
    "KERNEL",
    "Engine",
    "InnerLaw",
    "KernelLaw",
    "KernelLogs",
    "KernelRun",
    "KernelStatus",
    "bench_reason",
    "current_engine",
    "elastic_of",
    "engine",
    "fill_scenario",
    "inner_law",
    "kernel_status",
    "law_reason",
    "motor_of",
    "plan",
    "scenario_fields",
    "select",
    "torque_reading",
    "unsupported_reason",
]

Engine = Literal["auto", "python", "compiled"]
ENGINES: tuple[Engine, ...] = ("auto", "python", "compiled")
KERNEL = ct.LawPath(
    "the compiled kernel",
    ct.FAMILY,
    scaled_estimate=True,
    torque_limit=True,
    observers=True,
    term_scaled=True,
)
"""What the kernel computes of the CT-like law (the gate
:func:`~ctkit.controllers.computed_torque.plain_law_reason` holds controllers against it)."""
_INTERFACE = 6
"""The kernel INTERFACE (its Scenario fields) this module fills; another build is not used."""


_FORCE_CONTROLLERS = DirectForceControl | JointImpedance  # (their laws: compiled_contact)

_ENGINE: contextvars.ContextVar[Engine | None] = contextvars.ContextVar(
    "ctkit_engine", default=None
)


def current_engine() -> Engine:
    """The path runs take now: :func:`engine`'s, else ``CTKIT_ENGINE``'s, else ``"auto"``."""
    chosen = _ENGINE.get()
    if chosen is not None:
        return chosen
    value = os.environ.get("CTKIT_ENGINE", "auto").strip().lower()
    for mode in ENGINES:
        if value == mode:
            return mode
    return "auto"


@contextlib.contextmanager
def engine(mode: Engine) -> Iterator[None]:
    """Run the simulations inside the ``with`` block on one path.

    Args:
        mode: ``"auto"`` (the kernel where it applies), ``"python"`` (never the kernel) or
            ``"compiled"`` (the kernel, and an error for a run it cannot take).

    Raises:
        InvalidParameterError: an unknown mode; or, with ``"compiled"``, on entry when the kernel
            is not available (the message says why).
    """
    if mode not in ENGINES:
        raise InvalidParameterError("engine", mode, f"expected one of {ENGINES}")
    if mode == "compiled":
        status = kernel_status()
        if not status.available:
            raise InvalidParameterError("engine", mode, status.reason)
    token = _ENGINE.set(mode)
    try:
        yield
    finally:
        _ENGINE.reset(token)


@dataclass(frozen=True)
class KernelStatus:
    """Whether the compiled kernel can run here.

    Attributes:
        available: the extension imported and matches this Pinocchio.
        reason: why it is not available (empty when it is).
        pinocchio_version: the Pinocchio it was built against (empty when it did not import).
    """

    available: bool
    reason: str
    pinocchio_version: str = ""


_STATUS: list[tuple[KernelStatus, types.ModuleType | None]] = []
_WARNED: list[bool] = []


def _load() -> tuple[KernelStatus, types.ModuleType | None]:
    if _STATUS:
        return _STATUS[0]
    fix = "reinstall it with `make kernel` (needs a C++ compiler) or run `make demo` again"
    try:
        import ctkit_kernel._core as core
    except ImportError as exc:
        entry: tuple[KernelStatus, types.ModuleType | None] = (
            KernelStatus(False, f"the ctkit-kernel extension is not installed ({exc}); {fix}"),
            None,
        )
    else:
        built = str(core.PINOCCHIO_VERSION)
        interface = int(getattr(core, "INTERFACE", 1))
        if interface != _INTERFACE:
            entry = (
                KernelStatus(
                    False,
                    f"ctkit-kernel has interface {interface}, this ctkit fills interface "
                    f"{_INTERFACE} (the kernel was built from another ctkit); {fix}",
                    built,
                ),
                None,
            )
        elif built != pin.__version__:
            entry = (
                KernelStatus(
                    False,
                    f"ctkit-kernel was built against Pinocchio {built}, this is "
                    f"{pin.__version__}; {fix}",
                    built,
                ),
                None,
            )
        elif core.model_sizes(sample := pin.buildSampleModelManipulator()) != (
            sample.nq,
            sample.nv,
        ):  # (a model whose sizes the kernel must read as Pinocchio does)
            entry = (
                KernelStatus(
                    False,
                    "ctkit-kernel reads another layout of pinocchio.Model than this Pinocchio's "
                    f"(a build of {built} other than the one installed); {fix}",
                    built,
                ),
                None,
            )
        elif not hasattr(core, "NONFINITE"):  # (built from an older source tree)
            entry = (
                KernelStatus(
                    False,
                    "ctkit-kernel is older than this ctkit (it does not refuse a non-finite "
                    f"command before the torque limit); {fix}",
                    built,
                ),
                None,
            )
        else:
            entry = (KernelStatus(True, "", built), core)
    _STATUS.append(entry)
    return entry


def kernel_status() -> KernelStatus:
    """Whether the compiled kernel is installed and built for this Pinocchio."""
    return _load()[0]


InnerLaw = ct.CTLaw | SlidingLaw | AdaptiveLaw | compiled_contact.ForceLaw | TaskLaw
"""A law the kernel computes τ_d of: the CT-like family's, sliding mode's, Slotine–Li's, a force
law's (:mod:`ctkit.sim.compiled_contact`) or a task law's (:mod:`ctkit.sim.compiled_task`)."""
KernelLaw = InnerLaw | TorqueLoopLaw | DriveLaw
"""A law the kernel computes: an inner law, or a joint torque loop or a voltage drive around one
(not a task law's: :func:`law_reason`)."""


def inner_law(law: KernelLaw) -> InnerLaw:
    """The law whose τ_d the kernel computes (a stage's wrapped law, else ``law``)."""
    inner = law.inner if isinstance(law, TorqueLoopLaw | DriveLaw) else law
    if not isinstance(
        inner, ct.CTLaw | SlidingLaw | AdaptiveLaw | compiled_contact.ForceLaw | TaskLaw
    ):  # (the gates refuse others)
        raise InvalidParameterError("law", type(inner).__name__, "not a law the kernel computes")
    return inner


def law_reason(controller: object) -> str | None:
    """Why the kernel does not compute ``controller``'s law (``None``: it does), by its family."""
    if isinstance(controller, JointTorqueLoop):  # (a stage after the wrapped law's τ_d)
        return torque_loop_reason(controller, KERNEL.name, _loop_inner_reason)
    if isinstance(controller, VoltageDrive):  # (a stage after the inner law's τ_cmd)
        return voltage_drive_reason(controller, KERNEL.name, _drive_inner_reason)
    if isinstance(controller, SlidingMode):
        return sliding_law_reason(controller, KERNEL.name)
    if isinstance(controller, SlotineLiAdaptive):
        return adaptive_law_reason(controller, KERNEL.name)
    if isinstance(controller, _FORCE_CONTROLLERS):
        return compiled_contact.force_law_reason(controller, KERNEL.name)
    if isinstance(controller, PostureTaskController):
        return task_law_reason(controller, KERNEL.name)
    return ct.plain_law_reason(controller, KERNEL)


def _loop_inner_reason(controller: object) -> str | None:
    """:func:`law_reason` of a torque loop's wrapped controller: not a voltage drive."""
    if isinstance(controller, VoltageDrive):
        return "a voltage drive inside a joint torque loop (nested stages run in Python)"
    return law_reason(controller)


def _drive_inner_reason(controller: object) -> str | None:
    """:func:`law_reason` of a voltage drive's inner controller: a joint-space law."""
    if isinstance(controller, PostureTaskController):
        return "a task-space law inside a voltage drive (it runs in Python)"
    return law_reason(controller)


def unsupported_reason(spec: RunSpec) -> str | None:
    """Why the kernel cannot run ``spec`` (``None``: it can), for one scenario."""
    reason = law_reason(spec.controller)
    if reason is not None:
        return reason
    controller = compiled_drive.inner_controller(spec.controller)
    if not isinstance(
        controller,
        ct.CTLike | SlidingMode | SlotineLiAdaptive | _FORCE_CONTROLLERS | PostureTaskController,
    ):  # (unreachable: the gates admit these)
        return f"a {type(controller).__name__} controller"
    euclidean = not isinstance(controller, PostureTaskController) and controller.law().euclidean
    if spec.plant.nq != spec.plant.nv and euclidean:
        return "a model-free controller (e = q_d − q) on joints with nq != nv"
    reason = compiled_observers.disturbance_reason(spec)  # (a user's function: named)
    if reason is not None:
        return reason
    for term in spec.terms:  # (every plant term says whether the kernel implements it)
        reason = term.kernel_support()
        if reason is not None:
            return reason
    if spec.integrator not in ("euler", "rk4"):
        return f"the {spec.integrator} integrator"
    reason = compiled_task.task_run_reason(spec)  # (a joint law on an IK reference: as any)
    if reason is not None:
        return reason
    if spec.steps < 2:
        return "a run of one sample"
    if spec.bench is not None and (reason := bench_reason(spec.bench)) is not None:
        return reason
    return torque_loop.torque_sensor_reason(spec)


class KernelLogs:
    """The logs the kernel writes for one scenario, each its own ``(steps, n)`` array.

    Attributes:
        q: configurations ``(steps, nq)`` [rad].
        v: velocities ``(steps, nv)`` [rad/s].
        error: the tracking error q_ref ⊖ q on the plant ``(steps, nv)`` [rad].
        tau_cmd: the commanded torque ``(steps, nv)`` [N·m].
        tau: the applied torque (the same array as ``tau_cmd`` without saturation).
        disturbance: τ_D at the samples ``(steps, nv)`` [N·m] (its constant part).
        signals: ``integral_error`` ε [rad·s] and ``a_cmd`` q̈_calc ``(steps, nv)`` each.
        states: the plant terms' states by name (a full DC motor's ``motor_current`` [A]).
    """

    def __init__(
        self, spec: RunSpec, measured: bool = False, torque: bool = False, force: bool = False
    ) -> None:
        """Allocate the logs of ``spec``'s run.

        ``q_measured`` and ``v_measured`` too with sensing, or when ``measured`` (a batch of
        which some scenario senses logs them for every scenario); ``joint_torque_measured``
        with a noisy joint torque reading, or when ``torque`` (zeros for a scenario of a batch
        without one, as the lockstep loop logs it); a contact's logs
        (:class:`~ctkit.sim.compiled_contact.ContactLogs`, ``force_measured`` with a noisy force
        reading or when ``force``).
        """
        steps, nq, nv = spec.steps, spec.plant.nq, spec.plant.nv
        self.spec = spec
        self.q: FloatArray = np.empty((steps, nq))
        self.v: FloatArray = np.empty((steps, nv))
        self.error: FloatArray = np.empty((steps, nv))
        self.tau_cmd: FloatArray = np.empty((steps, nv))
        delayed = spec.bench is not None and spec.bench.delay > 0  # (tau: u_{k-d}, applied)
        self.tau: FloatArray = (
            np.empty((steps, nv)) if spec.limit is not None or delayed else self.tau_cmd
        )
        self.disturbance: FloatArray = np.zeros((steps, nv))
        constant = spec.constant_disturbance
        if constant is not None and np.any(constant):
            self.disturbance[:] = constant
        table = compiled_observers.tabulated(spec)  # (τ_D(t_k), as the Python loop logs it)
        if table is not None:
            self.disturbance[:] = table.at(spec.t)
        # the kernel's two signal logs: ε and q̈_calc of a CT-like law, s of sliding mode and r
        # of Slotine–Li (which leave the first, their zero integrator, to a log of their own),
        # and Slotine–Li's φ̂ (steps, p)
        controller = compiled_drive.inner_controller(spec.controller)
        self.signals: dict[str, FloatArray] = {}
        self.phi_hat: FloatArray | None = None
        self.task_log = compiled_task.task_log(spec)  # (a task law's signals, its own log)
        self.slots: tuple[FloatArray, FloatArray]
        forces = compiled_contact.force_law_logs(controller, steps, nv)
        self.force_logs = forces  # (a force law's signals)
        if forces is not None:
            self.signals = forces
        if self.task_log is not None or forces is not None:
            self.slots = (np.empty((steps, nv)), np.empty((steps, nv)))
        elif isinstance(controller, SlidingMode | SlotineLiAdaptive):
            name = "s" if isinstance(controller, SlidingMode) else "r"
            if isinstance(controller, SlotineLiAdaptive):
                self.phi_hat = self.signals["phi_hat"] = np.empty((steps, controller.phi0.size))
            self.signals[name] = np.empty((steps, nv))
            self.slots = (np.empty((steps, nv)), self.signals[name])
        else:
            self.signals = {name: np.empty((steps, nv)) for name in ct.SIGNALS}
            self.slots = (self.signals["integral_error"], self.signals["a_cmd"])
        self.observer = compiled_observers.observer_logs(controller, spec)  # (its estimate)
        self.signals |= self.observer
        self.measured: tuple[FloatArray, FloatArray] | None = None
        if measured or spec.bench is not None:  # what the controller read, q~ and v~
            self.measured = np.empty((steps, nq)), np.empty((steps, nv))
        self.torque: FloatArray | None = None
        if torque or torque_reading(spec) is not None:
            self.torque = np.zeros((steps, nv))
        self.states: dict[str, FloatArray] = {}  # the terms' states (a full DC motor's currents)
        if motor_of(spec) is not None:
            self.states[Motor.state_name()] = np.empty((steps, nv))
        self.elastic = elastic_of(spec)  # its motors' θ and θ̇, logged per coordinate
        self.motors: tuple[FloatArray, FloatArray] | None = None
        if self.elastic is not None:
            self.motors = np.zeros((steps, nv)), np.zeros((steps, nv))
        self.torque_loop = torque_loop.TorqueLoopLogs.of(spec)  # τ_d, τ_s, K (θ̇ − ṽ)
        self.drive = compiled_drive.DriveLogs.of(spec)  # τ_cmd under a voltage drive
        self.constant = constant  # the contact's logs: F, δ, J_pᵀ F (and τ_D from them)
        self.contact = compiled_contact.ContactLogs.of(spec, force)

    def bind(self, scenario: _core.Scenario) -> None:
        """Point the kernel's ``scenario`` at these arrays."""
        scenario.set_logs(
            self.q,
            self.v,
            self.error,
            self.tau_cmd,
            None if self.tau is self.tau_cmd else self.tau,
            *self.slots,
        )
        if self.measured is not None:
            scenario.set_measured_logs(*self.measured, self.torque)
        if self.phi_hat is not None:
            scenario.set_adaptive_log(self.phi_hat)
        scenario.set_observer_log(next(iter(self.observer.values()), None))
        if self.task_log is not None:
            scenario.set_task_log(self.task_log)
        scenario.set_motor_log(self.states.get(Motor.state_name()))
        if self.motors is not None:
            scenario.set_elastic_logs(*self.motors)
        if self.torque_loop is not None:
            self.torque_loop.bind(scenario)
        if self.drive is not None:
            self.drive.bind(scenario)
        if self.contact is not None:
            self.contact.bind(scenario)
        if self.force_logs is not None:
            compiled_contact.bind_force_law_logs(scenario, self.force_logs)

    def measured_signals(self, count: int) -> dict[str, FloatArray]:
        """``q_measured`` and ``v_measured``, the first ``count`` samples (none without sensing)."""
        if self.measured is None:
            return {}
        q, v = self.measured
        out = {"q_measured": q[:count], "v_measured": v[:count]}
        if self.torque is not None:
            out["joint_torque_measured"] = self.torque[:count]
        return out

    def _task_signals(self, count: int) -> dict[str, FloatArray]:
        """A task law's signals, the first ``count`` samples (none for another law)."""
        if self.task_log is None:
            return {}
        return compiled_task.task_signals(self.spec, self.task_log, count)

    def _elastic_states(self, count: int) -> dict[str, FloatArray]:
        """The elastic joints' state (θ_E, θ̇_E) ``(count, 2 n_E)``, as the Python loop logs it."""
        if self.elastic is None or self.motors is None:
            return {}
        index = self.elastic.v_index
        theta, omega = (log[:count, index] for log in self.motors)
        return {ElasticJoints.state_name(): np.concatenate((theta, omega), axis=-1)}

    def trace(self, count: int) -> Trace:
        """The first ``count`` samples (views), with the signals and the error."""
        contact: dict[str, FloatArray] = {}
        if self.contact is not None:
            self.contact.disturbance(self.disturbance, count, self.constant)
            contact = self.contact.signals(count)
        trace = Trace(
            self.q[:count],
            self.v[:count],
            self.tau[:count],
            self.tau_cmd[:count],
            self.disturbance[:count],
            count,
            signals={name: log[:count] for name, log in self.signals.items()}
            | self._task_signals(count)
            | self.measured_signals(count)
            | ({} if self.torque_loop is None else self.torque_loop.signals(count))
            | ({} if self.drive is None else self.drive.signals(count))
            | contact,
            states={name: log[:count] for name, log in self.states.items()}
            | self._elastic_states(count),
            error=self.error[:count],
        )
        trace.engine = "compiled"
        return trace


@dataclass
class KernelRun:
    """Scenarios handed to the kernel, each writing into its own logs.

    Attributes:
        scenarios: the kernel's scenario objects, one per spec.
        logs: their logs, one per spec.
        core: the extension module.
    """

    scenarios: list[_core.Scenario]
    logs: list[KernelLogs]
    core: types.ModuleType

    def run(self, steps: int, threads: int, bar: ProgressBar | None, dt: float) -> None:
        """Run every scenario to its end on ``threads`` threads, the GIL released.

        Now and then (every 256 samples the calling thread runs) the kernel takes the GIL back
        for a moment: Ctrl-C (KeyboardInterrupt) stops a long run, as it stops the Python loop,
        and the progress ``bar`` (over ``steps`` samples of ``dt`` [s]) is updated. An
        interrupted run raises the ``KeyboardInterrupt`` once every thread has stopped (at its
        next piece of 256 samples): the samples logged are kept, and :meth:`outcome` says
        ``"running"`` for the scenarios it cut short.
        """
        progress = None
        if bar is not None and bar.enabled:
            span = (steps - 1) * dt

            def progress(fraction: float) -> None:
                bar.update(fraction * span)

        from ctkit_kernel import _core  # (the module ``core`` is, typed by its stub)

        _core.run(self.scenarios, steps, threads, progress)
        if progress is not None:
            progress(1.0)

    def finish(self, index: int, spec: RunSpec) -> None:
        """Leave scenario ``index``'s controller as the Python loop leaves it after the run.

        The outer loop's integrator ε where the loop stands (advanced past the last sample when
        the run diverged, as the Python loop advances it), and e, ė and q̈_calc at the last logged
        sample.
        """
        count = int(self.scenarios[index].count)
        if count == 0:
            return
        controller, k, logs = spec.controller, count - 1, self.logs[index]
        if logs.torque_loop is not None:  # the torque loop's terms, then the law inside it
            logs.torque_loop.finish(controller, count)
            controller = torque_loop.inner_controller(controller)
        if logs.drive is not None:  # the drive's request and emf, then the law inside it
            logs.drive.finish(
                controller, count, logs.v if logs.measured is None else logs.measured[1]
            )
            controller = compiled_drive.inner_controller(controller)
        if logs.force_logs is not None:  # a force law: ξ where the loop stands, the rest at k
            compiled_contact.finish_force_law(
                controller, self.scenarios[index], logs.force_logs, logs.tau_cmd[:count]
            )
            return
        if logs.task_log is not None:  # hybrid's force loop
            compiled_task.finish_task(controller, self.scenarios[index], logs.task_log, count)
            return
        if isinstance(controller, SlidingMode):  # s at the last sample
            controller.load_state(logs.signals["s"][k].copy())
            return
        if isinstance(controller, SlotineLiAdaptive):  # φ̂ where the loop stands, r at the last
            phi_hat = np.array(self.scenarios[index].adaptive_state)
            r_hold, held = self.scenarios[index].hold_state or (None, None)  # (the correction's)
            controller.load_state(phi_hat, logs.signals["r"][k].copy(), r_hold, held, spec.dt)
            return
        if not isinstance(controller, ct.CTLike):  # (unreachable: the kernel runs these only)
            return
        difference = controller.outer.kernel.difference
        q, v = (logs.q, logs.v) if logs.measured is None else logs.measured  # (what it read)
        q, v, q_ref = q[k], v[k], spec.q_ref[k]
        controller.load_state(
            ct.CTState(
                integral=np.array(self.scenarios[index].integral_state),
                error=q_ref - q if difference is None else difference(q, q_ref),
                velocity_error=spec.v_ref[k] - v,
                a_cmd=logs.signals["a_cmd"][k].copy(),
            )
        )
        compiled_observers.finish_observer(self.scenarios[index], controller)

    def outcome(self, index: int) -> tuple[int, str, float]:
        """Scenario ``index``'s samples logged, its end and when it stopped [s].

        The end is ``"completed"``, ``"diverged"``, ``"nonfinite"`` (the controller's command at
        the last sample logged is NaN or infinite: refused before the plant's saturation),
        ``"running"`` (the run was interrupted before it ended: Ctrl-C), or the text of a failure
        inside the kernel (a C++ exception: a bug, reported as such, with the samples logged
        before it).
        """
        from ctkit_kernel import _core as core  # (typed by its stub)

        s = self.scenarios[index]
        status = s.status
        if status == core.FAILED:
            end = f"the compiled kernel failed: {s.error}"
        else:
            end = {
                core.COMPLETED: "completed",
                core.DIVERGED: "diverged",
                core.NONFINITE: "nonfinite",
                core.RUNNING: "running",
            }[status]
        return int(s.count), end, float(s.stop_time)


def select(
    specs: list[RunSpec], callback: object = None, stacklevel: int = 2
) -> types.ModuleType | None:
    """The kernel module if the engine and every scenario let it run ``specs``, else ``None``.

    ``callback`` is the run's per-sample callback (the kernel calls none); ``stacklevel`` is the
    warning's, from the caller of ``select`` (2: the caller's caller).

    Warns once (:class:`~ctkit.exceptions.KernelUnavailableWarning`) when the kernel would
    apply but is not available.

    Raises:
        InvalidParameterError: the engine is ``"compiled"`` and a scenario cannot use it; or a
            batch's terms do not stack (:func:`~ctkit.sim.terms.stack_terms`: the scenarios limit
            different joints, say), as the lockstep loop refuses them.
    """
    mode = current_engine()
    if mode == "python":
        engine_log.note(specs, engine_log.PYTHON_FORCED)
        return None
    reason = "a per-sample callback" if callback is not None else None
    if reason is None:
        reason = next((r for r in map(unsupported_reason, specs) if r is not None), None)
    status, core = _load()
    if reason is None and core is None:
        reason = status.reason
        if mode == "auto" and not _WARNED:
            _WARNED.append(True)
            warnings.warn(
                KernelUnavailableWarning(f"the compiled fast path is off: {reason}"),
                stacklevel=stacklevel + 1,
            )
    if reason is not None:
        if mode == "compiled":
            raise InvalidParameterError(
                "engine", mode, f"this run cannot use the compiled kernel: {reason}"
            )
        engine_log.note(specs, reason)
        return None
    if len(specs) > 1:  # a batch's terms stack as the lockstep loop stacks them, or it is refused
        names = [spec.plant.name for spec in specs]
        batch = Batch(len(specs), specs[0].plant.nv, names, np.ones(len(specs), dtype=bool))
        stack_terms([spec.terms for spec in specs], batch)
    engine_log.note(specs, None)
    return core


def plan(core: types.ModuleType, specs: list[RunSpec]) -> KernelRun | None:
    """The kernel run of ``specs`` (prepared and reset), with the logs it will write.

    ``core`` is the module :func:`select` returned (kept as :attr:`KernelRun.core`; the
    scenarios are built through the same module imported by name, which mypy checks against its
    stub). ``None`` when a controller's law is not whole after ``prepare``
    (:attr:`~ctkit.controllers.computed_torque.CTLaw.pending`, or a table of N̂ at other
    instants than the run's).

    Raises:
        InvalidParameterError: the engine is ``"compiled"`` and that happened.
    """
    scenarios, logs = [], []
    # a batch with sensing logs what every scenario read (the ideal ones: their state), as the
    # lockstep loop does
    measured = any(spec.bench is not None for spec in specs)
    torque = any(torque_reading(spec) is not None for spec in specs)
    force = any(compiled_contact.noisy_force(spec) for spec in specs)
    for spec in specs:
        scenario = _scenario(spec, measured)
        if scenario is None:
            if current_engine() == "compiled":
                raise InvalidParameterError(
                    "engine",
                    "compiled",
                    "this run cannot use the compiled kernel: the controller's law is not "
                    "whole after prepare (its table of N̂ is not at the run's control instants)",
                )
            engine_log.fell_back(specs, "the controller's law is not whole after prepare")
            return None
        log = KernelLogs(spec, measured, torque, force)
        log.bind(scenario)
        scenarios.append(scenario)
        logs.append(log)
    return KernelRun(scenarios, logs, core)


_EMPTY: FloatArray = np.zeros(0)  # (a field the scenario does not use: the kernel copies it)
_EMPTY_MATRIX: FloatArray = np.zeros((0, 0))


def _array(values: FloatArray | None) -> FloatArray:
    """A C-contiguous float64 copy-if-needed of ``values`` (empty for ``None``: unused)."""
    return _EMPTY if values is None else np.ascontiguousarray(values, dtype=np.float64)


_INERTIA = {0: 1, 1: 1, 2: 2}  # M̂'s ndim -> the kernel's Inertia (INERTIA_DIAGONAL, _MATRIX)
_NONLINEAR = {None: 0, "model": 1, "gravity": 2, "table": 3}  # -> the kernel's Nonlinear


def scenario_fields(spec: RunSpec, law: KernelLaw, measured: bool = False) -> _core.ScenarioFields:
    """The kernel's plain scenario fields of a supported spec and its controller's law.

    One entry per field of kernel/src/kernel.hpp's ``CTKIT_SCENARIO_FIELDS`` (mypy checks the
    names and types against the stub's ``ScenarioFields``): the run, the plant and the sensing
    and delay from ``spec``, the controller from ``law`` alone (``measured``: see
    :func:`fill_scenario`).
    """
    plant, friction, inner = spec.plant, spec.friction, inner_law(law)
    coulomb = None if friction is None else friction.coulomb
    scale = None if friction is None or coulomb is None else friction.velocity_scale
    return {
        "nq": plant.nq,
        "nv": plant.nv,
        "steps": spec.steps,
        "n_sub": _substeps(spec),
        "dt": spec.dt,
        "rk4": spec.integrator == "rk4",
        "max_state_sq": spec.max_state_sq,
        "plant_euclidean": plant.is_euclidean,
        "has_limit": spec.limit is not None,
        "limit": _array(spec.limit),
        "has_friction": friction is not None,
        "friction": _array(None if friction is None else friction.viscous),
        "has_coulomb": coulomb is not None and scale is not None,
        "coulomb": _array(coulomb if scale is not None else None),
        "velocity_scale": _array(scale if coulomb is not None else None),
        "has_constant": spec.constant_disturbance is not None,
        "constant": _array(spec.constant_disturbance),
        # the controller: its law
        **_ct_fields(inner),
        **_bench_fields(spec, measured),
        "q0": _array(spec.q0),
        "v0": _array(spec.v0),
        **_sliding_fields(inner),
        **_adaptive_fields(inner),
        **_term_fields(spec),
        **compiled_observers.observer_fields(inner, spec),
        **compiled_task.task_fields(spec, inner),
        **compiled_contact.contact_fields(spec),
        **compiled_contact.force_law_fields(inner),
        **torque_loop.torque_loop_fields(spec, law, torque_reading(spec) is not None),
        **compiled_drive.drive_fields(law),
        **_hold_fields(inner),
    }


class _CTFields(TypedDict):
    """The CT-like law's fields of :class:`_core.ScenarioFields` (checked by mypy)."""

    control_euclidean: bool
    one_rnea: bool
    inertia: int
    inertia_diag: FloatArray
    inertia_matrix: FloatArray
    nonlinear: int
    feedforward: bool
    integrating: bool
    anti_windup: bool
    tracking: FloatArray
    has_control_limit: bool
    control_limit: FloatArray


def _ct_fields(law: InnerLaw) -> _CTFields:
    """The CT-like law's fields (for the other laws: their e, nothing else, which they ignore)."""
    if isinstance(law, SlidingLaw | AdaptiveLaw | compiled_contact.ForceLaw | TaskLaw):
        return {
            "control_euclidean": law.euclidean,
            "one_rnea": False,
            "inertia": 0,
            "inertia_diag": _EMPTY,
            "inertia_matrix": _EMPTY_MATRIX,
            "nonlinear": 0,
            "feedforward": True,
            "integrating": False,
            "anti_windup": False,
            "tracking": _EMPTY,
            "has_control_limit": False,
            "control_limit": _EMPTY,
        }
    inertia = law.inertia
    return {
        "control_euclidean": law.euclidean,
        "one_rnea": law.one_rnea,
        "inertia": 0 if inertia is None else _INERTIA[inertia.ndim],
        "inertia_diag": _array(inertia if inertia is not None and inertia.ndim == 1 else None),
        "inertia_matrix": (
            _array(inertia) if inertia is not None and inertia.ndim == 2 else _EMPTY_MATRIX
        ),
        "nonlinear": _NONLINEAR[law.nonlinear],
        "feedforward": law.feedforward,
        "integrating": law.integrating,
        "anti_windup": law.anti_windup,
        "tracking": _array(law.tracking),
        "has_control_limit": law.torque_limit is not None,
        "control_limit": _array(law.torque_limit),
    }


class _SlidingFields(TypedDict):
    """Sliding mode's fields of :class:`_core.ScenarioFields` (checked by mypy)."""

    law: int
    switching: int
    width: FloatArray
    inertia_scale: float
    coriolis_scale: float
    gravity_scale: float


_SWITCHING = {"sign": 0, "sat": 1, "tanh": 2}  # -> the kernel's Switching


def _sliding_fields(law: InnerLaw) -> _SlidingFields:
    """Sliding mode's fields: its law (the kernel's Law), φ, ε and the estimate's factors α.

    A CT-like law's estimate gives its factors too (the kernel scales its terms alike).
    """
    if not isinstance(law, SlidingLaw):
        scaled = law.estimate if isinstance(law, ct.CTLaw) else None
        return {
            "law": 2 if isinstance(law, AdaptiveLaw) else compiled_contact.law_id(law),
            "switching": 0,
            "width": _EMPTY,
            "inertia_scale": 1.0 if scaled is None else float(scaled.inertia),
            "coriolis_scale": 1.0 if scaled is None else float(scaled.coriolis),
            "gravity_scale": 1.0 if scaled is None else float(scaled.gravity_scale),
        }
    estimate = law.estimate
    return {
        "law": 1,
        "switching": _SWITCHING[law.switching],
        "width": _array(law.width),
        "inertia_scale": float(estimate.inertia),
        "coriolis_scale": float(estimate.coriolis),
        "gravity_scale": float(estimate.gravity_scale),
    }


class _AdaptiveFields(TypedDict):
    """Slotine–Li's fields of :class:`_core.ScenarioFields` (checked by mypy)."""

    parameters: int
    basis: FloatArray
    has_known: bool
    known: FloatArray
    phi0: FloatArray
    inertia_rate: float
    project_masses: bool
    mass_mask: FloatArray


def _adaptive_fields(law: InnerLaw) -> _AdaptiveFields:
    """Slotine–Li's fields: P, π_known, φ̂(0), k and the masses it projects."""
    if not isinstance(law, AdaptiveLaw):
        return {
            "parameters": 0,
            "basis": _EMPTY_MATRIX,
            "has_known": False,
            "known": _EMPTY,
            "phi0": _EMPTY,
            "inertia_rate": 0.0,
            "project_masses": False,
            "mass_mask": _EMPTY,
        }
    mask = np.zeros(law.phi0.size)
    if law.masses is not None:
        mask[list(law.masses)] = 1.0
    return {
        "parameters": int(law.phi0.size),
        "basis": _array(law.basis),
        "has_known": law.known is not None,
        "known": _array(law.known),
        "phi0": _array(law.phi0),
        "inertia_rate": law.inertia_rate,
        "project_masses": law.masses is not None,
        "mass_mask": mask if law.masses is not None else _EMPTY,
    }


class _HoldFields(TypedDict):
    """Slotine–Li's hold correction's field of :class:`_core.ScenarioFields` (checked by mypy)."""

    hold_correction: bool


def _hold_fields(law: InnerLaw) -> _HoldFields:
    """Whether Slotine–Li adapts on r − r_hold (the kernel's block of branch kernel-hold)."""
    return {"hold_correction": isinstance(law, AdaptiveLaw) and law.hold_correction}


class _TermFields(TypedDict):
    """The plant terms' fields of :class:`_core.ScenarioFields` (checked by mypy)."""

    has_stops: bool
    stop_lower: FloatArray
    stop_upper: FloatArray
    stop_stiffness: FloatArray
    stop_damping: FloatArray
    has_gravcomp: bool
    has_input_gain: bool
    input_gain: FloatArray
    has_motor: bool
    motor_torque_constant: FloatArray
    motor_back_emf: FloatArray
    motor_resistance: FloatArray
    motor_inductance: FloatArray
    has_elastic: bool
    elastic_inertia: FloatArray
    elastic_motor_damping: FloatArray
    elastic_stiffness: FloatArray
    elastic_damping: FloatArray
    elastic_theta0: FloatArray
    elastic_omega0: FloatArray


def elastic_of(spec: RunSpec) -> ElasticJoints | None:
    """The series elastic actuator's elastic joints of ``spec`` (a term with state), or ``None``."""
    return next((term for term in spec.terms if isinstance(term, ElasticJoints)), None)


def _elastic_fields(spec: RunSpec) -> dict[str, FloatArray]:
    """B, B_m, K, D, θ(0) and θ̇(0) per velocity coordinate (B = 0: a rigid joint)."""
    elastic, nv = elastic_of(spec), spec.plant.nv
    names = ("inertia", "motor_damping", "stiffness", "damping", "theta0", "omega0")
    if elastic is None:
        return {name: _EMPTY for name in names}
    n = elastic.size
    values = (
        elastic.inertia,
        elastic.motor_damping,
        elastic.stiffness,
        elastic.damping,
        elastic.x0[:n],
        elastic.x0[n:],
    )
    out = {}
    for name, value in zip(names, values, strict=True):
        column = np.zeros(nv)
        column[elastic.v_index] = value
        out[name] = column
    return out


def _term_fields(spec: RunSpec) -> _TermFields:
    """The kernel's fields of the plant's terms (:attr:`RunSpec.terms`) it implements.

    The joint stops' limits, k and d per velocity coordinate (−∞ and +∞ where a coordinate has
    no stop: the kernel gives it none); whether the gravity compensation is on (its model is
    set by :func:`fill_scenario`); the actuator's input map (:meth:`Actuation.input_gain`:
    a reduced DC motor's N K_m / R, 0 for a full one) and the full DC motors' constants
    (:class:`~ctkit.sim.plant.Motor`; a geared drive is its model's armature and its friction's
    damping, which the kernel's plant already has).
    """
    stops = next((term for term in spec.terms if isinstance(term, JointStops)), None)
    nv = spec.plant.nv
    lower, upper = np.full(nv, -np.inf), np.full(nv, np.inf)
    stiffness, damping = np.zeros(nv), np.zeros(nv)
    if stops is not None:
        lower[stops.v_index], upper[stops.v_index] = stops.lower, stops.upper
        stiffness[stops.v_index], damping[stops.v_index] = stops.stiffness, stops.damping
    actuation, motor = spec.actuation, motor_of(spec)
    gain = None if actuation is None else actuation.input_gain()
    springs = _elastic_fields(spec)
    return {
        "has_stops": stops is not None,
        "stop_lower": lower if stops is not None else _EMPTY,
        "stop_upper": upper if stops is not None else _EMPTY,
        "stop_stiffness": stiffness if stops is not None else _EMPTY,
        "stop_damping": damping if stops is not None else _EMPTY,
        "has_gravcomp": _gravcomp_model(spec) is not None,
        "has_input_gain": gain is not None,
        "input_gain": _EMPTY if gain is None else _per_joint(gain, nv),
        "has_motor": motor is not None,
        "motor_torque_constant": _EMPTY if motor is None else _per_joint(motor.kt, nv),
        "motor_back_emf": _EMPTY if motor is None else _per_joint(motor.ke, nv),
        "motor_resistance": _EMPTY if motor is None else _per_joint(motor.res, nv),
        "motor_inductance": _EMPTY if motor is None else _per_joint(motor.ind, nv),
        "has_elastic": elastic_of(spec) is not None,
        "elastic_inertia": springs["inertia"],
        "elastic_motor_damping": springs["motor_damping"],
        "elastic_stiffness": springs["stiffness"],
        "elastic_damping": springs["damping"],
        "elastic_theta0": springs["theta0"],
        "elastic_omega0": springs["omega0"],
    }


def _per_joint(values: FloatArray, nv: int) -> FloatArray:
    """``values`` as ``(nv,)`` float64 (a scalar broadcast: numpy's arithmetic is the same)."""
    return np.ascontiguousarray(np.broadcast_to(values, (nv,)), dtype=np.float64)


def motor_of(spec: RunSpec) -> Motor | None:
    """The full DC motors' term of ``spec`` (their currents are state), or ``None``."""
    return next((term for term in spec.terms if isinstance(term, Motor)), None)


def _substeps(spec: RunSpec) -> int:
    """The plant steps per period, as the Python stepper takes them.

    RK4 takes at least what the terms' states need (a DC motor's h <= min(L/R),
    :meth:`~ctkit.sim.plant.Plant.rk4_substeps`).
    """
    if spec.integrator != "rk4":
        return spec.n_sub
    n = max([spec.n_sub, *(term.rk4_substeps(spec.dt) for term in spec.terms if term.has_state)])
    if n > spec.n_sub:  # a term's state (a DC motor's L/R) sets the step: refused as the
        # Python stepper refuses it (make_stepper), not left to run forever
        check_substeps(n, "actuator", "a DCMotor with L/R this small (try .reduced())", spec.dt)
    return n


def _gravcomp_model(spec: RunSpec) -> pin.Model | None:
    """The gravity-compensation model of ``spec``'s plant (its term's), or ``None``."""
    term = next((t for t in spec.terms if isinstance(t, GravityCompensation)), None)
    return None if term is None else term.models[0]


_VELOCITY_MEASURED, _VELOCITY_ESTIMATED = 0, 1  # the kernel's Velocity
_ESTIMATORS: dict[type, int] = {  # the exact classes the kernel implements -> its Estimator
    BackwardDifference: 0,
    LowPassDifference: 1,
    AlphaBetaTracker: 2,
}


class _BenchFields(TypedDict):
    """The sensing and delay fields of :class:`_core.ScenarioFields` (checked by mypy)."""

    sensing: bool
    measurement_delay: int
    quantise: bool
    resolution: FloatArray
    has_position_bias: bool
    position_bias: FloatArray
    velocity: int
    has_velocity_bias: bool
    velocity_bias: FloatArray
    estimator: int
    estimator_gain: FloatArray
    estimator_rate: FloatArray
    command_delay: int
    has_torque_reading: bool
    torque_bias: FloatArray


def torque_reading(spec: RunSpec) -> Channel | None:
    """The bias and noise of the joint torque sensors' logged reading, or ``None`` (none logged).

    The controller's ``context.joint_torque_sensor`` carries them when the run's sensors give
    that sensor noise or bias (:class:`~ctkit.sensing.readings.MeasuredJointTorqueSensor`).
    """
    sensor = spec.context.joint_torque_sensor
    return sensor.channel if isinstance(sensor, MeasuredJointTorqueSensor) else None


def _bench_fields(spec: RunSpec, measured: bool) -> _BenchFields:
    """The kernel's fields of the run's sensing and delay (:attr:`RunSpec.bench`).

    As :class:`~ctkit.sensing.bench.BenchLoop` applies them: each bias and noise channel only
    when it is not all zero, the estimator's constants computed as its ``step`` computes them
    (the low-pass pole a = exp(−ω_c T), the tracker's α and β / T). ``measured``: the loop
    logs what the controller read even without sensing (q̃ = q, ṽ = v).
    """
    bench = spec.bench
    if bench is None:
        return {
            "sensing": measured,
            "measurement_delay": 0,
            "quantise": False,
            "resolution": _EMPTY,
            "has_position_bias": False,
            "position_bias": _EMPTY,
            "velocity": _VELOCITY_MEASURED,
            "has_velocity_bias": False,
            "velocity_bias": _EMPTY,
            "estimator": 0,
            "estimator_gain": _EMPTY,
            "estimator_rate": _EMPTY,
            "command_delay": 0,
            "has_torque_reading": False,
            "torque_bias": _EMPTY,
        }
    estimator, gain, rate = bench.estimator, _EMPTY, _EMPTY
    if isinstance(estimator, LowPassDifference):
        gain = np.full(spec.plant.nv, math.exp(-estimator.cutoff * spec.dt))
    elif isinstance(estimator, AlphaBetaTracker):
        gain = np.full(spec.plant.nv, estimator.alpha)
        rate = np.full(spec.plant.nv, estimator.beta / spec.dt)
    quantise, position_bias = bool(np.any(bench.resolution)), bool(np.any(bench.position_bias))
    velocity_bias = bool(np.any(bench.velocity_bias))
    torque = torque_reading(spec)
    return {
        "sensing": True,
        "measurement_delay": bench.measurement_delay,
        "quantise": quantise,
        "resolution": _array(bench.resolution) if quantise else _EMPTY,
        "has_position_bias": position_bias,
        "position_bias": _array(bench.position_bias) if position_bias else _EMPTY,
        "velocity": _VELOCITY_MEASURED if estimator is None else _VELOCITY_ESTIMATED,
        "has_velocity_bias": velocity_bias,
        "velocity_bias": _array(bench.velocity_bias) if velocity_bias else _EMPTY,
        "estimator": 0 if estimator is None else _ESTIMATORS[type(estimator)],
        "estimator_gain": gain,
        "estimator_rate": rate,
        "command_delay": bench.delay,
        "has_torque_reading": torque is not None,
        "torque_bias": _EMPTY if torque is None else _array(torque.bias),
    }


def bench_reason(bench: BenchPlan) -> str | None:
    """What of a run's sensing and delay the kernel does not implement (``None``: all of it).

    The kernel implements the encoders, the angle and velocity bias and noise (the pre-drawn
    stream's columns), the measured velocity, the estimators of :mod:`ctkit.sensing` (their
    exact classes), the measurement delay, the command delay and the joint torque sensors'
    reading with its bias and noise on its plant (the springs' τ_s; on rigid joints τ_J =
    u − B_m q̇ with u the input held; not behind a rotor's inertia:
    :func:`~ctkit.sim.compiled_torque_loop.torque_sensor_reason`), and the wrist force sensor's
    bias and noise on the contact plane's force (:mod:`ctkit.sim.compiled_contact`).
    """
    estimator = bench.estimator
    if estimator is not None and type(estimator) not in _ESTIMATORS:
        return f"the velocity estimator {type(estimator).__name__} (a class of its own)"
    return None


def fill_scenario(
    scenario: _core.Scenario, spec: RunSpec, law: KernelLaw, measured: bool = False
) -> None:
    """Fill a kernel ``scenario`` from ``spec`` and its controller's whole ``law``.

    ``measured``: it logs ``q_measured`` and ``v_measured`` even without sensing (a batch of
    which some scenario senses logs them for every one, as the lockstep loop does).

    The plain fields by name (:func:`scenario_fields`), then the models, the gains, the table of
    N̂ and the reference, which the scenario keeps alive. Everything the kernel reads of the
    controller comes from ``law`` (tests/test_law_contract.py and tests/test_compiled_families.py
    check that every field of each law is read here or stopped by its gate).
    """
    for name, value in scenario_fields(spec, law, measured).items():
        if type(value) is np.ndarray and value.size == 0:
            continue  # the struct's own initial value (an empty vector or matrix): no conversion
        setattr(scenario, name, value)
    if isinstance(law, TorqueLoopLaw):  # its table, then the law inside it
        torque_loop.set_torque_loop(scenario, law)
    law = inner_law(law)
    if isinstance(law, compiled_contact.ForceLaw):
        compiled_contact.fill_force_law(scenario, spec, law)
    elif isinstance(law, AdaptiveLaw):
        scenario.set_models(spec.plant.model, law.model.model)
        scenario.set_adaptive(_array(law.lam), _array(law.kv), _array(law.gamma))
    elif isinstance(law, TaskLaw):
        compiled_task.set_task(scenario, spec, law)
    else:
        estimate = law.estimate
        scenario.set_models(spec.plant.model, None if estimate is None else estimate.model.model)
        if isinstance(law, SlidingLaw):
            scenario.set_sliding(_array(law.lam), _array(law.k))
        else:
            if law.table is not None:
                scenario.set_nonlinear_table(_array(law.table))
            scenario.set_gains(_array(law.kp), _array(law.kd), _array(law.ki), list(law.clamp))
    scenario.set_gravcomp_model(_gravcomp_model(spec))
    compiled_observers.set_observer_model(scenario, law)
    scenario.set_reference(_array(spec.q_ref), _array(spec.v_ref), _array(spec.a_ref))
    _set_noise(scenario, spec)
    compiled_contact.set_force_noise(scenario, spec)


def _set_noise(scenario: _core.Scenario, spec: RunSpec) -> None:
    """The run's pre-drawn measurement noise, when it senses."""
    bench = spec.bench
    if bench is not None:
        position, velocity = bench.channel("position"), bench.channel("velocity")
        torque = torque_reading(spec)
        scenario.set_noise(
            None if position is None else _array(position),
            None if velocity is None else _array(velocity),
            None if torque is None or torque.noise is None else _array(torque.noise),
        )


def _scenario(spec: RunSpec, measured: bool) -> _core.Scenario | None:
    """The kernel's scenario for one supported, prepared spec (``None``: a law not yet whole).

    ``measured``: it logs what its controller read even without sensing (in a batch with some).
    """
    from ctkit_kernel import _core  # (the module ``select`` returned, typed by its stub)

    controller = spec.controller
    if isinstance(controller, JointTorqueLoop | VoltageDrive):  # (whole when it and the inner are)
        loop = controller.law()
        inner = inner_law(loop)
        if isinstance(loop, TorqueLoopLaw) and (
            loop.pending or (loop.times is not None and not np.array_equal(loop.times, spec.t))
        ):
            return None
        if isinstance(inner, ct.CTLaw) and not _whole(inner, spec):
            return None
        if isinstance(inner, TaskLaw) and not compiled_task.whole(inner):
            return None
        s = _core.Scenario()
        fill_scenario(s, spec, loop, measured)
        return s
    if isinstance(controller, PostureTaskController):  # (whole after reset)
        task = controller.law()
        if not compiled_task.whole(task):
            return None
        s = _core.Scenario()
        fill_scenario(s, spec, task, measured)
        return s
    if isinstance(
        controller, SlidingMode | SlotineLiAdaptive | _FORCE_CONTROLLERS
    ):  # (whole from the start)
        s = _core.Scenario()
        fill_scenario(s, spec, controller.law(), measured)
        return s
    if not isinstance(controller, ct.CTLike):  # (unreachable: unsupported_reason refuses it)
        return None
    law = controller.law()
    if not _whole(law, spec):
        return None
    s = _core.Scenario()
    fill_scenario(s, spec, law, measured)
    return s


def _whole(law: ct.CTLaw, spec: RunSpec) -> bool:
    """Whether a CT-like law is whole after ``prepare``: nothing pending, its table at the run's."""
    return not law.pending and (law.times is None or np.array_equal(law.times, spec.t))
