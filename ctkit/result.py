"""The result of a simulation: sampled signals, metrics, save/load, and the lab-style figure.

All trajectories are sampled at the control instants ``t_k = k·dt`` and shaped ``(steps, n)``:
``tau[k]`` is the torque applied over ``[t_k, t_k+1)`` (after saturation), ``tau_cmd[k]`` what the
controller asked for.
"""

from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ctkit._validation import FloatArray
from ctkit.exceptions import CtkitError, InvalidParameterError

if TYPE_CHECKING:
    from ctkit.model import RobotModel

_FORMAT = "ctkit-result/1"
_ARRAYS = ("t", "q", "v", "tau", "tau_cmd", "q_ref", "v_ref", "a_ref", "error", "disturbance")
_META = ("dt", "joint_names", "robot", "controller", "integrator", "status", "message")


class ResultFileError(CtkitError, ValueError):
    """A file is not a ctkit result (or is of an unknown format version)."""


SETTLING_BAND_FRACTION = 0.02
"""The default settling band's share of the range a joint is asked to cover."""
SETTLING_BAND_FLOOR = 1e-3
"""The default settling band's absolute floor [rad]."""


@dataclass(frozen=True)
class Metrics:
    """Per-joint performance figures of a run (each an array ``(nv,)``).

    Settling is judged around the steady-state error e_ss: the settling time is the first
    sample time after which |e − e_ss| stays within the band until the window's end, measured
    from the window's start (0 when the error never leaves the band). It is ``inf`` when the
    error is still outside the band at the last sample, and NaN when the run is too short to
    judge (its steady-state window holds fewer than two samples); :attr:`settled` and
    :attr:`settling_notes` say which, per joint.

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

    # (attribute, label) in table order; the blocks of the text table
    _ROWS = (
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
    _BLOCKS = (("tracking", 0, 4), ("torque", 4, 8), ("limits", 8, 10))

    def table(self) -> str:
        """The metrics as text: one row per joint, the metrics as columns.

        The columns come in three blocks (tracking, torque, limits) so that each stays under
        about 100 characters wide whatever the number of joints; a joint that did not settle is
        marked ``*`` and explained below the table.
        """
        names = self.joint_names
        name_width = max(5, *(len(n) for n in names)) + 1
        blocks = []
        for block, first, last in self._BLOCKS:
            rows = [row for row in self._ROWS[first:last] if self._present(row[0])]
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
        for attribute in (*(name for name, _ in self._ROWS), "band"):
            values = getattr(self, attribute)
            out[attribute] = [float(x) if np.isfinite(x) else None for x in values]
        out["settled"] = [bool(x) for x in self.settled]
        out["settling_notes"] = list(self.settling_notes)
        return out


@dataclass
class SimulationResult:
    """What :func:`ctkit.simulate` returns: a run sampled at the control instants.

    Attributes:
        t: sample times ``(steps,)`` [s].
        q: measured configurations ``(steps, nq)`` [rad].
        v: measured velocities ``(steps, nv)`` [rad/s].
        tau: applied torques ``(steps, nv)`` [N·m], held over ``[t_k, t_k+1)``.
        tau_cmd: commanded torques before saturation ``(steps, nv)`` [N·m].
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
        """Per-joint metrics over a time window.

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
        )

    # ------------------------------------------------------------------ save / load
    def _metadata(self) -> dict[str, Any]:
        meta: dict[str, Any] = {name: getattr(self, name) for name in _META}
        meta["format"] = _FORMAT
        meta["torque_limit"] = None if self.torque_limit is None else self.torque_limit.tolist()
        meta["shapes"] = {name: list(getattr(self, name).shape[1:]) for name in _ARRAYS}
        meta["signal_shapes"] = {name: list(a.shape[1:]) for name, a in self.signals.items()}
        return meta

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save to ``.npz`` or ``.csv``; both load back exactly with :meth:`load`.

        ``.npz`` holds compressed arrays; ``.csv`` one column per scalar (17 significant digits)
        with the metadata as JSON in a ``#`` header line.

        Returns:
            The path written.

        Raises:
            InvalidParameterError: the suffix is neither ``.npz`` nor ``.csv``.
        """
        target = Path(path)
        if target.suffix not in (".npz", ".csv"):
            raise InvalidParameterError("path", str(path), "the suffix must be .npz or .csv")
        target.parent.mkdir(parents=True, exist_ok=True)
        meta = json.dumps(self._metadata())
        if target.suffix == ".npz":
            arrays = {name: getattr(self, name) for name in _ARRAYS}
            arrays.update({f"signal:{name}": value for name, value in self.signals.items()})
            np.savez_compressed(target, __meta__=np.array(meta), **arrays)
        else:
            columns, header = self._columns()
            np.savetxt(
                target,
                np.column_stack(columns),
                delimiter=",",
                fmt="%.17g",
                header=f"{meta}\n" + ",".join(header),
                comments="# ",
            )
        return target

    def _columns(self) -> tuple[list[FloatArray], list[str]]:
        columns: list[FloatArray] = []
        header: list[str] = []
        named = [(name, getattr(self, name)) for name in _ARRAYS]
        named += [(f"signal:{name}", value) for name, value in self.signals.items()]
        for name, array in named:
            flat = array.reshape(len(self.t), int(np.prod(array.shape[1:])))
            columns.append(flat)
            header += [name] if array.ndim == 1 else [f"{name}[{i}]" for i in range(flat.shape[1])]
        return columns, header

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SimulationResult:
        """Load a result written by :meth:`save` (``.npz`` or ``.csv``).

        Raises:
            ResultFileError: the file is not a ctkit result.
        """
        source = Path(path)
        try:
            meta, arrays = _read(source)
            if not isinstance(meta, dict) or meta.get("format") != _FORMAT:
                found = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
                raise ResultFileError(f"{source}: format {found!r}, expected {_FORMAT!r}")
            signals = {
                key.removeprefix("signal:"): value
                for key, value in arrays.items()
                if key.startswith("signal:")
            }
            limit = meta["torque_limit"]
            fields: dict[str, Any] = {name: arrays[name] for name in _ARRAYS}
            fields.update({name: meta[name] for name in _META})
            fields["torque_limit"] = None if limit is None else np.asarray(limit, np.float64)
            return cls(signals=signals, **fields)
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            if isinstance(exc, ResultFileError):
                raise
            raise ResultFileError(f"{source}: not a ctkit result file ({exc!r})") from exc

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


