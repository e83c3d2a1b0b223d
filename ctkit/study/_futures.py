"""Gathering a study's batches from futures (Dask's or a local process pool's) as they finish."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from ctkit.study.table import StudyTable

__all__ = ["collect"]


def collect(
    futures: Mapping[Any, int],
    completed: Iterable[Any],
    finished: Callable[[int, StudyTable], None],
    cancel_queued: Callable[[], None],
) -> None:
    """Hand each batch's table to ``finished`` as its future completes.

    Args:
        futures: future -> the batch's index.
        completed: the futures in the order they complete (``as_completed``).
        finished: called with (index, table) for every batch that succeeded.
        cancel_queued: cancels the futures whose batch has not started.

    On a failure the batches not yet started are cancelled, those running are waited for and
    handed to ``finished`` as they complete, and then the first failure is raised.
    """
    failure: BaseException | None = None
    try:
        for future in completed:
            if future.cancelled():
                continue
            try:
                table = future.result()
            except Exception as exc:
                if failure is None:
                    failure = exc
                    cancel_queued()
                continue
            finished(futures[future], table)
    finally:
        for future in futures:
            if not future.done():
                future.cancel()
    if failure is not None:
        raise failure
