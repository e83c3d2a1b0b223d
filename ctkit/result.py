"""The result of a simulation: sampled signals, metrics, save/load, and the lab-style figure.

All trajectories are sampled at the control instants ``t_k = k·dt`` and shaped ``(steps, n)``:
``tau[k]`` is the torque applied over ``[t_k, t_k+1)`` (after saturation), ``tau_cmd[k]`` what the
controller asked for.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ctkit._validation import FloatArray
from ctkit.atomic import atomic_writer
from ctkit.exceptions import InvalidParameterError, ResultFileError

if TYPE_CHECKING:
    from ctkit.model import RobotModel

_FORMAT = "ctkit-result/2"  # 2: the header holds the sample count and a checksum
_READABLE = ("ctkit-result/1", _FORMAT)  # /1 files load with their shapes checked


SETTLING_BAND_FRACTION = 0.02
"""The default settling band's share of the range a joint is asked to cover."""
SETTLING_BAND_FLOOR = 1e-3
"""The default settling band's absolute floor [rad]."""


@dataclass(frozen=True)
class TaskMetrics:
    """Task-space figures of a run that logged the task signals (see :mod:`ctkit.sim.task_run`).

    Each row is one error signal, with its RMS over the window, its peak and its steady-state
    value (the mean over the metrics' steady-state window): the position error x_ref − x per task
    coordinate [m] and its norm ‖x_ref − x‖, the orientation error ‖log(R_d Rᵀ)‖ [rad] of a pose
    task, and the contact force ‖F‖ [N] of a run with contact. A norm row's RMS and peak are
    those of the norm; its steady-state value is the norm of the steady-state vector.

    Attributes:
        labels: the rows' labels, units in brackets (``"position x [m]"``, ...).
        rms: the RMS of each row's signal.
        peak: the peak |·| of each row's signal.
        steady_state: each row's steady-state value (signed for a coordinate).
    """

    labels: tuple[str, ...]
    rms: FloatArray
    peak: FloatArray
    steady_state: FloatArray

    COLUMNS = ("RMS", "max |·|", "steady-state")
    """The columns of :meth:`table`."""

    def table(self) -> str:
        """The task errors as text: one row per signal, RMS, peak and steady-state as columns."""
        width = max(len("task"), *(len(label) for label in self.labels)) + 1
        lines = [f"{'task':<{width}}" + "".join(f"  {c:>12}" for c in self.COLUMNS)]
        for k, label in enumerate(self.labels):
            values = (self.rms[k], self.peak[k], self.steady_state[k])
            lines.append(f"{label:<{width}}" + "".join(f"  {float(v):>12.4g}" for v in values))
        return "\n".join(lines)

    def as_dict(self) -> dict[str, Any]:
        """The figures as plain Python lists (non-finite values as ``None``), for strict JSON."""
        out: dict[str, Any] = {"labels": list(self.labels)}
        for name in ("rms", "peak", "steady_state"):
            out[name] = [float(x) if np.isfinite(x) else None for x in getattr(self, name)]
        return out


def task_metrics(
    signals: dict[str, FloatArray], mask: npt.NDArray[np.bool_], in_tail: npt.NDArray[np.bool_]
) -> TaskMetrics | None:
    """The :class:`TaskMetrics` of a run's signals over the samples ``mask``, or ``None``.

    Args:
        signals: the run's signals; ``x`` and ``x_ref`` ``(steps, 2 or 3)`` [m] make it a
            task-space run, ``orientation_error`` ``(steps, 3)`` [rad] and ``contact_force``
            ``(steps, [n,] 3)`` [N] (summed over contacts) add their rows.
        mask: the samples of the window ``(steps,)``.
        in_tail: the window's samples in its steady-state window ``(mask.sum(),)``.

    Returns:
        The figures, or ``None`` when the run has no ``x`` and ``x_ref``.
    """
    if "x" not in signals or "x_ref" not in signals:
        return None
    error = (np.asarray(signals["x_ref"]) - np.asarray(signals["x"]))[mask]
    names = (
        ("x", "y", "z")
        if error.shape[1] == 3
        else tuple(f"y{i + 1}" for i in range(error.shape[1]))
    )
    labels: list[str] = []
    rms: list[float] = []
    peak: list[float] = []
    steady: list[float] = []

    def add(label: str, values: FloatArray, steady_value: float) -> None:
        labels.append(label)
        rms.append(float(np.sqrt(np.mean(values**2))))
        peak.append(float(np.abs(values).max()))
        steady.append(steady_value)

    for i in range(error.shape[1]):
        add(f"position {names[i]} [m]", error[:, i], float(error[in_tail, i].mean()))
    vectors = [("position ‖x_ref − x‖ [m]", error)]
    if "orientation_error" in signals:
        rotation = np.asarray(signals["orientation_error"])[mask]
        vectors.append(("orientation ‖log(R_d Rᵀ)‖ [rad]", rotation))
    if "contact_force" in signals:
        force = np.asarray(signals["contact_force"])[mask]
        vectors.append(("contact force ‖F‖ [N]", force.reshape(len(force), -1, 3).sum(axis=1)))
    for label, vector in vectors:
        add(label, np.linalg.norm(vector, axis=1), float(np.linalg.norm(vector[in_tail].mean(0))))
    return TaskMetrics(tuple(labels), np.array(rms), np.array(peak), np.array(steady))


