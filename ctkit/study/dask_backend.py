"""Running a study's batches on a Dask cluster (``dask.distributed``, an optional dependency).

Each pending batch is one task, ``run_batch(study, indices, threads)``; the study travels to the
workers pickled (cloudpickle: factories defined in scripts travel by value) and each worker loads
the robot by name once. Results come back as they finish and are saved by the caller, so a lost
worker or a failed batch leaves every finished batch on disk.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

from ctkit.exceptions import CtkitError
from ctkit.study._futures import collect
from ctkit.study.spec import Study
from ctkit.study.table import StudyTable

__all__ = ["MissingDependencyError", "connect", "run_on_dask"]


class MissingDependencyError(CtkitError, ImportError):
    """An optional dependency is not installed."""


def connect(scheduler: str | None, client: Any) -> Any:
    """The Dask client: ``client`` itself, or a new one connected to ``scheduler``.

    Raises:
        MissingDependencyError: ``dask.distributed`` is not installed.
    """
    try:
        from dask.distributed import Client
    except ImportError as exc:
        raise MissingDependencyError(
            "running a study on Dask needs dask.distributed: pip install 'ctkit[dask]' "
            "(or run it locally: leave scheduler and client unset)"
        ) from exc
    return client if client is not None else Client(scheduler)  # type: ignore[no-untyped-call]


def run_on_dask(
    client: Any,
    study: Study,
    pending: Sequence[tuple[int, list[int]]],
    finished: Callable[[int, StudyTable], None],
    threads: int,
) -> None:
    """Submit every pending batch and hand each result to ``finished`` as it arrives.

    On a failure the batches not yet started are cancelled, those running are waited for and
    handed to ``finished`` as they complete, and then the first failure is raised.
    """
    from dask.distributed import as_completed

    from ctkit.study.runner import run_batch

    futures = {
        client.submit(run_batch, study, batch, threads, pure=False): index
        for index, batch in pending
    }
    collect(
        futures,
        as_completed(futures),  # type: ignore[no-untyped-call]
        finished,
        lambda: _cancel_queued(client, futures),
    )


def _cancel_queued(client: Any, futures: Iterable[Any]) -> None:
    """Cancel the futures whose tasks no worker is processing yet."""
    running = {key for keys in client.processing().values() for key in keys}
    for future in futures:
        if not future.done() and future.key not in running:
            future.cancel()
