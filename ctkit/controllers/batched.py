"""Controllers on a batch of scenarios: the interface, the registry, and the per-scenario fallback.

:func:`ctkit.simulate_batch` advances B scenarios in lockstep. Their controllers compute on arrays
with a leading batch axis — states ``(B, nq)`` and ``(B, nv)``, torques ``(B, nv)`` — through a
:class:`BatchedController`, which follows the sampling protocol of :class:`Controller`
(reset / compute / advance / signals) for the whole batch at once.

A controller family gets a fast batched path by registering a factory for its class, called with
the class's controllers (in scenario order) and the thread count for parallel dynamics::

    register_batched(MyController, BatchedMyController, accepts=lambda c: ...)

:func:`partition` then groups a batch's controllers by exact class: a registered class's group
becomes one batched controller; every other controller (any ctkit Controller works) runs in a
:class:`ScenarioLoop`, which calls each scenario's own object: correct, only slower.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ctkit._validation import FloatArray
from ctkit.controllers.base import Controller, check_command
from ctkit.exceptions import CtkitError, InvalidParameterError
from ctkit.trajectory import JointSample

__all__ = [
    "BatchedController",
    "ControllerGroup",
    "ControllerRowError",
    "ScenarioLoop",
    "partition",
    "register_batched",
]


class BatchedController(ABC):
    """The controllers of n scenarios, computing together on arrays ``(n, ...)``.

    Attributes:
        size: the number of scenarios n.
        signal_names: the signals :meth:`signals` returns, each shaped ``(n, ...)``.
    """

    size: int
    signal_names: tuple[str, ...] = ()

    @abstractmethod
    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Start the runs at ``t0`` [s] from ``q0 (n, nq)`` [rad], ``v0 (n, nv)`` [rad/s]."""

    @abstractmethod
    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """The commanded torques ``(n, nv)`` [N·m] from the states and references ``(n, ...)``."""

    @abstractmethod
    def advance(self, dt: float, tau: FloatArray) -> None:
        """Advance the internal states over the period ``dt`` [s] under applied ``tau (n, nv)``."""

    def signals(self) -> dict[str, FloatArray]:
        """The internal signals at the current sample, by name, each ``(n, ...)``."""
        return {}

    def stop(self, rows: Sequence[int]) -> None:  # noqa: B027 (optional: most need nothing)
        """These rows' scenarios ended (diverged): their rows are no longer used.

        A controller whose rows are independent numbers needs nothing; one that calls code per
        row (:class:`ScenarioLoop`) stops calling it, so that a scenario that ended cannot fail
        the others.
        """


BatchedFactory = Callable[[Sequence[Controller], int | None], BatchedController]
_REGISTRY: dict[type[Controller], tuple[BatchedFactory, Callable[[Controller], bool] | None]] = {}


def register_batched(
    controller_type: type[Controller],
    factory: BatchedFactory,
    *,
    accepts: Callable[[Controller], bool] | None = None,
) -> None:
    """Register the batched implementation of a controller class.

    Args:
        controller_type: the class; only exact instances use the factory (a subclass may
            override ``compute``), so register subclasses separately.
        factory: ``factory(controllers, threads)`` builds the batched controller from that
            class's controllers (in scenario order) and the threads its parallel dynamics may use
            (``None``: the CPU count); it may read their gains and models, not modify them.
        accepts: which instances the factory handles (all by default); the others fall back to
            a :class:`ScenarioLoop`.

    Raises:
        InvalidParameterError: ``controller_type`` is not a Controller subclass.
    """
    if not (isinstance(controller_type, type) and issubclass(controller_type, Controller)):
        raise InvalidParameterError(
            "controller_type", controller_type, "expected a ctkit Controller subclass"
        )
    _REGISTRY[controller_type] = (factory, accepts)


class ControllerGroup(NamedTuple):
    """Scenarios whose controllers compute together.

    Attributes:
        indices: their positions in the batch ``(n,)``.
        controller: their batched controller.
    """

    indices: NDArray[np.intp]
    controller: BatchedController