@dataclass(frozen=True)
class Metrics:
    """Per-joint performance figures of a run (each an array ``(nv,)``).

    Settling is judged around the steady-state error e_ss: the settling time is the first
    sample time after which |e − e_ss| stays within the band until the window's end, measured
    from the window's start (0 when the error never leaves the band). It is ``inf`` when the
    error is still outside the band at the last sample, and NaN when the run is too short to
    judge (its steady-state window holds fewer than two samples); :attr:`settled` and
    :attr:`settling_notes` say which, per joint.

    Every figure is computed on the truth: the plant's q and q̇ and the applied torque, also in
    a run whose controller read measured values (``sensors=``, :mod:`ctkit.sensing`: the
    encoders' and noise's angles are ``signals["q_measured"]``); :attr:`measured` says so and
    :meth:`table` then ends with :data:`TRUTH_NOTE`.

    Attributes:
        joint_names: the joints, in row order.
        window: the time window ``(t_start, t_end)`` [s] the figures were computed over.
        rms_error: root-mean-square position error [rad].
        max_abs_error: peak |e| [rad].
        steady_state_error: mean e over the final ``steady_window`` seconds [rad].
        settling_time: the time [s] after which |e − e_ss| stays within ``band`` (0: never left
            it; inf: still outside at the end; NaN: too short a run to judge).
        band: the settling band per joint [rad].
        mean_torque: mean applied torque [N·m] (signed, as the lab's "average torque").
        rms_torque: root-mean-square applied torque [N·m].
        peak_torque: peak |τ| applied [N·m].
        time_in_saturation: total time [s] the commanded torque exceeded the torque limit.
        torque_variation: the chattering measure: total variation of the applied torque per
            second, Σ_k |τ_k+1 − τ_k| / (t_end − t_start) [N·m/s] (0 for a single sample).
        time_at_limits: total time [s] the joint spent beyond its position limits (samples
            with ``signals["limit_violation"]`` ≠ 0, times dt; 0 when the run has no such
            signal).
        settled: whether each joint's settling time is a judged, finite time.
        settling_notes: why a joint did not settle (``""`` when it did), one text per joint.
        task: the task-space figures of a task-space run (one that logged ``x`` and
            ``x_ref``), or ``None``. In such a run q_ref is the inverse kinematics of the
            Cartesian path (see :mod:`ctkit.sim.task_run`), so the joint figures measure the
            motion against that IK solution, including the null-space motion that the task does
            not constrain; the task's own figures are these.
        measured: the controller read measured values, not the truth (a run with
            ``sensors=``); the figures are the truth's all the same.
    """

    joint_names: list[str]
    window: tuple[float, float]
    rms_error: FloatArray
    max_abs_error: FloatArray
    steady_state_error: FloatArray
    settling_time: FloatArray
    band: FloatArray
    mean_torque: FloatArray
    rms_torque: FloatArray
    peak_torque: FloatArray
    time_in_saturation: FloatArray
    torque_variation: FloatArray
    time_at_limits: FloatArray = field(default_factory=lambda: np.zeros(0))
    settled: npt.NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    settling_notes: tuple[str, ...] = ()
    task: TaskMetrics | None = None
    measured: bool = False

    ROWS = (
        ("rms_error", "RMS error [rad]"),
        ("max_abs_error", "max |error| [rad]"),
        ("steady_state_error", "steady-state error [rad]"),
        ("settling_time", "settling time [s]"),
        ("mean_torque", "mean torque [N·m]"),
        ("rms_torque", "RMS torque [N·m]"),
        ("peak_torque", "peak |torque| [N·m]"),
        ("torque_variation", "torque variation [N·m/s]"),
        ("time_in_saturation", "time in saturation [s]"),
        ("time_at_limits", "time at limits [s]"),
    )
    """The per-joint metrics as (attribute, label) pairs, in table order (the text table's
    blocks, study tables' columns)."""
    _BLOCKS = (("tracking", 0, 4), ("torque", 4, 8), ("limits", 8, 10))
    JOINT_ERROR_NOTE = (
        "joint error vs the IK joint reference of the Cartesian path: it includes the motion\n"
        "in the null space, which the task does not constrain (the task's own errors are above)"
    )
    """The line that heads the joint blocks of a task-space run's :meth:`table`."""
    TRUTH_NOTE = (
        "figures on the true state q, q̇ and the applied torque; the controller read the "
        'measured signals["q_measured"], ["v_measured"]'
    )
    """The line that ends the :meth:`table` of a run whose controller read measured values."""

    def table(self) -> str:
        """The metrics as text: one row per joint, the metrics as columns.

        The columns come in three blocks (tracking, torque, limits) so that each stays under
        about 100 characters wide whatever the number of joints; a joint that did not settle is
        marked ``*`` and explained below the table. A task-space run's table opens with its task
        errors (:meth:`TaskMetrics.table`), and its joint blocks are headed by
        :data:`JOINT_ERROR_NOTE`: what the joint error measures there. The figures are the
        truth's; a run whose controller read measured values (:attr:`measured`) ends with
        :data:`TRUTH_NOTE`.
        """
        joints = self._joint_table()
        if self.measured:
            joints = f"{joints}\n\n{self.TRUTH_NOTE}"
        if self.task is None:
            return joints
        return f"{self.task.table()}\n\n{self.JOINT_ERROR_NOTE}:\n{joints}"

    def _joint_table(self) -> str:
        names = self.joint_names
        name_width = max(5, *(len(n) for n in names)) + 1
        blocks = []
        for block, first, last in self._BLOCKS:
            rows = [row for row in self.ROWS[first:last] if self._present(row[0])]
            widths = [max(11, len(label)) for _, label in rows]
            header = f"{block:<{name_width}}" + "".join(
                f"  {label:>{w}}" for (_, label), w in zip(rows, widths, strict=True)
            )
            lines = [header]
            for j, name in enumerate(names):
                cells = "".join(
                    f"  {self._cell(attribute, j):>{w}}"
                    for (attribute, _), w in zip(rows, widths, strict=True)
                )
                lines.append(f"{name:<{name_width}}" + cells)
            blocks.append("\n".join(lines))
        notes = [
            f"* {name}: {note}"
            for name, note in zip(names, self.settling_notes, strict=False)
            if note
        ]
        return "\n\n".join(blocks) + ("\n\n" + "\n".join(notes) if notes else "")

    def _present(self, attribute: str) -> bool:
        return len(getattr(self, attribute)) == len(self.joint_names)

    def _cell(self, attribute: str, joint: int) -> str:
        value = float(getattr(self, attribute)[joint])
        mark = "*" if attribute == "settling_time" and self._unsettled(joint) else ""
        return f"{value:.4g}{mark}"

    def _unsettled(self, joint: int) -> bool:
        return joint < len(self.settled) and not bool(self.settled[joint])

    def as_dict(self) -> dict[str, Any]:
        """The metrics as plain Python lists, for strict JSON.

        A non-finite value, such as the settling time of a joint that never settled, is ``None``
        (``settled`` and ``settling_notes`` say why).
        """
        out: dict[str, Any] = {"joint_names": self.joint_names, "window": list(self.window)}
        for attribute in (*(name for name, _ in self.ROWS), "band"):
            values = getattr(self, attribute)
            out[attribute] = [float(x) if np.isfinite(x) else None for x in values]
        out["settled"] = [bool(x) for x in self.settled]
        out["settling_notes"] = list(self.settling_notes)
        out["task"] = None if self.task is None else self.task.as_dict()
        return out


