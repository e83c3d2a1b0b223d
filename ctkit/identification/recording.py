"""A logged run for identification: reading it, and estimating q̇ and q̈ a log does not hold.

A :class:`Recording` holds sample times t, joint positions q and torques τ, and optionally
velocities q̇ and accelerations q̈. A ctkit run (:class:`~ctkit.SimulationResult`) gives t, q, q̇
and τ; a real robot's log is a CSV or npz file whose columns the user names
(:func:`read_recording`). Encoders give no acceleration, so :func:`prepare` estimates it:

1. **Zero-phase low-pass filter** of q (and of a logged q̇ and of τ, "parallel filtering": both
   sides of τ = Y(q, q̇, q̈) θ see the same filter): a Butterworth filter of order n
   (default :data:`FILTER_ORDER` = 4) applied forward and backward (``scipy.signal.filtfilt``),
   so no phase lag and the gain |H(f)|² = 1 / (1 + (f / f_c)^{2n}).
2. **Differentiation** by second-order central differences (``numpy.gradient``): q̇ from the
   filtered q when the log has no velocity, q̈ from the (filtered) q̇; a held torque (a
   zero-order-hold command, :attr:`Recording.held`) is moved to the sample instants first.
3. The first and last ⌈3 f_s / f_c⌉ + 2 samples are dropped (the filter's and the
   differences' edge transients; the filter pads the log by an odd extension three times as
   long).

**The cutoff and the excitation.** The filter must leave the excitation's frequencies alone: at
the highest one, f_x, its gain must be within :data:`GAIN_TOLERANCE` = 1e-3 of one, i.e.
f_x <= f_c (1e-3)^{1/(2n)} ≈ 0.42 f_c for n = 4. f_x is measured from the data: the frequency
below which 99.9 % of the power of the detrended positions lies (largest over the joints,
:func:`excitation_bandwidth`). By default f_c = :data:`CUTOFF_FACTOR` · f_x = 20 f_x (a gain
of 1 − 4e-11 at f_x, and a filter short enough that little of the log is trimmed), limited to
0.4 of the Nyquist frequency; a cutoff given by the user that violates the rule, or a sampling
rate too low to meet it, raises :class:`InvalidParameterError`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import scipy.signal

from ctkit._validation import FloatArray
from ctkit.exceptions import CtkitError, InvalidParameterError, ShapeError
from ctkit.result import SimulationResult

__all__ = [
    "CUTOFF_FACTOR",
    "FILTER_ORDER",
    "GAIN_TOLERANCE",
    "Recording",
    "RecordingError",
    "Samples",
    "excitation_bandwidth",
    "prepare",
    "read_recording",
]

FILTER_ORDER = 4
"""The Butterworth filter's order n (applied twice by ``filtfilt``: gain 1/(1 + (f/f_c)^{2n}))."""

CUTOFF_FACTOR = 20.0
"""The default cutoff as a multiple of the excitation's bandwidth f_x [-]."""

TRIM_PERIODS = 3.0
"""Samples dropped at each end, in periods of the cutoff: ⌈3 f_s / f_c⌉ + 2 [-]."""

GAIN_TOLERANCE = 1e-3
"""The largest 1 − |H(f_x)|² the filter may cause at the excitation's highest frequency [-]."""

POWER_FRACTION = 0.999
"""The share of the positions' power below the excitation bandwidth f_x [-]."""


class RecordingError(CtkitError, ValueError):
    """A recording cannot be read or used: a missing column, uneven samples, too few samples."""