def partition(
    controllers: Sequence[Controller], threads: int | None = None
) -> list[ControllerGroup]:
    """Group a batch's controllers: one batched controller per registered class, else a loop.

    Args:
        controllers: one controller per scenario.
        threads: the threads of the batched controllers' parallel dynamics (the CPU count).

    Returns:
        The groups, covering every scenario once, ordered by their first scenario.
    """
    members: dict[tuple[type[Controller], bool], list[int]] = {}
    for index, controller in enumerate(controllers):
        entry = _REGISTRY.get(type(controller))
        batched = entry is not None and (entry[1] is None or entry[1](controller))
        members.setdefault((type(controller), batched), []).append(index)
    groups = []
    for (kind, batched), indices in members.items():
        chosen = [controllers[i] for i in indices]
        group = _REGISTRY[kind][0](chosen, threads) if batched else ScenarioLoop(chosen)
        groups.append(ControllerGroup(np.asarray(indices, dtype=np.intp), group))
    return sorted(groups, key=lambda group: int(group.indices[0]))


class ControllerRowError(CtkitError, RuntimeError):
    """The controller of one row of a :class:`ScenarioLoop` raised (chained to its exception).

    Attributes:
        row: its row in the loop (the scenario's position among the loop's controllers).
        controller: the controller that raised.
        method: ``"compute"``, ``"advance"`` or ``"signals"``.
    """

    def __init__(self, row: int, controller: Controller, method: str) -> None:
        self.row, self.controller, self.method = row, controller, method
        super().__init__(f"row {row}: {type(controller).__name__}.{method}() raised")


class ScenarioLoop(BatchedController):
    """The fallback: each scenario's own :class:`Controller`, called one after the other.

    :func:`partition` gives it controllers of one class, whose signals it stacks.
    """

    def __init__(self, controllers: Sequence[Controller]) -> None:
        """Wrap the controllers (in scenario order, at least one)."""
        self.controllers = list(controllers)
        self.size = len(self.controllers)
        self.signal_names = tuple(self.controllers[0].signal_names)
        self._nv = self.controllers[0].nv
        self._running = [True] * self.size
        self._last: list[dict[str, FloatArray]] = [{} for _ in self.controllers]

    def stop(self, rows: Sequence[int]) -> None:
        """Stop calling these rows' controllers: τ = 0 and their last signals from now on."""
        for row in rows:
            self._running[int(row)] = False

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Reset every controller on a copy of its initial state."""
        for controller, q, v in zip(self.controllers, q0, v0, strict=True):
            controller.reset(t0, q.copy(), v.copy())

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """Each controller's τ_cmd on its own row of the batch."""
        tau = np.zeros((self.size, self._nv))
        for j, controller in enumerate(self.controllers):
            if not self._running[j]:
                continue
            try:
                out = controller.compute(t, q[j], v[j], JointSample(ref.q[j], ref.v[j], ref.a[j]))
            except Exception as exc:
                raise ControllerRowError(j, controller, "compute") from exc
            tau[j] = check_command(
                out, (self._nv,), f"{type(controller).__name__}.compute() result"
            )
        return tau

    def advance(self, dt: float, tau: FloatArray) -> None:
        """Advance every controller under its row of ``tau``."""
        for j, (controller, row) in enumerate(zip(self.controllers, tau, strict=True)):
            if not self._running[j]:
                continue
            try:
                controller.advance(dt, row)
            except Exception as exc:
                raise ControllerRowError(j, controller, "advance") from exc

    def signals(self) -> dict[str, FloatArray]:
        """The declared signals, stacked over the scenarios."""
        if not self.signal_names:
            return {}
        for j, controller in enumerate(self.controllers):
            if not self._running[j]:
                continue
            try:
                self._last[j] = controller.signals()
            except Exception as exc:
                raise ControllerRowError(j, controller, "signals") from exc
        values = self._last
        return {name: np.stack([np.asarray(v[name]) for v in values]) for name in self.signal_names}