@dataclass
class SimulationResult:
    """What :func:`ctkit.simulate` returns: a run sampled at the control instants.

    Attributes:
        t: sample times ``(steps,)`` [s].
        q: the plant's configurations ``(steps, nq)`` [rad] (the truth; what a controller
            with ``sensors=`` read is ``signals["q_measured"]``).
        v: the plant's velocities ``(steps, nv)`` [rad/s] (``signals["v_measured"]``: read).
        tau: applied torques ``(steps, nv)`` [N·m], held over ``[t_k, t_k+1)`` (with a command
            delay d, the saturated command of sample k − d).
        tau_cmd: commanded torques before saturation ``(steps, nv)`` [N·m], each sample's.
        q_ref: reference configurations ``(steps, nq)`` [rad].
        v_ref: reference velocities ``(steps, nv)`` [rad/s].
        a_ref: reference accelerations ``(steps, nv)`` [rad/s²].
        error: position error q_ref ⊖ q ``(steps, nv)`` [rad].
        disturbance: the plant's disturbance load τ_D at the samples ``(steps, nv)`` [N·m].
        signals: the controller's internal signals by name, each ``(steps, ...)``.
        dt: control period [s].
        joint_names: the joints, in column order.
        robot: the plant's name.
        controller: a description of the controller and its gains.
        integrator: the plant integrator used.
        torque_limit: the saturation limits ``(nv,)`` [N·m], or ``None``.
        status: ``"completed"``, ``"diverged"`` or ``"failed"``.
        message: why a run did not complete.
        engine: which loop ran it: ``"python"``, or ``"compiled"`` (the kernel of
            :mod:`ctkit.sim.compiled`; the results agree to round-off).
        plant: the plant model (kept in memory, not saved).
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    tau: FloatArray
    tau_cmd: FloatArray
    q_ref: FloatArray
    v_ref: FloatArray
    a_ref: FloatArray
    error: FloatArray
    disturbance: FloatArray
    signals: dict[str, FloatArray]
    dt: float
    joint_names: list[str]
    robot: str
    controller: str
    integrator: str
    torque_limit: FloatArray | None = None
    status: str = "completed"
    message: str = ""
    engine: str = "python"
    plant: RobotModel | None = field(default=None, repr=False, compare=False)

    def __repr__(self) -> str:
        return (
            f"SimulationResult(robot={self.robot!r}, steps={len(self.t)}, dt={self.dt:g} s, "
            f"duration={self.duration:g} s, status={self.status!r})"
        )

    @property
    def duration(self) -> float:
        """The simulated time span [s]."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    @property
    def velocity_error(self) -> FloatArray:
        """ė = q̇_ref − q̇ ``(steps, nv)`` [rad/s]."""
        return self.v_ref - self.v

    # ------------------------------------------------------------------ metrics
    def metrics(
        self,
        window: tuple[float, float] | None = None,
        *,
        band: float | FloatArray | None = None,
        steady_window: float | None = None,
    ) -> Metrics:
        """Per-joint metrics over a time window, and a task-space run's task errors.

        A run that logged ``x`` and ``x_ref`` also gets :attr:`Metrics.task` over the same
        window and steady-state window (see :func:`task_metrics`).

        Args:
            window: ``(t_start, t_end)`` [s]; the whole run by default.
            band: the settling band [rad] around the steady-state error, one value or one per
                joint. By default it is relative to the motion asked of each joint, with an
                absolute floor: band_j = max(0.02 · R_j, 1e-3 rad), where R_j is the range of
                q_ref,j over the window together with the joint's starting position q_j(t_start)
                (so a step from q0 counts its size). Joints whose configuration is not an angle
                (continuous joints, nq ≠ nv) get the floor.
            steady_window: the final span [s] over which the steady-state error is averaged;
                by default the last 10 % of the window.

        Raises:
            InvalidParameterError: the window holds no sample.
        """
        start, end = (float(self.t[0]), float(self.t[-1])) if window is None else window
        mask = (self.t >= start - 1e-12) & (self.t <= end + 1e-12)
        if not np.any(mask):
            raise InvalidParameterError(
                "window", window, f"holds no sample of t in [{self.t[0]:g}, {self.t[-1]:g}] s"
            )
        t, e, tau = self.t[mask], self.error[mask], self.tau[mask]
        nv = e.shape[1]
        span = float(t[-1] - t[0])
        tail = 0.1 * span if steady_window is None else steady_window
        in_tail = t >= t[-1] - tail - 1e-12
        steady = e[in_tail].mean(axis=0)
        deviation = np.abs(e - steady)
        if band is None:
            band_values = np.full(nv, SETTLING_BAND_FLOOR)
            if self.q_ref.shape[1] == nv:
                first = int(np.flatnonzero(mask)[0])
                span_of = np.vstack([self.q_ref[mask], self.q[first : first + 1]])
                band_values = np.maximum(
                    SETTLING_BAND_FRACTION * np.ptp(span_of, axis=0), SETTLING_BAND_FLOOR
                )
        else:
            band_values = np.broadcast_to(np.asarray(band, dtype=np.float64), steady.shape).copy()
        settling = np.empty(nv)
        settled = np.zeros(nv, dtype=bool)
        notes = []
        judged = int(np.count_nonzero(in_tail)) >= 2
        for j in range(nv):
            outside = np.flatnonzero(deviation[:, j] > band_values[j])
            if not judged:
                settling[j] = np.nan
                notes.append(
                    f"not judged: the run is too short ({span:g} s, {len(t)} sample"
                    f"{'' if len(t) == 1 else 's'}; the "
                    f"steady-state window needs 2 samples); |e| = {abs(e[-1, j]):.3g} rad at "
                    f"the end"
                )
            elif outside.size and outside[-1] == len(t) - 1:
                settling[j] = np.inf
                notes.append(
                    f"not settled: |e − e_ss| = {deviation[-1, j]:.3g} rad is still outside the "
                    f"±{band_values[j]:.3g} rad band at t = {t[-1]:g} s"
                )
            else:
                settling[j] = t[outside[-1] + 1] if outside.size else t[0]
                settled[j] = True
                notes.append("")
        if self.torque_limit is None:
            saturated = np.zeros(nv)
        else:
            over = np.abs(self.tau_cmd[mask]) > self.torque_limit * (1 + 1e-12)
            saturated = over.sum(axis=0) * self.dt
        violation = self.signals.get("limit_violation")
        if violation is None:
            at_limits = np.zeros(nv)
        else:
            at_limits = (np.asarray(violation)[mask] != 0).sum(axis=0) * self.dt
        return Metrics(
            joint_names=list(self.joint_names),
            window=(float(t[0]), float(t[-1])),
            rms_error=np.sqrt(np.mean(e**2, axis=0)),
            max_abs_error=np.abs(e).max(axis=0),
            steady_state_error=steady,
            settling_time=settling - t[0],
            band=band_values,
            mean_torque=tau.mean(axis=0),
            rms_torque=np.sqrt(np.mean(tau**2, axis=0)),
            peak_torque=np.abs(tau).max(axis=0),
            time_in_saturation=saturated,
            torque_variation=np.abs(np.diff(tau, axis=0)).sum(axis=0) / span
            if span > 0
            else np.zeros(nv),
            time_at_limits=np.asarray(at_limits, dtype=np.float64),
            settled=settled,
            settling_notes=tuple(notes),
            task=task_metrics(self.signals, mask, in_tail),
            measured="q_measured" in self.signals,
        )

    # ------------------------------------------------------------------ save / load
    def _metadata(self) -> dict[str, Any]:
        """The header of a result file: the fields that are not sampled arrays, and the layout.

        ``samples`` is the number of samples, ``shapes`` the trailing shape of every sampled
        array (``(samples, *shape)``), ``signal_shapes`` that of every signal, ``value_shapes``
        the shape of every optional array saved as a value (the torque limit). The checksum is
        added by :meth:`save`.
        """
        meta: dict[str, Any] = {"format": _FORMAT, "samples": len(self.t)}
        sampled, values, plain = _layout(type(self))
        meta.update({name: getattr(self, name) for name in plain})
        meta["shapes"] = {name: list(getattr(self, name).shape[1:]) for name in sampled}
        meta["signal_shapes"] = {name: list(a.shape[1:]) for name, a in self.signals.items()}
        meta["value_shapes"] = {}
        for name in values:
            value = getattr(self, name)
            meta[name] = None if value is None else np.asarray(value, np.float64).tolist()
            meta["value_shapes"][name] = None if value is None else list(np.shape(value))
        return meta

    def _arrays(self) -> dict[str, FloatArray]:
        """The sampled arrays and the signals (``signal:<name>``), in file order."""
        arrays = {name: getattr(self, name) for name in _layout(type(self))[0]}
        arrays.update({f"signal:{name}": value for name, value in self.signals.items()})
        return arrays

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save to ``.npz`` or ``.csv``, atomically; both load back exactly with :meth:`load`.

        ``.npz`` holds compressed arrays and the header as JSON (``__meta__``); ``.csv`` has the
        header as JSON on a first ``#`` line, the column names on a second, then one column per
        scalar (17 significant digits: exact). The header records the format
        (``ctkit-result/2``), the sample count, every array's shape and a SHA-256 checksum of
        the header and the arrays, so that :meth:`load` refuses a truncated or edited file. The
        file is written to a temporary file, synced and renamed over ``path``
        (:func:`ctkit.atomic.atomic_writer`): an interrupted save leaves the old file (or none),
        never a partial one.

        Returns:
            The path written.

        Raises:
            InvalidParameterError: the suffix is neither ``.npz`` nor ``.csv``, or an array does
                not have one row per sample.
            ResultFileError: the file system refused the file (read-only, full, past a
                file-size limit, no permission, a directory at ``path``): the message names
                the path, the reason and a fix; an :class:`OSError` with the system's ``errno``.
        """
        target = Path(path)
        if target.suffix not in (".npz", ".csv"):
            raise InvalidParameterError("path", str(path), "the suffix must be .npz or .csv")
        arrays = self._arrays()
        for name, array in arrays.items():
            if np.ndim(array) < 1 or len(array) != len(self.t):
                raise InvalidParameterError(
                    name, f"shape {np.shape(array)}", f"expected {len(self.t)} rows, one per sample"
                )
        meta = self._metadata()
        meta["checksum"] = _checksum(meta, arrays)
        header = json.dumps(meta)
        if target.suffix == ".npz":
            with atomic_writer(target, "wb") as binary:
                payload: dict[str, Any] = {"__meta__": np.array(header), **arrays}
                np.savez_compressed(binary, **payload)
        else:
            columns, names = self._columns()
            unsafe = [n for n in names if any(c in n for c in ',"\r\n')]
            if unsafe:  # the column line could not be split back into these names
                raise InvalidParameterError(
                    "path",
                    str(path),
                    f"the columns {unsafe} hold a comma, a quote or a line break, which a CSV "
                    "header cannot keep apart: save as .npz (or rename those signals)",
                )
            with atomic_writer(target, "w", newline="\n") as text:
                text.write(f"# {header}\n# {','.join(names)}\n")
                if len(self.t):
                    np.savetxt(text, np.column_stack(columns), delimiter=",", fmt="%.17g")
        return target

    def _columns(self) -> tuple[list[FloatArray], list[str]]:
        """The CSV columns (each array flattened to ``(samples, width)``) and their names."""
        columns: list[FloatArray] = []
        header: list[str] = []
        for name, array in self._arrays().items():
            flat = np.asarray(array, dtype=np.float64).reshape(
                len(self.t), int(np.prod(array.shape[1:]))
            )
            columns.append(flat)
            header += [name] if array.ndim == 1 else [f"{name}[{i}]" for i in range(flat.shape[1])]
        return columns, header

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SimulationResult:
        """Load a result written by :meth:`save` (``.npz`` or ``.csv``), whole or not at all.

        A file of the current format (``ctkit-result/2``) is checked against its header: the
        sample count, every array's shape, the CSV's column names and count, and the checksum of
        the header and the arrays; any difference refuses the file, so a truncated, corrupt or
        edited file never loads (nor loads fewer samples than were saved). Files of the first
        format (``ctkit-result/1``, no sample count nor checksum) still load, with their arrays'
        shapes checked against each other; a ``/1`` CSV cut at a row boundary cannot be told from
        a shorter run: load and save it again to get the checks.

        Raises:
            ResultFileError: the file is missing, unreadable, of another format, truncated,
                inconsistent with its header, or its checksum differs (the message says which).
        """
        source = Path(path)
        try:
            if source.suffix == ".npz":
                meta, arrays = _read_npz(source)
            else:
                meta, arrays = _read_csv(source, _layout(cls)[0], cls.__name__)
            return cls._assemble(source, meta, arrays)
        except ResultFileError:
            raise
        except Exception as exc:  # any decoding failure of a damaged file: zip, zlib, JSON, ...
            raise ResultFileError(
                f"{source}: truncated, damaged or not a ctkit result file "
                f"({type(exc).__name__}: {exc})",
                source,
                exc.errno if isinstance(exc, OSError) else None,
            ) from exc

    @classmethod
    def _assemble(
        cls, source: Path, meta: dict[str, Any], arrays: dict[str, FloatArray]
    ) -> SimulationResult:
        """The result from a file's header and arrays, once they are checked against each other."""
        samples = len(arrays["t"]) if "t" in arrays else 0
        checksum: str | None = None
        if meta["format"] == _FORMAT:
            samples = _natural(meta, "samples", source)
            checksum = meta.pop("checksum", None)
            if not isinstance(checksum, str):
                raise ResultFileError(f"{source}: the header has no checksum")
        sampled, values, plain = _layout(cls)
        required = _required(cls)
        present = [name for name in sampled if name in required or name in arrays]
        shapes = _shapes(meta, source, tuple(present))
        for name, shape in shapes.items():
            if name not in arrays:
                raise ResultFileError(f"{source}: the array {name!r} is missing")
            if arrays[name].shape != (samples, *shape):
                raise ResultFileError(
                    f"{source}: {name!r} has shape {arrays[name].shape}, the header says "
                    f"{(samples, *shape)} ({samples} samples): the file is truncated or edited"
                )
        extra = sorted(set(arrays) - set(shapes))
        if extra:
            _refuse_unknown(meta, sampled, source, cls.__name__)
            raise ResultFileError(f"{source}: arrays {extra} are not in the header")
        if checksum is not None and _checksum(meta, arrays) != checksum:
            raise ResultFileError(
                f"{source}: the checksum of its content differs from the one saved in its "
                "header: the file was altered or damaged after it was written"
            )
        fields: dict[str, Any] = {name: arrays[name] for name in present}
        for name in plain:
            if name in meta:
                fields[name] = meta[name]
            elif name in required:
                raise ResultFileError(f"{source}: the header has no {name!r}")
        value_shapes = meta.get("value_shapes", {})
        for name in values:
            value = meta.get(name)
            if value is None:
                fields[name] = None
                continue
            array = np.asarray(value, dtype=np.float64)
            stored = value_shapes.get(name) if isinstance(value_shapes, dict) else None
            fields[name] = array if stored is None else array.reshape(stored)
        signals = {
            key.removeprefix("signal:"): value
            for key, value in arrays.items()
            if key.startswith("signal:")
        }
        return cls(signals=signals, **fields)

    # ------------------------------------------------------------------ plot
    def plot(self, path: str | os.PathLike[str] | None = None, *, title: str | None = None) -> Any:
        """Draw the lab-style figure, and write it to ``path`` (PNG) when given.

        Panels: positions with references, torques, position errors and velocity errors, one line
        per joint (colour × line style, one legend outside the panels); a task-space run adds
        its Cartesian path, task error and contact force (see :func:`ctkit.plotting.plot_result`).
        The figure has its own canvas: matplotlib's global backend is left alone.

        Args:
            path: where to write the PNG; nothing is written when ``None``.
            title: the title; by default the robot and the controller's short description.

        Returns:
            The matplotlib ``Figure``.
        """
        from ctkit.plotting import plot_result

        return plot_result(self, path, title=title)