@dataclass(frozen=True)
class Recording:
    """A logged run: t, q and τ, and q̇ and q̈ when the log has them.

    Attributes:
        t: sample times ``(N,)`` [s], evenly spaced.
        q: joint positions ``(N, n)`` [rad].
        tau: joint torques ``(N, n)`` [N·m] (applied at the samples).
        v: joint velocities ``(N, n)`` [rad/s], or ``None``.
        a: joint accelerations ``(N, n)`` [rad/s²], or ``None``.
        source: where it came from, for messages.
        held: whether each τ_k was held over [t_k, t_k+1) (a zero-order-hold command, as in
            ctkit's runs) rather than sampled at t_k. Held torques act on the interval's middle:
            when accelerations are estimated, τ at t_k is taken as (τ_k−1 + τ_k) / 2, which
            matches the central-difference q̈ (the mean of the accelerations just before and
            after t_k) to second order.
    """

    t: FloatArray
    q: FloatArray
    tau: FloatArray
    v: FloatArray | None = None
    a: FloatArray | None = None
    source: str = "recording"
    held: bool = False

    def __post_init__(self) -> None:
        samples = self.t.shape[0] if self.t.ndim == 1 else -1
        if samples < 0:
            raise ShapeError(f"{self.source}: t", "(N,)", self.t.shape)
        for name in ("q", "tau", "v", "a"):
            array = getattr(self, name)
            if array is None:
                continue
            if array.ndim != 2 or array.shape != (samples, self.q.shape[1]):
                raise ShapeError(
                    f"{self.source}: {name}", f"({samples}, {self.q.shape[1]})", array.shape
                )
            if not np.all(np.isfinite(array)):
                raise RecordingError(f"{self.source}: {name} holds non-finite values")

    @property
    def dof(self) -> int:
        """n, the number of joints."""
        return int(self.q.shape[1])

    @classmethod
    def from_result(cls, result: SimulationResult, acceleration: str = "estimate") -> Recording:
        """A ctkit run as a recording: t, q, q̇ and the applied τ.

        Args:
            result: the run (the torques are those applied, ``result.tau``).
            acceleration: ``"estimate"`` (none: :func:`prepare` estimates it), or ``"euler"``:
                q̈_k = (q̇_k+1 − q̇_k) / dt, which is *exactly* the plant's acceleration of a run
                integrated by semi-implicit Euler with one plant step per control period
                (``integrator="euler"``, ``plant_dt >= dt``: v_k+1 = v_k + dt q̈_k); the last
                sample is dropped.

        Raises:
            InvalidParameterError: an unknown ``acceleration``.
        """
        t, q, v, tau = (
            np.asarray(x, dtype=np.float64) for x in (result.t, result.q, result.v, result.tau)
        )
        source = f"run of {result.robot}"
        if acceleration == "estimate":
            return cls(t, q, tau, v, None, source, held=True)
        if acceleration == "euler":
            a = np.diff(v, axis=0) / result.dt
            return cls(t[:-1], q[:-1], tau[:-1], v[:-1], a, source)
        raise InvalidParameterError("acceleration", acceleration, 'expected "estimate" or "euler"')


@dataclass(frozen=True)
class Samples:
    """The states and torques the regressor is evaluated at (after :func:`prepare`).

    Attributes:
        q: positions ``(N, n)`` [rad].
        v: velocities ``(N, n)`` [rad/s].
        a: accelerations ``(N, n)`` [rad/s²].
        tau: torques ``(N, n)`` [N·m].
        cutoff: the filter's cutoff f_c [Hz], or ``None`` when nothing was filtered.
        bandwidth: the measured excitation bandwidth f_x [Hz], or ``None``.
        step: the sample period [s], or ``None`` when nothing was filtered.
    """

    q: FloatArray
    v: FloatArray
    a: FloatArray
    tau: FloatArray
    cutoff: float | None = None
    bandwidth: float | None = None
    step: float | None = None


def excitation_bandwidth(t: FloatArray, q: FloatArray, fraction: float = POWER_FRACTION) -> float:
    """f_x [Hz]: the frequency below which ``fraction`` of the detrended positions' power lies.

    The largest over the joints; each joint's linear trend is removed and a Hann window applied
    first (a log is not periodic: its ends would otherwise spread power to every frequency).
    """
    step = float(t[1] - t[0])
    detrended = scipy.signal.detrend(q, axis=0)
    window = scipy.signal.windows.hann(q.shape[0])[:, None]  # no leakage from the log's ends
    power = np.abs(np.fft.rfft(detrended * window, axis=0)) ** 2
    frequencies = np.fft.rfftfreq(q.shape[0], step)
    total = power.sum(axis=0)
    edges = []
    for j in range(q.shape[1]):
        if total[j] == 0.0:
            continue
        cumulative = np.cumsum(power[:, j]) / total[j]
        edges.append(float(frequencies[int(np.searchsorted(cumulative, fraction))]))
    return max(edges, default=0.0)


