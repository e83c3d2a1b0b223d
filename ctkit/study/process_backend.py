"""Running a study's batches in local worker processes (the standard library's process pool).

Each pending batch is one task, ``run_batch(study, indices, threads)``, in a pool of ``processes``
workers started with ``spawn`` (a fresh interpreter each: Pinocchio's OpenMP threads do not
survive a ``fork``). The study travels to the workers pickled by the standard :mod:`pickle`, so its
controller factories must be importable by name: functions defined at a module's top level, not
lambdas or local functions (Dask's cloudpickle takes those); a script that runs a study this way
needs the ``if __name__ == "__main__":`` guard, since each worker imports it. Each worker loads
the robot by name once. Results come back as they finish and are saved by the caller.

Each worker dies with the process that started it: on Linux the kernel sends it SIGKILL when its
parent dies (``prctl(PR_SET_PDEATHSIG)``), and everywhere a watchdog thread waits on the parent's
sentinel (:func:`multiprocessing.parent_process`: a pipe that reaches end-of-file when the parent
dies) and exits the worker; the resource tracker, whose pipe the workers hold too, then exits as
well. A study whose process is killed leaves no idle workers behind.

Worth it when the batch's dynamics run serially: plants that differ per scenario (a payload
sweep) are one serial ABA call each, so two processes use two cores where one process uses one.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed

from ctkit.exceptions import InvalidParameterError
from ctkit.study._futures import collect
from ctkit.study.spec import Study
from ctkit.study.table import StudyTable

__all__ = ["exit_with_parent", "require_picklable", "run_in_processes"]

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def require_picklable(study: Study) -> None:
    """Check that the study can travel to a worker process.

    Raises:
        InvalidParameterError: the study does not pickle (a lambda or local function as a
            controller factory, say), or a factory lives in the ``__main__`` of an interactive
            session.
    """
    if getattr(sys.modules.get("__main__"), "__file__", None) is None:
        for name, factory in study.controllers.items():
            if getattr(getattr(factory, "func", factory), "__module__", None) == "__main__":
                raise InvalidParameterError(
                    f"controllers[{name!r}]",
                    factory,
                    "is defined in the __main__ of an interactive session (or python -c), "
                    "which worker processes cannot import: define it in a .py module and "
                    "import it, or run on Dask (cloudpickle sends it by value)",
                )
    try:
        pickle.dumps(study)
    except (pickle.PicklingError, AttributeError, TypeError) as exc:
        raise InvalidParameterError(
            "study",
            f"{type(exc).__name__}: {exc}",
            "worker processes need a study that pickles: define controller factories at the "
            "top level of a module (not lambdas or local functions), or run it on Dask",
        ) from exc


def run_in_processes(
    study: Study,
    pending: Sequence[tuple[int, list[int]]],
    finished: Callable[[int, StudyTable], None],
    processes: int,
    threads: int,
) -> None:
    """Run every pending batch in a pool of ``processes`` workers; ``finished`` gets each table.

    The study must pickle (:func:`require_picklable`). On a batch's exception the batches not
    yet started are cancelled, those running are waited for and handed to ``finished``, and the
    first failure is raised. A worker that dies breaks the whole pool: the batches still running
    then fail too (the finished ones are kept, and a rerun with a directory resumes).
    """
    from ctkit.study.runner import run_batch

    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(
        max_workers=processes,
        mp_context=context,
        initializer=exit_with_parent,
        initargs=(os.getpid(),),
    ) as pool:
        futures = {pool.submit(run_batch, study, batch, threads): index for index, batch in pending}
        collect(futures, as_completed(futures), finished, lambda: _cancel(futures))


def _cancel(futures: Iterable[Future[StudyTable]]) -> None:
    """Cancel the futures not started (cancelling a running one does nothing)."""
    for future in futures:
        future.cancel()


def exit_with_parent(parent: int) -> None:
    """Make this worker process exit as soon as its parent ``parent`` (a pid) dies.

    The initializer of every worker of :func:`run_in_processes`. On Linux the kernel kills the
    worker with SIGKILL when the parent dies (``prctl(PR_SET_PDEATHSIG)``); everywhere, a daemon
    thread waits for the parent's sentinel to close (or, without one, polls the parent's pid)
    and then ends the worker with ``os._exit``. A parent that died before this ran ends the
    worker at once.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the watchdog remains
            pass
    if os.getppid() != parent:  # died before the signal was asked for
        os._exit(1)
    watchdog = threading.Thread(
        target=_watch, args=(parent,), name="ctkit-parent-watchdog", daemon=True
    )
    watchdog.start()


def _watch(parent: int) -> None:
    """End this process when the parent dies (the body of the watchdog thread)."""
    process = multiprocessing.parent_process()
    sentinel = getattr(process, "sentinel", None)
    if sentinel is not None:
        multiprocessing.connection.wait([sentinel])
    else:  # pragma: no cover - every spawned worker has a parent sentinel
        while os.getppid() == parent:
            time.sleep(0.5)
    os._exit(1)
