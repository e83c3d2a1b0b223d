"""The compiled kernel's part of the CT-like law's observers and of the tabulated disturbance.

:mod:`ctkit.sim.compiled` builds a kernel scenario from a run; this module gives it

* the observer of a CT-like law (:class:`~ctkit.controllers.observers.ObserverLaw`, carried by
  :attr:`CTLaw.observation <ctkit.controllers.computed_torque.CTLaw.observation>`): its kind,
  gains, compensation, and the momentum observer's own model (its pinocchio model and the
  estimate's factors α_M, α_C, α_g), and the log of its estimate (``w_hat`` or ``tau_d_hat``);
* a :class:`~ctkit.sim.disturbance.TabulatedDisturbance` load: its times and values, which the
  kernel interpolates at every plant evaluation as the Python term does, and the logged τ_D;
* the reasons a run with a disturbance stays in Python (a function of the user's: named).

The kernel side is kernel/src/observers.cpp.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, TypedDict

import numpy as np

from ctkit._validation import FloatArray
from ctkit.controllers.computed_torque import CTLaw, CTLike
from ctkit.controllers.observers import DisturbanceEstimator, MomentumObserver
from ctkit.sim.disturbance import TabulatedDisturbance, disturbance_function_reason
from ctkit.sim.spec import RunSpec

if TYPE_CHECKING:
    from ctkit_kernel import _core

__all__ = [
    "ObserverFields",
    "disturbance_reason",
    "finish_observer",
    "observer_fields",
    "observer_logs",
    "set_observer_model",
    "tabulated",
]

_KINDS = {"estimator": 1, "momentum": 2}  # ObserverLaw.kind -> the kernel's ObserverKind
_EMPTY: FloatArray = np.zeros(0)
_EMPTY_MATRIX: FloatArray = np.zeros((0, 0))


class ObserverFields(TypedDict):
    """The observer and table fields of :class:`_core.ScenarioFields` (checked by mypy)."""

    observer: int
    observer_compensate: bool
    observer_gain: FloatArray
    observer_inertia_scale: float
    observer_coriolis_scale: float
    observer_gravity_scale: float
    has_table_disturbance: bool
    disturbance_times: FloatArray
    disturbance_values: FloatArray


def tabulated(spec: RunSpec) -> TabulatedDisturbance | None:
    """The run's tabulated disturbance, or ``None`` (none, a constant, or a function)."""
    function = spec.disturbance_fn
    return function if isinstance(function, TabulatedDisturbance) else None


def observer_fields(law: object, spec: RunSpec) -> ObserverFields:
    """The kernel's fields of ``law``'s observer (a CT-like law's) and of ``spec``'s table."""
    observation = law.observation if isinstance(law, CTLaw) else None
    model = None if observation is None else observation.model
    table = tabulated(spec)
    return {
        "observer": 0 if observation is None else _KINDS[observation.kind],
        "observer_compensate": law.compensate if isinstance(law, CTLaw) else True,
        "observer_gain": (
            _EMPTY if observation is None else np.ascontiguousarray(observation.gain)
        ),
        "observer_inertia_scale": 1.0 if model is None else float(model.inertia),
        "observer_coriolis_scale": 1.0 if model is None else float(model.coriolis),
        "observer_gravity_scale": 1.0 if model is None else float(model.gravity_scale),
        "has_table_disturbance": table is not None,
        "disturbance_times": _EMPTY if table is None else np.ascontiguousarray(table.times),
        "disturbance_values": (
            _EMPTY_MATRIX if table is None else np.ascontiguousarray(table.values)
        ),
    }


def set_observer_model(scenario: _core.Scenario, law: object) -> None:
    """Give ``scenario`` the momentum observer's pinocchio model (``None`` without one)."""
    observation = law.observation if isinstance(law, CTLaw) else None
    model = None if observation is None or observation.model is None else observation.model
    scenario.set_observer_model(None if model is None else model.model.model)


def observer_logs(controller: object, spec: RunSpec) -> dict[str, FloatArray]:
    """The log of ``controller``'s observer's estimate ``(steps, nv)`` by its signal name.

    ``controller`` is ``spec``'s or the law inside its torque loop (empty: no observer).
    """
    observer = controller.observer if isinstance(controller, CTLike) else None
    if observer is None:
        return {}
    return {name: np.empty((spec.steps, spec.plant.nv)) for name in observer.signal_names}


def finish_observer(scenario: _core.Scenario, controller: object) -> None:
    """Leave ``controller``'s observer where the kernel's loop left it (as the Python loop does)."""
    observer = controller.observer if isinstance(controller, CTLike) else None
    state = scenario.observer_state
    if observer is None or state is None:
        return
    v_calc, a_cmd, integral, residual, q, v, estimate = (np.array(x) for x in state)
    if type(observer) is DisturbanceEstimator:
        observer.load_state(v_calc, a_cmd, estimate)
    elif type(observer) is MomentumObserver:
        observer.load_state(integral, residual, q, v)


def disturbance_reason(spec: RunSpec) -> str | None:
    """Why the kernel does not evaluate ``spec``'s disturbance (``None``: it does, or none).

    A function of the user's is named, with the way to the compiled path (a table); a contact's
    load is left to its plant term; a table of another number of joints than the plant's is
    refused (the Python loop then raises the shape error).
    """
    function = spec.disturbance_fn
    if function is None or spec.task.contact is not None:
        return None
    if isinstance(function, TabulatedDisturbance):
        if function.nv != spec.plant.nv:
            return f"a tabulated disturbance of {function.nv} joints on a plant of {spec.plant.nv}"
        return None
    return disturbance_function_reason(function)