_LAYOUTS: dict[type, tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]] = {}


def _layout(
    cls: type[SimulationResult],
) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """The fields of a :class:`SimulationResult` class by how a file stores them.

    Sampled arrays (annotated ``FloatArray`` or ``NDArray[...]``: one row per sample) are arrays
    of the file; optional arrays (``FloatArray | None``, the torque limit) and the other saved
    fields (JSON values) are values of the header. ``signals`` is stored as arrays; fields not
    compared (the plant) are not saved. Generic, so that a field added to the class is saved
    and loaded with the rest.
    """
    if cls in _LAYOUTS:
        return _LAYOUTS[cls]
    sampled, values, meta = [], [], []
    for item in dataclasses.fields(cls):
        kind = str(item.type).replace(" ", "")
        if not item.compare or item.name == "signals":
            continue
        if not any(array in kind for array in ("FloatArray", "NDArray", "ndarray")):
            meta.append(item.name)
        elif "None" in kind or "Optional" in kind:
            values.append(item.name)
        else:
            sampled.append(item.name)
    _LAYOUTS[cls] = (tuple(sampled), tuple(values), tuple(meta))
    return _LAYOUTS[cls]


_ARRAYS, _VALUES, _META = _layout(SimulationResult)  # sampled arrays, optional arrays, values