def _read(source: Path) -> tuple[Any, dict[str, FloatArray]]:
    """The metadata and the named arrays of a result file (``.npz``, else CSV)."""
    if source.suffix == ".npz":
        with np.load(source, allow_pickle=False) as archive:
            if not isinstance(archive, np.lib.npyio.NpzFile):
                raise ResultFileError(f"{source}: a single array, not a ctkit .npz archive")
            arrays = {key: archive[key] for key in archive.files if key != "__meta__"}
            return json.loads(str(archive["__meta__"])), arrays
    with source.open() as handle:
        meta = json.loads(handle.readline()[2:])
    with warnings.catch_warnings():  # a run that failed at its first sample has no rows
        warnings.filterwarnings("ignore", "loadtxt: input contained no data", UserWarning)
        table = np.loadtxt(source, delimiter=",", comments="#", ndmin=2)
    return meta, _split_columns(table, meta)


def _split_columns(table: FloatArray, meta: dict[str, Any]) -> dict[str, FloatArray]:
    arrays: dict[str, FloatArray] = {}
    column = 0
    shapes = [(name, meta["shapes"][name]) for name in _ARRAYS]
    shapes += [(f"signal:{name}", shape) for name, shape in meta["signal_shapes"].items()]
    for name, shape in shapes:
        width = int(np.prod(shape)) if shape else 1
        block = table[:, column : column + width]
        arrays[name] = block.reshape(len(table), *shape) if shape else block[:, 0].copy()
        column += width
    return arrays
