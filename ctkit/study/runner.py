"""`run_study`: run a study's batches — here, in local processes or on Dask — saving each one.

The scenarios are split into batches (:meth:`Study.batches`: those sharing the control period, at
most ``batch_size`` each); a batch is one :func:`ctkit.simulate_batch` call, with each
scenario's sensors and delay (:meth:`Study.scenario_sensors`, :meth:`Study.scenario_delay`).
With a ``directory`` every finished batch is written there (``batch-00003.csv``, atomically)
next to a ``manifest.json`` naming the study's fingerprint, and a rerun of the same study loads the
finished batches instead of simulating them again: a study interrupted (Ctrl-C, a failure, a lost
Dask worker) resumes where it stopped. The directory is owned by one run at a time, its files
are checksummed, and its rows are streamed to disk (:mod:`ctkit.study.store`).
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from ctkit.exceptions import BatchSimulationError, CtkitError, InvalidParameterError
from ctkit.sim.lockstep import simulate_batch
from ctkit.sim.parallel import default_threads
from ctkit.sim.progress import ProgressBar
from ctkit.study.dask_backend import CONNECT_TIMEOUT, connect
from ctkit.study.spec import Study, nominal_robot, plant_for, setup_for
from ctkit.study.store import StudyDirectoryError, StudyResumeWarning, StudyStore, opened
from ctkit.study.table import StudyTable, metric_row

__all__ = [
    "StudyDirectoryError",
    "StudyError",
    "StudyResult",
    "StudyResumeWarning",
    "run_batch",
    "run_study",
]


class StudyError(CtkitError, RuntimeError):
    """A study stopped before every batch ran; the finished ones are saved (when a directory is).

    Attributes:
        table: the rows of the batches finished before (loaded or run), in scenario order;
            ``None`` when none finished.
    """

    def __init__(self, message: str, table: StudyTable | None = None) -> None:
        self.table = table
        super().__init__(message)


@dataclass(frozen=True)
class StudyResult:
    """The outcome of :func:`run_study`.

    Attributes:
        table: one row per scenario, in scenario order.
        batches_run: the batches simulated by this call.
        batches_loaded: the batches read back from the directory (finished by an earlier run).
        wall_time: the call's wall-clock time [s].
        directory: where the batches are saved, or ``None``.
        batches_rerun: batch index -> why it ran again: finished by an earlier run, but its file
            was found missing, unreadable, truncated or altered (also warned about).
    """

    table: StudyTable
    batches_run: int
    batches_loaded: int
    wall_time: float
    directory: Path | None
    batches_rerun: Mapping[int, str] = field(default_factory=dict)


def run_batch(study: Study, indices: Sequence[int], threads: int | None = None) -> StudyTable:
    """Simulate one batch of a study's scenarios in lockstep and tabulate them.

    Args:
        study: the study.
        indices: the scenarios of the batch (sharing ``dt``).
        threads: threads of the parallel dynamics (the CPU count by default).

    Returns:
        One row per scenario: ``scenario`` (its index), its parameters, ``status``, metrics.

    Raises:
        BatchSimulationError: a scenario's controller or disturbance failed; ``scenarios`` are
            the study's scenario indices, ``results`` the batch's partial results.
    """
    nominal = nominal_robot(study.robot)
    scenarios = [study.scenarios[i] for i in indices]
    cache: dict[tuple[float, ...], Any] = {}
    plants = [plant_for(nominal, s, cache) for s in scenarios]
    controllers = [
        study.controllers[str(s["controller"])](setup_for(nominal, plant, s))
        for s, plant in zip(scenarios, plants, strict=True)
    ]
    reference = study.default_reference(nominal)
    q0 = study.initial_position(nominal)
    try:
        results = simulate_batch(
            plants,
            controllers,
            reference,
            study.duration,
            dt=float(scenarios[0]["dt"]),
            q0s=None if q0 is None else [q0] * len(scenarios),
            disturbances=[float(s["disturbance"]) or None for s in scenarios],
            torque_limit=study.torque_limit,
            friction=study.friction,
            sensors=[study.scenario_sensors(i) for i in indices],
            delay=[study.scenario_delay(i) for i in indices],
            integrator=study.integrator,
            plant_dt=study.plant_dt,
            max_state=study.max_state,
            threads=threads,
        )
    except BatchSimulationError as exc:  # its scenarios are positions in this batch
        failed = [int(indices[b]) for b in exc.scenarios]
        raise BatchSimulationError(
            f"study scenarios {failed} (positions {exc.scenarios} of the batch): {exc}",
            failed,
            exc.results,
            exc.result,
        ) from exc
    return StudyTable.from_rows(
        [
            {"scenario": index, **s, **metric_row(result)}
            for index, s, result in zip(indices, scenarios, results, strict=True)
        ]
    )


def run_study(
    study: Study,
    *,
    directory: str | os.PathLike[str] | None = None,
    progress: bool | None = None,
    scheduler: str | None = None,
    client: Any = None,
    processes: int | None = None,
    threads: int | None = None,
    stream: IO[str] | None = None,
    connect_timeout: float = CONNECT_TIMEOUT,
) -> StudyResult:
    """Run every batch of a study and gather the table.

    With a ``directory``, the study owns it while it runs (a lock: a second run into it, of this
    study or another, is refused with :class:`StudyDirectoryError`), each finished batch is
    written there atomically with its checksum in the manifest, and the rows are not kept in
    memory: the table is read back from the files at the end, so memory does not grow with the
    number of batches. A rerun loads the finished batches; one found damaged (missing,
    unreadable, truncated, altered) runs again, with a :class:`StudyResumeWarning` saying which
    and why (see :mod:`ctkit.study.store`).

    Args:
        study: the study.
        directory: where to save finished batches and resume from; nothing is saved when ``None``.
        progress: show a progress bar on ``stream``; ``None`` (the default): only when
            ``stream`` is a terminal and ``CTKIT_PROGRESS`` is not ``0``, as every ctkit bar.
        scheduler: a Dask scheduler's address (``"tcp://host:8786"``): run the batches there.
        client: an existing ``dask.distributed.Client`` instead of ``scheduler``.
        processes: run the batches in this many local worker processes (spawned; the study must
            pickle: controller factories defined at a module's top level). ``None``: in this
            process. Faster when plants differ per scenario (their ABA calls are serial). The
            workers exit when this process dies.
        threads: threads of the parallel dynamics per batch; the CPU count in this process, 1 in
            worker processes and on Dask (the workers already run in parallel).
        stream: where the progress bar goes (standard error by default).
        connect_timeout: how long to wait for the Dask scheduler at ``scheduler`` [s]: to
            connect, and for its handshake (a server there that stays silent or is no Dask
            scheduler is refused at once or after this time).

    Returns:
        The table and how many batches were run, loaded, and found damaged and run again.

    Raises:
        InvalidParameterError: ``threads`` or ``processes`` is not a positive integer, both
            ``processes`` and Dask are asked for, the study does not pickle for ``processes``,
            ``scheduler`` is not a valid address, or ``connect_timeout`` is not a positive
            number.
        SchedulerConnectionError: no Dask scheduler answers at ``scheduler`` within
            ``connect_timeout`` (nothing listens, a silent server, another kind of server, an
            ``inproc://`` address of no scheduler in this process).
        StudyDirectoryError: ``directory`` is in use by another run (of this study or
            another), holds another study's batches, or cannot be written while batches remain
            to run there (a finished study reloads from a read-only directory).
        StudyError: a batch failed or a worker was lost; the finished batches are saved in
            ``directory`` and a rerun resumes from them.
        MissingDependencyError: Dask is asked for but not installed.
    """
    started = time.perf_counter()
    for name, value in (("threads", threads), ("processes", processes)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1
        ):
            raise InvalidParameterError(name, value, "must be a positive integer (or None)")
    if processes is not None and (scheduler is not None or client is not None):
        raise InvalidParameterError(
            "processes", processes, "give either local processes or a Dask scheduler/client"
        )
    if processes is not None:
        from ctkit.study.process_backend import require_picklable

        require_picklable(study)
    batches = study.batches()
    with contextlib.ExitStack() as resources:
        dask_client = None
        if scheduler is not None or client is not None:
            dask_client = connect(scheduler, client, connect_timeout)
            if client is None:
                resources.callback(dask_client.close)
        store = resources.enter_context(
            opened(None if directory is None else Path(directory), study, batches)
        )
        return _run(
            study, batches, store, dask_client, processes, threads, progress, stream, started
        )
    raise AssertionError("unreachable")  # pragma: no cover - the with block returns


def _run(
    study: Study,
    batches: list[list[int]],
    store: StudyStore | None,
    dask_client: Any,
    processes: int | None,
    threads: int | None,
    progress: bool | None,
    stream: IO[str] | None,
    started: float,
) -> StudyResult:
    """The body of :func:`run_study`, once the directory is owned and Dask is connected."""
    rerun: dict[int, str] = {}
    done: set[int] = set()
    tables: dict[int, StudyTable] = {}  # the rows, when there is no directory to stream them to
    if store is not None:
        rerun = store.load_finished()
        done.update(store.finished())
    loaded = len(done)
    pending = [(i, batch) for i, batch in enumerate(batches) if i not in done]
    # the one progress bar of ctkit: off unless asked for or on a terminal (CTKIT_PROGRESS=0: off)
    bar = ProgressBar(
        len(study.scenarios),
        "study",
        enabled=progress,
        stream=stream,
        delay=0.0 if progress else 0.5,
    )
    scenarios_done = sum(len(batches[i]) for i in done)

    def show() -> None:
        bar.update(
            scenarios_done,
            f"{len(done)}/{len(batches)} batches, "
            f"{scenarios_done}/{len(study.scenarios)} scenarios",
        )

    show()

    def finished(index: int, table: StudyTable) -> None:
        nonlocal scenarios_done
        if store is not None:
            store.save(index, table)  # streamed to disk, not kept
        else:
            tables[index] = table
        done.add(index)
        scenarios_done += len(batches[index])
        show()

    try:
        if dask_client is not None:
            from ctkit.study.dask_backend import run_on_dask

            run_on_dask(dask_client, study, pending, finished, 1 if threads is None else threads)
        elif processes is not None:
            from ctkit.study.process_backend import run_in_processes

            count = 1 if threads is None else threads
            run_in_processes(study, pending, finished, int(processes), count)
        else:
            count = default_threads() if threads is None else threads
            for index, batch in pending:
                finished(index, run_batch(study, batch, count))
    except Exception as exc:
        bar.close()
        raise _stopped(exc, _gather(done, tables, store), len(done), len(batches), store) from exc
    bar.close()
    return StudyResult(
        table=_gather(done, tables, store),
        batches_run=len(done) - loaded,
        batches_loaded=loaded,
        wall_time=time.perf_counter() - started,
        directory=None if store is None else store.directory,
        batches_rerun=rerun,
    )


def _gather(done: set[int], tables: dict[int, StudyTable], store: StudyStore | None) -> StudyTable:
    """The rows of the finished batches in scenario order: from memory, or read back from disk."""
    indices = sorted(done)
    if store is None:
        return StudyTable.concatenate(tables[i] for i in indices)
    return StudyTable.concatenate(store.read(indices))


def _stopped(
    exc: Exception, table: StudyTable, finished: int, total: int, store: StudyStore | None
) -> StudyError:
    if store is None:
        where = "pass directory= to keep finished batches and resume"
    elif finished:
        where = f"they are saved in {store.directory}: run the study again to resume"
    else:
        where = f"run the study again to resume in {store.directory}"
    rows = "their rows are in .table, and " if finished else ""
    return StudyError(
        f"the study stopped after {finished} of {total} batches "
        f"({type(exc).__name__}: {exc}); {rows}{where}",
        table if finished else None,
    )