def prepare(
    recording: Recording,
    *,
    cutoff: float | None = None,
    order: int = FILTER_ORDER,
    filter_torque: bool = True,
) -> Samples:
    """The recording's q, q̇, q̈ and τ, with q̇ and q̈ estimated where the log lacks them.

    A recording with accelerations is used as it is (no filter). Otherwise see the module: a
    zero-phase Butterworth filter of order ``order`` and cutoff ``cutoff`` [Hz] (by default
    :data:`CUTOFF_FACTOR` times the measured bandwidth), central differences, trimmed edges.

    Raises:
        RecordingError: the samples are not evenly spaced, or too few for the filter.
        InvalidParameterError: the cutoff would attenuate the excitation (see the module).
    """
    if recording.a is not None:
        v = recording.v
        if v is None:
            raise RecordingError(f"{recording.source}: accelerations without velocities")
        return Samples(recording.q, v, recording.a, recording.tau)
    t = recording.t
    step = _even_step(t, recording.source)
    rate = 1.0 / step
    bandwidth = excitation_bandwidth(t, recording.q)
    nyquist = 0.5 * rate
    limit = bandwidth / (GAIN_TOLERANCE / (1.0 - GAIN_TOLERANCE)) ** (1.0 / (2 * order))
    chosen = min(CUTOFF_FACTOR * bandwidth, 0.4 * nyquist) if cutoff is None else float(cutoff)
    if not 0.0 < chosen < nyquist:
        raise InvalidParameterError(
            "cutoff", cutoff, f"must be in (0, {nyquist:g}) Hz (the Nyquist frequency)"
        )
    if chosen < limit:
        raise InvalidParameterError(
            "cutoff",
            round(chosen, 6),
            f"the excitation reaches {bandwidth:.4g} Hz, where a cutoff of {chosen:.4g} Hz "
            f"attenuates it by more than {GAIN_TOLERANCE:g}: use a cutoff >= {limit:.4g} Hz "
            "(or a faster sampling rate if that is above Nyquist)",
        )
    b, a = scipy.signal.butter(order, chosen / nyquist)
    trim = math.ceil(TRIM_PERIODS * rate / chosen) + 2
    pad = min(t.shape[0] - 1, 3 * trim)
    if t.shape[0] <= 2 * trim + 3 * (order + 1):
        raise RecordingError(
            f"{recording.source}: {t.shape[0]} samples are too few for a {chosen:.4g} Hz filter "
            f"at {rate:.4g} Hz (it trims {trim} at each end): record longer"
        )

    def smooth(x: FloatArray) -> FloatArray:
        return np.asarray(scipy.signal.filtfilt(b, a, x, axis=0, padlen=pad))

    q = smooth(recording.q)
    v = np.gradient(q, step, axis=0) if recording.v is None else smooth(recording.v)
    acceleration = np.gradient(v, step, axis=0)
    tau = recording.tau
    if recording.held:
        tau = np.vstack([tau[:1], 0.5 * (tau[1:] + tau[:-1])])
    tau = smooth(tau) if filter_torque else tau
    keep = slice(trim, t.shape[0] - trim)
    return Samples(q[keep], v[keep], acceleration[keep], tau[keep], chosen, bandwidth, step)


ColumnSpec = Mapping[str, str | Sequence[str]]
"""Column names by role: ``{"t": "time", "q": ["q1", "q2"], "tau": "tau"}``.

Roles ``t``, ``q``, ``tau`` (required) and ``v``, ``a`` (optional). A role given one name for a
vector (``"q"``) takes the columns ``q[0]``, ``q[1]``, ... (or ``q0``, ``q1``, ... / ``q_0``, ...)
in a CSV, or the 2-D array of that key in an npz."""

DEFAULT_COLUMNS: dict[str, str] = {"t": "t", "q": "q", "tau": "tau", "v": "v"}
"""The roles' names in a ctkit result file (``SimulationResult.save``)."""


