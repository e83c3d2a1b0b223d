"""`run_study`: run a study's batches — here, in local processes or on Dask — saving each one.

The scenarios are split into batches (:meth:`Study.batches`: those sharing the control period, at
most ``batch_size`` each); a batch is one :func:`ctkit.simulate_batch` call. With a ``directory``
every finished batch is written there (``batch-00003.csv``, atomically) next to a
``manifest.json`` naming the study's fingerprint, and a rerun of the same study loads the
finished batches instead of simulating them again: a study interrupted (Ctrl-C, a failure, a lost
Dask worker) resumes where it stopped.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from ctkit.batch import simulate_batch
from ctkit.exceptions import BatchSimulationError, CtkitError, InvalidParameterError
from ctkit.parallel import default_threads
from ctkit.study.spec import Study, nominal_robot, plant_for, setup_for
from ctkit.study.sweep import PARAMETERS
from ctkit.study.table import StudyTable, StudyTableError, metric_row

__all__ = ["StudyDirectoryError", "StudyError", "StudyResult", "run_batch", "run_study"]

_FORMAT = "ctkit-study/2"  # 2: names quoted in the batch files, factories described by code


class StudyError(CtkitError, RuntimeError):
    """A study stopped before every batch ran; the finished ones are saved (when a directory is).

    Attributes:
        table: the rows of the batches finished before (loaded or run), in scenario order;
            ``None`` when none finished.
    """

    def __init__(self, message: str, table: StudyTable | None = None) -> None:
        self.table = table
        super().__init__(message)


class StudyDirectoryError(CtkitError, ValueError):
    """A study directory cannot be used: another study's batches, no manifest, not a directory."""