def _required(cls: type[SimulationResult]) -> frozenset[str]:
    """The fields without a default: a file without them is refused (the others default)."""
    return frozenset(
        item.name
        for item in dataclasses.fields(cls)
        if item.default is dataclasses.MISSING and item.default_factory is dataclasses.MISSING
    )


def _checksum(meta: dict[str, Any], arrays: dict[str, FloatArray]) -> str:
    """SHA-256 of a result's header (without its checksum) and of its arrays' values.

    The header enters as sorted-key JSON, each array as its name, shape and float64 bytes, with
    every NaN made the canonical quiet NaN (CSV keeps no NaN sign or payload): the same for a
    result and for its copy read back from ``.npz`` or ``.csv``.
    """
    digest = hashlib.sha256()
    header = {key: value for key, value in meta.items() if key != "checksum"}
    digest.update(json.dumps(header, sort_keys=True).encode("utf-8"))
    for name, array in arrays.items():
        values = np.ascontiguousarray(array, dtype=np.float64)
        values = np.where(np.isnan(values), np.nan, values)
        digest.update(f"\0{name}\0{list(values.shape)}\0".encode())
        digest.update(values.tobytes())
    return digest.hexdigest()


def _header(meta: Any, source: Path) -> dict[str, Any]:
    """A file's header, if it is one of a known format."""
    if not isinstance(meta, dict):
        raise ResultFileError(f"{source}: the header is {type(meta).__name__}, not a ctkit header")
    found = meta.get("format")
    if found not in _READABLE:
        raise ResultFileError(
            f"{source}: format {found!r}, expected one of {list(_READABLE)} (a file of a newer "
            "ctkit, or not a ctkit result)"
        )
    return meta


