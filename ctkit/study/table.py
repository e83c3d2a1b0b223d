"""`StudyTable`: one row per scenario — its parameters, its status and its metrics — and plots.

Metric columns come from :meth:`ctkit.SimulationResult.metrics` over the whole run:

* per joint, ``<metric>:<joint>`` for every field of :class:`ctkit.Metrics`;
* summaries over the joints: ``rms_error`` = √(mean_j rms_error_j²) [rad], ``max_abs_error``
  [rad], ``peak_torque`` [N·m], ``rms_torque`` [N·m] (root-mean-square over joints),
  ``settling_time`` [s] and ``time_in_saturation`` [s] (the worst joint), and
  ``final_max_abs_error``, the largest |e| over the final 10 % of the run [rad] (what is left of
  the error: small when the loop is stable, growing when it is not), and likewise
  ``final_max_abs_velocity_error`` [rad/s].

A diverged scenario keeps the metrics of its run up to divergence, with status ``"diverged"``.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ctkit.atomic import atomic_writer, write_text
from ctkit.exceptions import CtkitError, InvalidParameterError
from ctkit.result import Metrics, SimulationResult

__all__ = ["StudyTable", "StudyTableError", "metric_row"]

_PER_JOINT = tuple(name for name, _ in Metrics.ROWS)  # every per-joint field, in table order
_SUMMARY = {
    "rms_error": "rms",
    "max_abs_error": "max",
    "rms_torque": "rms",
    "peak_torque": "max",
    "settling_time": "max",
    "time_in_saturation": "max",
}

_UNITS = {
    "rms_error": "rad",
    "max_abs_error": "rad",
    "final_max_abs_error": "rad",
    "final_max_abs_velocity_error": "rad/s",
    "rms_torque": "N·m",
    "peak_torque": "N·m",
    "settling_time": "s",
    "time_in_saturation": "s",
    "payload": "kg",
    "omega_n": "rad/s",
    "dt": "s",
    "disturbance": "N·m",
    "delay": "control periods",
}


_TEXT_COLUMNS = ("controller", "status")  # names in every study table


class StudyTableError(CtkitError, ValueError):
    """A CSV file is not a study table."""


def metric_row(result: SimulationResult) -> dict[str, Any]:
    """The status and metric columns of one scenario's result."""
    row: dict[str, Any] = {"status": result.status, "steps": len(result.t)}
    if len(result.t) == 0:
        return row
    metrics: Metrics = result.metrics()
    for name, kind in _SUMMARY.items():
        values = np.asarray(getattr(metrics, name))
        row[name] = float(np.sqrt(np.mean(values**2))) if kind == "rms" else float(values.max())
    final = result.t >= result.t[-1] - 0.1 * (result.t[-1] - result.t[0]) - 1e-12
    row["final_max_abs_error"] = float(np.abs(result.error[final]).max())
    row["final_max_abs_velocity_error"] = float(np.abs(result.velocity_error[final]).max())
    for name in _PER_JOINT:
        for joint, value in zip(metrics.joint_names, getattr(metrics, name), strict=True):
            row[f"{name}:{joint}"] = float(value)
    return row