@dataclass(frozen=True)
class StudyResult:
    """The outcome of :func:`run_study`.

    Attributes:
        table: one row per scenario, in scenario order.
        batches_run: the batches simulated by this call.
        batches_loaded: the batches read back from the directory (finished by an earlier run).
        wall_time: the call's wall-clock time [s].
        directory: where the batches are saved, or ``None``.
    """

    table: StudyTable
    batches_run: int
    batches_loaded: int
    wall_time: float
    directory: Path | None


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
    progress: bool = True,
    scheduler: str | None = None,
    client: Any = None,
    processes: int | None = None,
    threads: int | None = None,
    stream: IO[str] | None = None,
) -> StudyResult:
    """Run every batch of a study and gather the table.

    Args:
        study: the study.
        directory: where to save finished batches and resume from; nothing is saved when ``None``.
        progress: show a progress bar (on ``stream``).
        scheduler: a Dask scheduler's address (``"tcp://host:8786"``): run the batches there.
        client: an existing ``dask.distributed.Client`` instead of ``scheduler``.
        processes: run the batches in this many local worker processes (spawned; the study must
            pickle: controller factories defined at a module's top level). ``None``: in this
            process. Faster when plants differ per scenario (their ABA calls are serial).
        threads: threads of the parallel dynamics per batch; the CPU count in this process, 1 in
            worker processes and on Dask (the workers already run in parallel).
        stream: where the progress bar goes (standard error by default).

    Returns:
        The table and how many batches were run and loaded.

    Raises:
        InvalidParameterError: ``threads`` or ``processes`` is not a positive integer, both
            ``processes`` and Dask are asked for, or the study does not pickle for ``processes``.
        StudyDirectoryError: ``directory`` holds another study's batches.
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
    store = _Store(Path(directory), study, batches) if directory is not None else None
    tables: dict[int, StudyTable] = {}
    if store is not None:
        tables.update(store.load_finished())
    loaded = len(tables)
    pending = [(i, batch) for i, batch in enumerate(batches) if i not in tables]
    bar = _Progress(len(batches), len(study.scenarios), progress, stream or sys.stderr)
    bar.update(loaded, sum(len(batches[i]) for i in tables))

    def finished(index: int, table: StudyTable) -> None:
        if store is not None:
            store.save(index, table)
        tables[index] = table
        bar.update(len(tables), sum(len(batches[i]) for i in tables))

    dask_client = None
    if scheduler is not None or client is not None:
        from ctkit.study.dask_backend import connect

        dask_client = connect(scheduler, client)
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
        raise _stopped(exc, tables, len(batches), store) from exc
    finally:
        bar.close()
        if dask_client is not None and client is None:
            dask_client.close()
    return StudyResult(
        table=StudyTable.concatenate(tables[i] for i in sorted(tables)),
        batches_run=len(tables) - loaded,
        batches_loaded=loaded,
        wall_time=time.perf_counter() - started,
        directory=None if store is None else store.directory,
    )


def _stopped(
    exc: Exception, tables: dict[int, StudyTable], total: int, store: _Store | None
) -> StudyError:
    if store is None:
        where = "pass directory= to keep finished batches and resume"
    elif tables:
        where = f"they are saved in {store.directory}: run the study again to resume"
    else:
        where = f"run the study again to resume in {store.directory}"
    rows = "their rows are in .table, and " if tables else ""
    return StudyError(
        f"the study stopped after {len(tables)} of {total} batches "
        f"({type(exc).__name__}: {exc}); {rows}{where}",
        StudyTable.concatenate(tables[i] for i in sorted(tables)) if tables else None,
    )


class _Store:
    """The batch files and manifest of one study in one directory."""

    def __init__(self, directory: Path, study: Study, batches: list[list[int]]) -> None:
        self.directory = directory
        self.study = study
        self.batches = batches
        if directory.exists() and not directory.is_dir():
            raise StudyDirectoryError(
                f"directory {directory} is a file, not a directory: give a directory's path"
            )
        manifest = directory / "manifest.json"
        fingerprint = study.fingerprint()
        if manifest.is_file():
            saved = _read_manifest(manifest)
            if saved.get("format") != _FORMAT:
                raise StudyDirectoryError(
                    f"{directory} holds batches in format {saved.get('format')!r} (this ctkit "
                    f"writes {_FORMAT!r}): use another directory or empty this one"
                )
            if saved.get("fingerprint") != fingerprint:
                raise StudyDirectoryError(
                    f"{directory} holds another study (fingerprint {saved.get('fingerprint')!r}, "
                    f"this one {fingerprint!r}): use another directory or empty this one"
                )
            return
        if directory.is_dir() and any(directory.glob("batch-*.csv")):
            raise StudyDirectoryError(
                f"{directory} holds batch files but no manifest.json, so they cannot be matched "
                "to this study: use another directory or empty this one"
            )
        directory.mkdir(parents=True, exist_ok=True)
        content = {
            "format": _FORMAT,
            "fingerprint": fingerprint,
            "robot": study.robot,
            "scenarios": len(study.scenarios),
            "batches": batches,
        }
        _write_atomically(manifest, json.dumps(content, indent=1))

    def path(self, index: int) -> Path:
        return self.directory / f"batch-{index:05d}.csv"

    def load_finished(self) -> dict[int, StudyTable]:
        """The batches saved by earlier runs, each checked against the study's scenarios.

        A file that cannot be read as a table or holds no rows is not finished (its batch runs
        again and replaces it); one that holds other scenarios is another study's.

        Raises:
            StudyDirectoryError: a batch file's scenarios or parameters differ from the batch's.
        """
        tables: dict[int, StudyTable] = {}
        for index, batch in enumerate(self.batches):
            path = self.path(index)
            if not path.is_file():
                continue
            try:
                table = StudyTable.from_csv(path)
            except StudyTableError:
                continue
            if len(table) == 0:
                continue
            if not self._matches(table, batch):
                raise StudyDirectoryError(
                    f"{path} does not hold the scenarios {batch} of this study's batch {index}: "
                    "use another directory or empty this one"
                )
            tables[index] = table
        return tables

    def _matches(self, table: StudyTable, batch: list[int]) -> bool:
        """Whether ``table`` holds the scenarios of ``batch``, with this study's parameters."""
        if "scenario" not in table.columns or table["scenario"].tolist() != batch:
            return False
        for name in PARAMETERS:
            expected = [self.study.scenarios[i][name] for i in batch]
            if name not in table.columns or table[name].tolist() != expected:
                return False
        return True

    def save(self, index: int, table: StudyTable) -> None:
        temporary = self.path(index).with_suffix(".csv.part")
        table.to_csv(temporary)
        os.replace(temporary, self.path(index))


def _read_manifest(path: Path) -> dict[str, Any]:
    """The manifest's content.

    Raises:
        StudyDirectoryError: the file is not a study manifest (empty, not JSON, not an object).
    """
    try:
        content = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise StudyDirectoryError(
            f"{path} is not a study manifest ({exc}): delete it and the batch files next to it, "
            "or use another directory"
        ) from None
    if not isinstance(content, dict):
        raise StudyDirectoryError(
            f"{path} is not a study manifest (not a JSON object): delete it and the batch files "
            "next to it, or use another directory"
        )
    return content


def _write_atomically(path: Path, text: str) -> None:
    temporary = path.with_suffix(path.suffix + ".part")
    temporary.write_text(text, encoding="utf-8")
    os.replace(temporary, path)


class _Progress:
    """A one-line text progress bar: batches and scenarios done, elapsed time."""

    def __init__(self, batches: int, scenarios: int, enabled: bool, stream: IO[str]) -> None:
        self.batches, self.scenarios, self.enabled, self.stream = (
            batches,
            scenarios,
            enabled,
            stream,
        )
        self.started = time.perf_counter()
        self.shown = False

    def update(self, batches_done: int, scenarios_done: int) -> None:
        if not self.enabled:
            return
        width = 30
        filled = round(width * scenarios_done / self.scenarios)
        bar = "#" * filled + "." * (width - filled)
        elapsed = time.perf_counter() - self.started
        self.stream.write(
            f"\rstudy [{bar}] {batches_done}/{self.batches} batches, "
            f"{scenarios_done}/{self.scenarios} scenarios, {elapsed:.1f} s"
        )
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