def _refuse_unknown(
    meta: dict[str, Any], sampled: tuple[str, ...], source: Path, kind: str
) -> None:
    """Refuse a file whose header names arrays that ``kind`` has no field for."""
    recorded = meta.get("shapes")
    unknown = sorted(set(recorded) - set(sampled)) if isinstance(recorded, dict) else []
    if unknown:
        raise ResultFileError(
            f"{source}: arrays {unknown} are not fields of {kind} (a file of a newer ctkit?)"
        )


def _natural(meta: dict[str, Any], key: str, source: Path) -> int:
    value = meta.get(key)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ResultFileError(f"{source}: the header's {key!r} is {value!r}, not a count")
    return value


def _shapes(
    meta: dict[str, Any], source: Path, arrays: tuple[str, ...]
) -> dict[str, tuple[int, ...]]:
    """The trailing shape of every array of the file, from its header: arrays, then signals."""
    shapes: dict[str, tuple[int, ...]] = {}
    sampled, signals = meta.get("shapes"), meta.get("signal_shapes")
    if not isinstance(sampled, dict) or not isinstance(signals, dict):
        raise ResultFileError(f"{source}: the header has no array shapes")
    for name in arrays:
        if name not in sampled:
            raise ResultFileError(f"{source}: the header has no shape for {name!r}")
    named = [(name, sampled[name]) for name in arrays]
    named += [(f"signal:{name}", shape) for name, shape in signals.items()]
    for name, shape in named:
        if not isinstance(shape, list) or not all(
            isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape
        ):
            raise ResultFileError(f"{source}: the header's shape of {name!r} is {shape!r}")
        shapes[name] = tuple(shape)
    return shapes


