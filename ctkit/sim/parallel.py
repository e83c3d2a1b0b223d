"""`ModelBatch`: the dynamics of B scenarios at once, through Pinocchio's parallel algorithms.

Each scenario of a lockstep batch has its own :class:`~ctkit.model.RobotModel` (a payload, scaled or
perturbed inertias). Pinocchio's ``rneaInParallel`` and ``abaInParallel`` evaluate one model on the
columns of ``(nq, B)`` matrices with ``threads`` OpenMP threads; their ``ModelPool`` holds one copy
of that model per thread, not one model per column. So scenarios whose models are equal (the same
object, or ``pin.Model ==``) form a group, and each group costs one parallel call per evaluation:

    a[:, g] = ABA_g(q[:, g], v[:, g], τ[:, g]),    τ[:, g] = RNEA_g(q[:, g], v[:, g], a[:, g]).

``abaInParallel`` uses the WORLD convention of ABA, ``ctkit.simulate`` Pinocchio's default (LOCAL):
the two agree to round-off (about 1e-15 relative), not bit for bit.

Arrays here have the batch axis first, ``(B, nq)`` and ``(B, nv)``, C-contiguous; their transposes
are the column-major ``(nq, B)`` matrices Pinocchio reads and writes without copying.

Threads are a ceiling, not an order. An OpenMP region ends when its slowest thread does. So on a
machine whose cores are busy with other work, two threads can be many times slower than one: the
second thread waits for a core. Each group therefore times its calls with one thread and with
all of them over a few calls now and then (every 512 calls, less often while one thread keeps
winning) and keeps the faster; between trials, the many-thread pool is kept while its last 64
calls took no longer than 64 calls of one thread would have. The result is the same either way,
because every column is computed alone.
"""

from __future__ import annotations

import math
import os
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.model import RobotModel

__all__ = ["ModelBatch", "default_threads", "resolve_threads"]

_WORLD = pin.Convention.WORLD
_PER_THREAD = 16
"""The fewest scenarios per thread: below, a thread costs more to start and join than it saves."""
_RETUNE_EVERY = 512  # calls between two trials of the thread counts
_RETUNE_MAX = 16384  # the longest wait after one thread kept winning
_TRIAL_CALLS = 8  # calls per trial, alternating the candidates
_WATCH = 64  # the n-thread calls watched between trials; also the calls to the trial after leaving


def default_threads() -> int:
    """The number of threads for the parallel algorithms: the machine's CPU count."""
    return max(1, os.cpu_count() or 1)


def resolve_threads(threads: int | None) -> int:
    """The thread count ``threads`` asks for: itself, or :func:`default_threads` for ``None``.

    Raises:
        InvalidParameterError: ``threads`` is not a positive integer (nor ``None``).
    """
    if threads is not None and (
        isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1
    ):
        raise InvalidParameterError(
            "threads", threads, "must be a positive integer (None: the CPU count)"
        )
    return default_threads() if threads is None else int(threads)