@dataclass(frozen=True)
class StudyTable:
    """Columns of equal length: numbers as float arrays, names (controller, status) as str.

    Attributes:
        columns: column name -> values ``(rows,)``, in column order.
    """

    columns: Mapping[str, np.ndarray]

    @classmethod
    def from_rows(cls, rows: Sequence[Mapping[str, Any]]) -> StudyTable:
        """Build from row mappings; a column missing in a row is NaN (or "" for names)."""
        names: dict[str, None] = {}
        for row in rows:
            names.update(dict.fromkeys(row))
        columns: dict[str, np.ndarray] = {}
        for name in names:
            values = [row.get(name) for row in rows]
            if any(isinstance(v, str) for v in values):
                columns[name] = np.array(
                    ["" if v is None else str(v) for v in values], dtype=object
                )
            else:
                columns[name] = np.array(
                    [math.nan if v is None else float(v) for v in values], dtype=np.float64
                )
        return cls(columns)

    @classmethod
    def concatenate(cls, tables: Iterable[StudyTable]) -> StudyTable:
        """The rows of several tables, sorted by the ``scenario`` column when there is one.

        Column by column (no per-row objects, so a study's 10 000 rows cost their arrays only):
        the columns are those of the tables with rows, in order of appearance; a table without
        one of them gets NaN (or ``""`` for a column of names) there, and a numeric column
        joined with names becomes names, as :meth:`from_rows` makes them. The sort is stable.
        """
        parts = [table for table in tables if len(table)]
        order = None
        if parts and all("scenario" in table.columns for table in parts):
            scenarios = np.concatenate([np.asarray(t.columns["scenario"]) for t in parts])
            order = np.argsort(scenarios, kind="stable")
        sequence = list(range(len(parts)))
        if order is not None:  # columns appear in the order the sorted rows bring them
            rank = np.empty_like(order)
            rank[order] = np.arange(len(order))
            starts = np.cumsum([0] + [len(table) for table in parts])
            first = [int(rank[starts[i] : starts[i + 1]].min()) for i in sequence]
            sequence.sort(key=first.__getitem__)
        names: dict[str, None] = {}
        for i in sequence:
            names.update(dict.fromkeys(parts[i].columns))
        columns: dict[str, np.ndarray] = {}
        for name in names:
            text = any(
                name in table.columns and table.columns[name].dtype == object for table in parts
            )
            pieces = []
            for table in parts:
                values = table.columns.get(name)
                if values is None:
                    pieces.append(
                        np.full(len(table), "", dtype=object)
                        if text
                        else np.full(len(table), math.nan)
                    )
                elif text and values.dtype != object:
                    pieces.append(np.array([str(float(v)) for v in values], dtype=object))
                else:
                    pieces.append(values if text else values.astype(np.float64, copy=False))
            joined = np.concatenate(pieces)
            columns[name] = joined if order is None else joined[order]
        return cls(columns)

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def __getitem__(self, name: str) -> np.ndarray:
        """One column.

        Raises:
            InvalidParameterError: no column of that name (the message lists them).
        """
        try:
            return self.columns[name]
        except KeyError:
            raise InvalidParameterError(
                "column", name, f"not one of {list(self.columns)}"
            ) from None

    def rows(self) -> list[dict[str, Any]]:
        """The rows as dicts (floats and str)."""
        items = list(self.columns.items())
        return [
            {
                name: (values[i] if values.dtype == object else float(values[i]))
                for name, values in items
            }
            for i in range(len(self))
        ]

    def where(self, **equal: Any) -> StudyTable:
        """The rows whose columns equal the given values, e.g. ``where(controller="exact CT")``."""
        mask = np.ones(len(self), dtype=bool)
        for name, value in equal.items():
            mask &= self[name] == value
        return StudyTable({name: values[mask] for name, values in self.columns.items()})

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the table as CSV (:meth:`to_csv_text`), atomically: the file is whole or absent.

        The text goes to a temporary file that is synced and renamed over ``path``
        (:func:`ctkit.atomic.atomic_writer`).
        """
        return write_text(path, self.to_csv_text())

    def to_csv_text(self) -> str:
        r"""The table as CSV text: names quoted, numbers bare (their exact shortest repr).

        The quoting is the column's type, so :meth:`from_csv_text` gives back the same table: a
        controller named ``"1"`` stays a name. Lines end with ``\r\n`` (the csv module's).
        """
        names = list(self.columns)
        buffer = io.StringIO(newline="")
        writer = csv.writer(buffer, quoting=csv.QUOTE_NONNUMERIC)
        writer.writerow(names)
        columns = [
            values.tolist() if values.dtype == object else values.astype(np.float64).tolist()
            for values in self.columns.values()
        ]
        writer.writerows(zip(*columns, strict=True))
        return buffer.getvalue()

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str]) -> StudyTable:
        """Read a table written by :meth:`to_csv` (see :meth:`from_csv_text`).

        Raises:
            StudyTableError: the file cannot be read, is not UTF-8 text, is empty, or its rows
                do not match its header.
        """
        source = Path(path)
        try:
            data = source.read_bytes()
        except OSError as exc:
            raise StudyTableError(f"{source}: cannot be read ({exc})") from exc
        return cls.from_csv_bytes(data, str(source))

    @classmethod
    def from_csv_bytes(cls, data: bytes, source: str = "<bytes>") -> StudyTable:
        """Read a table from the bytes of a CSV file (UTF-8), as :meth:`from_csv_text`.

        Raises:
            StudyTableError: the bytes are not UTF-8, or not a study table.
        """
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise StudyTableError(f"{source}: not UTF-8 text ({exc})") from None
        return cls.from_csv_text(text, source)

    @classmethod
    def from_csv_text(cls, text: str, source: str = "<text>") -> StudyTable:
        """Read a table written by :meth:`to_csv_text`: quoted fields are names, bare ones numbers.

        A text without quoted names (written by an older ctkit or another program) is read with
        every column numeric that parses as numbers, except the name columns ``controller`` and
        ``status``.

        Args:
            text: the CSV text.
            source: where it comes from, for the messages.

        Raises:
            StudyTableError: the text is empty, not CSV, or its rows do not match its header.
        """
        try:
            try:
                lines: list[list[Any]] = list(
                    csv.reader(io.StringIO(text, newline=""), quoting=csv.QUOTE_NONNUMERIC)
                )
                typed = True
            except ValueError:  # a bare field that is not a number: no quoting by type
                lines = list(csv.reader(io.StringIO(text, newline="")))
                typed = False
        except csv.Error as exc:
            raise StudyTableError(f"{source}: not CSV ({exc})") from None
        if not lines:
            raise StudyTableError(f"{source}: empty file, not a study table")
        header, body = [str(name) for name in lines[0]], lines[1:]
        if any(len(line) != len(header) for line in body):
            raise StudyTableError(f"{source}: a row's length differs from the header's")
        columns: dict[str, np.ndarray] = {}
        for j, name in enumerate(header):
            values = [line[j] for line in body]
            columns[name] = _typed(values) if typed else _untyped(name, values)
        return cls(columns)

    def plot(
        self,
        x: str,
        metrics: Sequence[str] = ("rms_error", "peak_torque"),
        *,
        by: str = "controller",
        path: str | os.PathLike[str] | None = None,
        title: str | None = None,
        log_y: bool = False,
    ) -> Any:
        """Plot metrics against a parameter, one line per value of ``by``, one panel per metric.

        Points are averaged over the rows sharing ``x`` and ``by`` (the other parameters); a
        diverged scenario is drawn as a cross.

        Returns:
            The matplotlib ``Figure`` (written to ``path`` as PNG when given).
        """
        from ctkit.plotting import new_figure

        figure = new_figure(7, 2.8 * len(metrics))
        axes = figure.subplots(len(metrics), 1, sharex=True, squeeze=False)
        groups = sorted(set(self[by].tolist()), key=str)
        for axis, metric in zip(axes[:, 0], metrics, strict=True):
            for group in groups:
                part = self.where(**{by: group})
                xs = np.unique(part[x])
                ys = [float(np.nanmean(part[metric][part[x] == value])) for value in xs]
                (line,) = axis.plot(xs, ys, marker="o", label=str(group))
                if "status" in part.columns:
                    bad = part["status"] != "completed"
                    axis.plot(
                        part[x][bad], part[metric][bad], "x", color=line.get_color(), markersize=9
                    )
            axis.set_ylabel(_label(metric))
            if log_y:
                axis.set_yscale("log")
            axis.grid(True, alpha=0.3)
        axes[0, 0].legend(title=by)
        axes[-1, 0].set_xlabel(_label(x))
        if title:
            figure.suptitle(title)
        if path is not None:
            target = Path(path)
            with atomic_writer(target, "wb") as handle:  # whole or absent, as every ctkit file
                figure.savefig(handle, dpi=110, format=target.suffix[1:].lower() or "png")
        return figure


def _typed(values: list[Any]) -> np.ndarray:
    """A column read with quoting by type: names if any field was quoted, else numbers."""
    if any(isinstance(v, str) for v in values):
        return np.array([str(v) for v in values], dtype=object)
    return np.array(values, dtype=np.float64)


def _untyped(name: str, texts: list[str]) -> np.ndarray:
    """A column of a CSV file without quoting by type: numbers when they all parse."""
    if name not in _TEXT_COLUMNS:
        try:
            return np.array([float(text) for text in texts], dtype=np.float64)
        except ValueError:
            pass
    return np.array(texts, dtype=object)


def _label(column: str) -> str:
    """An axis label: the column's name and its unit when known (``payload [kg]``)."""
    unit = _UNITS.get(column.split(":")[0])
    return column if unit is None else f"{column} [{unit}]"