def _read_npz(source: Path) -> tuple[dict[str, Any], dict[str, FloatArray]]:
    """The header and the arrays of an ``.npz`` result file."""
    with np.load(source, allow_pickle=False) as archive:
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise ResultFileError(f"{source}: a single array, not a ctkit .npz archive")
        if "__meta__" not in archive.files:
            raise ResultFileError(f"{source}: an .npz archive without a ctkit header (__meta__)")
        meta = _header(json.loads(str(archive["__meta__"])), source)
        arrays = {key: archive[key] for key in archive.files if key != "__meta__"}
    for name, array in arrays.items():
        if array.dtype.kind not in "biuf":
            raise ResultFileError(f"{source}: {name!r} holds {array.dtype}, not numbers")
    return meta, arrays


def _read_csv(
    source: Path, sampled: tuple[str, ...], kind: str
) -> tuple[dict[str, Any], dict[str, FloatArray]]:
    """The header and arrays of a ``.csv`` result file (``sampled``: the arrays of ``kind``)."""
    try:
        text = source.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ResultFileError(f"{source}: not UTF-8 text ({exc}): not a ctkit result") from None
    first, _, rest = text.partition("\n")
    if not first.startswith("# "):
        raise ResultFileError(f"{source}: no ctkit header line ('# {{...}}') at the top")
    meta = _header(json.loads(first[2:]), source)
    _refuse_unknown(meta, sampled, source, kind)
    recorded = meta.get("shapes")
    if isinstance(recorded, dict):  # a field added since the file was saved: its default
        sampled = tuple(name for name in sampled if name in recorded)
    current = meta["format"] == _FORMAT
    if not current:  # the first format: the rows as numpy wrote them, checked for consistency
        with warnings.catch_warnings():  # a run that failed at its first sample has no rows
            warnings.filterwarnings("ignore", "loadtxt: input contained no data", UserWarning)
            table = np.loadtxt(io.StringIO(rest), delimiter=",", comments="#", ndmin=2)
        return meta, _split_columns(table, _shapes(meta, source, sampled), source)
    names, _, body = rest.partition("\n")
    if not names.startswith("# "):
        raise ResultFileError(f"{source}: no column-name line after the header")
    if body and not body.endswith("\n"):
        raise ResultFileError(f"{source}: truncated (its last row is incomplete)")
    shapes = _shapes(meta, source, sampled)
    expected = [
        name if not shape else f"{name}[{i}]"
        for name, shape in shapes.items()
        for i in range(int(np.prod(shape)) if shape else 1)
    ]
    found = names[2:].split(",") if names[2:] else []
    if found != expected:
        extra = [n for n in found if n not in expected]
        missing = [n for n in expected if n not in found]
        raise ResultFileError(
            f"{source}: its columns differ from its header's (extra {extra}, missing {missing}, "
            f"{len(found)} columns instead of {len(expected)})"
        )
    rows = body.count("\n")
    samples = _natural(meta, "samples", source)
    if rows != samples:
        raise ResultFileError(
            f"{source}: {rows} rows but the header says {samples} samples: the file is truncated "
            "or edited"
        )
    if rows == 0:
        table = np.empty((0, len(expected)))
    else:
        table = np.loadtxt(
            io.StringIO(body), delimiter=",", comments=None, ndmin=2, dtype=np.float64
        )
    if table.shape != (samples, len(expected)):
        raise ResultFileError(
            f"{source}: {table.shape[1]} values per row, {len(expected)} columns in the header"
        )
    return meta, _split_columns(table, shapes, source)


def _split_columns(
    table: FloatArray, shapes: dict[str, tuple[int, ...]], source: Path
) -> dict[str, FloatArray]:
    """The arrays of a CSV table, cut by the header's shapes (:func:`_shapes`)."""
    arrays: dict[str, FloatArray] = {}
    column = 0
    width = sum(int(np.prod(shape)) if shape else 1 for shape in shapes.values())
    if table.shape[1] != width and len(table):
        raise ResultFileError(
            f"{source}: {table.shape[1]} columns, the header's shapes make {width}"
        )
    for name, shape in shapes.items():
        size = int(np.prod(shape)) if shape else 1
        block = table[:, column : column + size]
        arrays[name] = block.reshape(len(table), *shape) if shape else block[:, 0].copy()
        column += size
    return arrays