class _Group:
    """Scenarios sharing one model (two or more): their indices and Pinocchio pools of that model.

    A scenario whose model no other shares is not a group: it calls the serial algorithm on its
    row instead (the same arithmetic: ABA in the WORLD convention, RNEA), without a pool's
    dispatch and the gather and scatter.
    """

    __slots__ = ("indices", "tuners", "whole")

    def __init__(self, model: RobotModel, indices: list[int], threads: int, size: int) -> None:
        self.indices: NDArray[np.intp] = np.asarray(indices, dtype=np.intp)
        self.whole = len(indices) == size
        most = max(1, min(threads, len(indices) // _PER_THREAD))
        counts = sorted({1, most})
        self.tuners = {
            name: _ThreadChoice([pin.ModelPool(model.model, n) for n in counts])
            for name in ("aba", "rnea")
        }


class _ThreadChoice:
    """The faster of a group's pools (1 thread, n threads), tried now and then and watched.

    A trial alternates the pools over a few calls and keeps the one of lower median time: a
    median, because one call in a few hundred waits for a core that the host gave to other work
    for a time slice (measured on this 2-core VM, idle: 0.3 % of two-thread ABA calls over the
    batch of 256 took 0.6 to 5 ms instead of 0.23 ms). The next trial comes 512 calls later;
    each time one thread wins again, the wait doubles (up to 16384 calls).

    Between trials the chosen n-thread pool is watched over its last 64 calls. While together
    they took no longer than 64 calls of one thread (the last trial's median), it is kept: a lone
    stall costs less than the 64 calls of one thread that leaving would cost. Once they took
    longer — the other cores are busy, and every OpenMP region waits for its slowest thread —
    the choice switches to one thread at once, and tries again 64 calls later, then twice as
    late with each switch in a row (a load that trials do not see, because it comes and goes,
    costs less and less); the streak ends when n threads run a whole interval without a switch.
    """

    __slots__ = (
        "best",
        "calls",
        "interval",
        "next_trial",
        "pools",
        "reference",
        "samples",
        "spent",
        "switches",
        "window",
    )

    def __init__(self, pools: list[pin.ModelPool]) -> None:
        self.pools = pools
        self.best = len(pools) - 1
        self.calls = 0
        self.next_trial = 0
        self.interval = _RETUNE_EVERY
        self.reference = math.inf  # the median one-thread call of the last trial [s]
        self.switches = 0  # switches to one thread in a row
        self.samples: list[list[float]] = [[] for _ in pools]
        self.window: deque[float] = deque(maxlen=_WATCH)  # the last n-thread calls [s]
        self.spent = 0.0  # their sum [s]

    def call(
        self, parallel: Any, q: FloatArray, v: FloatArray, x: FloatArray, out: FloatArray
    ) -> None:
        """``parallel(threads, pool, q, v, x, out)`` on the chosen pool, timing what it watches."""
        if len(self.pools) == 1:
            parallel(self.pools[0].size(), self.pools[0], q, v, x, out)
            return
        phase = self.calls - self.next_trial
        self.calls += 1
        trial = 0 <= phase < _TRIAL_CALLS
        index = phase % len(self.pools) if trial else self.best
        pool = self.pools[index]
        if index == 0 and not trial:
            parallel(1, pool, q, v, x, out)
            return
        start = time.perf_counter()
        parallel(pool.size(), pool, q, v, x, out)
        elapsed = time.perf_counter() - start
        if trial:
            self.samples[index].append(elapsed)
            if phase == _TRIAL_CALLS - 1:
                medians = [float(np.median(s)) for s in self.samples]
                self.reference = medians[0]
                self._settle(int(np.argmin(medians)), self.next_trial, switched=False)
            return
        if len(self.window) == _WATCH:
            self.spent -= self.window[0]
        self.window.append(elapsed)
        self.spent += elapsed
        if self.spent > _WATCH * self.reference:
            self._settle(0, self.calls, switched=True)

    def _settle(self, best: int, since: int, switched: bool) -> None:
        """Use pool ``best`` until the next trial, an interval after call ``since``.

        After a switch to one thread, the next trial comes soon (64 calls: the load may pass)
        and twice as late with each further switch in a row; a streak of switches ends when n
        threads run a whole interval without one. After a trial won by one thread, the next
        comes twice as late as the last time; after a win of n threads, 512 calls later.
        """
        if switched:
            self.switches += 1
            self.interval = min(_WATCH << (self.switches - 1), _RETUNE_MAX)
        else:
            if self.best:  # n threads ran until this trial without a switch: the load passed
                self.switches = 0
            self.interval = min(2 * self.interval, _RETUNE_MAX) if best == 0 else _RETUNE_EVERY
        self.best = best
        self.samples = [[] for _ in self.pools]
        self.window.clear()
        self.spent = 0.0
        self.next_trial = since + self.interval


def _aba(
    model: pin.Model, data: pin.Data, q: FloatArray, v: FloatArray, tau: FloatArray
) -> FloatArray:
    """ABA of one scenario in the convention of ``abaInParallel`` (WORLD)."""
    return pin.aba(model, data, q, v, tau, _WORLD)  # type: ignore[no-any-return]


class ModelBatch:
    """The batched dynamics of B scenarios, each with its own robot model.

    Attributes:
        models: the B models, in scenario order.
        size: B.
        nq: configuration size (shared).
        nv: velocity size (shared).
        is_euclidean: whether nq == nv (configurations add like vectors).
        threads: the most threads per parallel call (a group of n scenarios uses at most n/16, and
            one thread when that is faster: see the module's notes).
        group_count: how many distinct models the batch holds (one parallel call each).
    """

    def __init__(self, models: Sequence[RobotModel], threads: int | None = None) -> None:
        """Group equal models and build one Pinocchio pool per group.

        Args:
            models: one model per scenario (at least one); all of one structure (nq, nv).
            threads: the threads per parallel call; :func:`default_threads` by default.

        Raises:
            InvalidParameterError: no model, a model that is not a RobotModel, or threads < 1.
            ShapeError: the models differ in nq or nv.
        """
        if not models:
            raise InvalidParameterError("models", models, "a batch needs at least one scenario")
        for index, model in enumerate(models):
            if not isinstance(model, RobotModel):
                raise InvalidParameterError(f"models[{index}]", model, "expected a RobotModel")
            if (model.nq, model.nv) != (models[0].nq, models[0].nv):
                raise ShapeError(
                    f"models[{index}]",
                    f"nq = {models[0].nq}, nv = {models[0].nv} like models[0]",
                    f"nq = {model.nq}, nv = {model.nv}",
                )
        count = resolve_threads(threads)
        self.models = list(models)
        self.size = len(models)
        self.nq, self.nv = models[0].nq, models[0].nv
        self.is_euclidean = models[0].is_euclidean
        self.threads = count
        partition = _equal_model_groups(self.models)
        self._groups = [
            _Group(models[members[0]], members, count, self.size)
            for members in partition
            if len(members) > 1
        ]
        # the scenarios alone with their model: (row, Pinocchio model, its data)
        self._alone = [
            (members[0], model, model.createData())
            for members in partition
            if len(members) == 1
            for model in [models[members[0]].model]
        ]
        self.group_count = len(partition)

    def forward_dynamics(self, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
        """The accelerations a = M(q)⁻¹ (τ − N(q, v)) [rad/s²], shape ``(B, nv)``, by ABA."""
        return self._evaluate("aba", pin.abaInParallel, _aba, q, v, tau)

    def inverse_dynamics(self, q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
        """τ = M(q) a + N(q, v) per scenario [N·m], shape ``(B, nv)``, by RNEA."""
        return self._evaluate("rnea", pin.rneaInParallel, pin.rnea, q, v, a)

    def _evaluate(
        self, name: str, parallel: Any, serial: Any, q: FloatArray, v: FloatArray, x: FloatArray
    ) -> FloatArray:
        out = np.empty((self.size, self.nv))
        for group in self._groups:
            if group.whole:
                group.tuners[name].call(parallel, q.T, v.T, x.T, out.T)
            else:
                index = group.indices
                part = np.empty((len(index), self.nv))
                group.tuners[name].call(parallel, q[index].T, v[index].T, x[index].T, part.T)
                out[index] = part
        for b, model, data in self._alone:
            out[b] = serial(model, data, q[b], v[b], x[b])
        return out

    def integrate(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """The configurations q ⊕ dq, shape ``(B, nq)`` (``q + dq`` when nq == nv)."""
        if self.is_euclidean:
            return q + dq
        return np.stack(
            [m.unchecked.integrate(qi, di) for m, qi, di in zip(self.models, q, dq, strict=True)]
        )

    def difference(self, q0: FloatArray, q1: FloatArray) -> FloatArray:
        """The tangent vectors q1 ⊖ q0, shape ``(B, nv)`` (``q1 − q0`` when nq == nv)."""
        if self.is_euclidean:
            return q1 - q0
        return np.stack(
            [m.unchecked.difference(a, b) for m, a, b in zip(self.models, q0, q1, strict=True)]
        )


def _equal_model_groups(models: list[RobotModel]) -> list[list[int]]:
    """Partition scenario indices by equal Pinocchio models.

    The same object is one model at once; distinct objects are compared by a hash of their
    inertias and gravity, then ``==``.
    """
    by_object: dict[int, list[int]] = {}
    for index, model in enumerate(models):
        by_object.setdefault(id(model), []).append(index)
    groups: dict[bytes, list[list[int]]] = {}
    for members in by_object.values():
        model = models[members[0]]
        key = model.inertial_parameters().tobytes() + model.gravity_world.tobytes()
        candidates = groups.setdefault(key, [])
        for group in candidates:
            if models[group[0]].model == model.model:
                group.extend(members)
                break
        else:
            candidates.append(list(members))
    ordered = [sorted(group) for candidates in groups.values() for group in candidates]
    return sorted(ordered, key=lambda members: members[0])