def read_recording(
    path: str | os.PathLike[str], columns: ColumnSpec | None = None, dof: int | None = None
) -> Recording:
    """Read a recording from a CSV (a header row of column names) or an npz file.

    A ctkit result file (``SimulationResult.save``) without ``columns`` loads with its checks,
    as :meth:`Recording.from_result` (its torques held over each period).
    Other CSV files: the first line that is not a ``#`` comment holds the column names, the
    rows below the numbers. Missing optional roles (``v``, ``a``) are left out.

    Args:
        path: the file.
        columns: the column names by role (see :data:`ColumnSpec`); the ctkit names by default.
        dof: the number of joints, to check the columns against (optional).

    Raises:
        RecordingError: the file cannot be read, or a required column is missing (the message
            lists the columns the file has).
    """
    source = Path(path)
    if not source.is_file():
        raise RecordingError(f"{source}: no such file")
    if columns is None and _is_ctkit_result(source):
        recording = Recording.from_result(SimulationResult.load(source))
        return replace(recording, source=str(source))
    roles = dict(DEFAULT_COLUMNS if columns is None else columns)
    unknown = set(roles) - {"t", "q", "tau", "v", "a"}
    if unknown:
        raise RecordingError(
            f"{source}: unknown column roles {sorted(unknown)}; use t, q, tau, v, a"
        )
    table = _read_table(source)
    arrays: dict[str, FloatArray] = {}
    for role in ("t", "q", "tau", "v", "a"):
        if role not in roles:
            continue
        found = _column(table, roles[role], vector=role != "t")
        if found is None:
            if role in ("v", "a") and (columns is None or role not in columns):
                continue
            raise RecordingError(
                f"{source}: no column {roles[role]!r} for {role}; its columns are "
                f"{sorted(table)[:40]}: name them with columns={{'{role}': ...}} (CLI: --columns)"
            )
        arrays[role] = found
    for role in ("t", "q", "tau"):
        if role not in arrays:
            raise RecordingError(f"{source}: the role {role!r} is required")
    if dof is not None and arrays["q"].shape[1] != dof:
        raise RecordingError(
            f"{source}: {arrays['q'].shape[1]} position columns for a robot with {dof} joints"
        )
    return Recording(
        arrays["t"][:, 0],
        arrays["q"],
        arrays["tau"],
        arrays.get("v"),
        arrays.get("a"),
        str(source),
    )


def _is_ctkit_result(source: Path) -> bool:
    """Whether the file is a ctkit result (an npz with a ``meta`` entry, a CSV with its header)."""
    try:
        if source.suffix == ".npz":
            with np.load(source, allow_pickle=False) as archive:
                return "meta" in archive.files or "__meta__" in archive.files
        with source.open() as text:
            return text.readline().startswith('# {"format": "ctkit-result')
    except (OSError, ValueError, UnicodeDecodeError):
        return False


def _read_table(source: Path) -> dict[str, FloatArray]:
    """The file's columns (CSV) or arrays (npz) by name."""
    if source.suffix == ".npz":
        try:
            with np.load(source, allow_pickle=False) as archive:
                return {
                    key: np.asarray(archive[key], dtype=np.float64)
                    for key in archive.files
                    if archive[key].dtype.kind in "biuf"
                }
        except (OSError, ValueError) as exc:
            raise RecordingError(f"{source}: not a readable npz file ({exc})") from None
    try:
        with source.open() as text:
            header = ""
            comments = []
            for line in text:
                if line.startswith("#"):
                    comments.append(line[1:].strip())
                    continue
                header = line.strip()
                break
            rows = np.loadtxt(text, delimiter=",", ndmin=2, dtype=np.float64)
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise RecordingError(f"{source}: not a readable CSV of numbers ({exc})") from None
    names = [name.strip() for name in header.split(",")]
    if comments and all(_is_number(name) for name in names):  # a ctkit result: names in '#'
        names = [name.strip() for name in comments[-1].split(",")]
        first = np.array([float(x) for x in header.split(",")])
        rows = np.vstack([first[None, :], rows]) if rows.size else first[None, :]
    if rows.shape[1] != len(names):
        raise RecordingError(f"{source}: {len(names)} column names but {rows.shape[1]} values")
    return {name: rows[:, k] for k, name in enumerate(names)}


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _column(
    table: dict[str, FloatArray], name: str | Sequence[str], vector: bool
) -> FloatArray | None:
    """The ``(N, width)`` block of the named columns, or ``None`` if one is missing."""
    if not isinstance(name, str):
        if any(n not in table for n in name):
            return None
        return np.column_stack([table[n] for n in name])
    if name in table:
        array = table[name]
        return array[:, None] if array.ndim == 1 else array.reshape(array.shape[0], -1)
    if not vector:
        return None
    for pattern in ("{}[{}]", "{}{}", "{}_{}"):
        block: list[FloatArray] = []
        while pattern.format(name, len(block)) in table:
            block.append(table[pattern.format(name, len(block))])
        if block:
            return np.column_stack(block)
    return None


def _even_step(t: FloatArray, source: str) -> float:
    """The sample period of evenly spaced times t [s]."""
    if t.shape[0] < 3:
        raise RecordingError(f"{source}: {t.shape[0]} samples are too few")
    steps = np.diff(t)
    step = float(np.mean(steps))
    if step <= 0.0 or float(np.max(np.abs(steps - step))) > 1e-6 * step:
        raise RecordingError(
            f"{source}: the samples are not evenly spaced in time (steps from "
            f"{float(steps.min()):.6g} to {float(steps.max()):.6g} s): resample the log first"
        )
    return step
