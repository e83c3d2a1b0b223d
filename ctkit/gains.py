"""Gain design and stability checks for computed-torque and independent-joint loops.

Computed torque (CT) cancels the arm's dynamics, so every joint's tracking error
``e = q_d - q`` obeys a decoupled linear law chosen by the outer loop:

* PD outer loop: ``ë + Kd ė + Kp e = 0``, characteristic polynomial ``s² + Kd s + Kp``;
* PID outer loop: ``e⃛ + Kd ë + Kp ė + Ki e = 0``, characteristic polynomial
  ``s³ + Kd s² + Kp s + Ki``.

The CT gains are therefore in units of the normalised error dynamics: ``Kp`` [1/s²],
``Kd`` [1/s], ``Ki`` [1/s³].

An independent-joint loop drives the simplified joint model ``J θ̈ + B θ̇ = u``; with a PID law
its characteristic polynomial is ``Δ(s) = J s³ + (B + Kd) s² + Kp s + Ki`` (``J s² + (B + Kd) s
+ Kp`` for PD), and its gains are in physical units: ``Kp`` [N·m/rad], ``Kd`` [N·m·s/rad],
``Ki`` [N·m/(rad·s)] for ``J`` [kg·m²] and ``B`` [N·m·s/rad].

Every gain is a per-joint array of shape ``(dof,)``. Scalars broadcast to every joint; the
number of joints ``dof`` is taken from the array arguments (which must then agree), or from the
``dof`` keyword where there is one, and is 1 when every argument is a scalar and ``dof`` is not
given.

The controllers hold their gains as :class:`Gain`: a matrix K applied as ``K x`` (a scalar, a
per-joint vector or a full matrix, symmetric positive semidefinite).
"""

from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ctkit._validation import (
    FloatArray,
    as_float_array,
    as_gain_matrix,
    as_vector,
    require_positive,
)
from ctkit.exceptions import (
    InvalidParameterError,
    MarginalStabilityWarning,
    ShapeError,
    TorqueLoopBandwidthWarning,
    UnstableGainsError,
)

ComplexArray = NDArray[np.complex128]

_DEFAULT_RTOL = 1e-9
"""Relative tolerance within which a stability condition counts as holding with equality."""

_ROUTH_ZERO_RTOL = 1e-12
"""Relative cancellation below which a Routh-array entry is taken to be exactly zero."""

_ROUTH_EPSILON = 1e-9
"""Size of the ε replacing a lone zero in the Routh array's first column, relative to its row."""


class PDGains(NamedTuple):
    """Per-joint PD gains.

    Attributes:
        kp: proportional gains, shape ``(dof,)`` [1/s²].
        kd: derivative gains, shape ``(dof,)`` [1/s].
    """

    kp: FloatArray
    kd: FloatArray


class PIDGains(NamedTuple):
    """Per-joint PID gains.

    Attributes:
        kp: proportional gains, shape ``(dof,)`` [1/s²].
        kd: derivative gains, shape ``(dof,)`` [1/s].
        ki: integral gains, shape ``(dof,)`` [1/s³].
    """

    kp: FloatArray
    kd: FloatArray
    ki: FloatArray


class PIDDesign(NamedTuple):
    """A PID design: the pole placement and the gains it gives.

    The characteristic polynomial is ``(s² + 2ζωn s + ωn²)(s + a)``.

    Attributes:
        omega_n: natural frequencies ``ωn`` of the dominant pole pair, shape ``(dof,)`` [rad/s].
        zeta: damping ratios ``ζ`` of the pair, shape ``(dof,)`` [-].
        pole: the third (real) pole sits at ``s = -a``; this is ``a``, shape ``(dof,)`` [1/s].
        gains: the PID gains.
    """

    omega_n: FloatArray
    zeta: FloatArray
    pole: FloatArray
    gains: PIDGains


class RouthResult(NamedTuple):
    """The outcome of the Routh–Hurwitz test of one polynomial.

    Attributes:
        table: the Routh array, shape ``(n + 1, n // 2 + 1)`` for degree ``n``; row ``k`` holds
            the coefficients of ``s^(n-k), s^(n-k-2), ...``. A lone zero in the first column is
            stored as the small positive ε that replaced it, and a row of zeros as the
            coefficients of the derivative of the auxiliary polynomial that replaced it.
        first_column: ``table[:, 0]``.
        sign_changes: the number of sign changes down the first column, which is the number of
            roots with a positive real part.
        stable: whether every root has a negative real part (no sign change, no zero).
        marginal: whether a zero appeared in the first column. The polynomial is then not
            Hurwitz: with ``sign_changes == 0`` its non-stable roots lie on the imaginary axis.
    """

    table: FloatArray
    first_column: FloatArray
    sign_changes: int
    stable: bool
    marginal: bool


_GAIN_TEXT: dict[tuple[tuple[int, ...], bytes], tuple[object, str]] = {}
"""The text of each gain's values (shape, bytes) and the print options it was made under."""
_GAIN_TEXT_MAX = 4096


class Gain:
    """A gain matrix K, applied as ``K x`` to vectors or batches of vectors ``(..., n)``.

    Stored as a vector when K is diagonal, so the common case costs one elementwise product.

    Attributes:
        matrix: K as an ``(n, n)`` matrix.
        diagonal: its diagonal ``(n,)`` when K is diagonal, else ``None``.
    """

    __slots__ = ("diagonal", "matrix")

    def __init__(self, value: ArrayLike, n: int, name: str) -> None:
        """Build K from a scalar, a per-joint vector or a matrix.

        Raises:
            ShapeError: the value is not of shape ``()``, ``(n,)`` or ``(n, n)``.
            InvalidParameterError: K is not symmetric positive semidefinite.
        """
        self.matrix = as_gain_matrix(value, n, name)
        symmetric = 0.5 * (self.matrix + self.matrix.T)
        if np.linalg.eigvalsh(symmetric).min() < -1e-12 * max(1.0, np.abs(symmetric).max()):
            raise InvalidParameterError(
                name, value, "must be positive semidefinite (no negative gains)"
            )
        is_diagonal = np.count_nonzero(self.matrix - np.diag(np.diag(self.matrix))) == 0
        self.diagonal: FloatArray | None = np.diag(self.matrix).copy() if is_diagonal else None

    def __call__(self, x: FloatArray) -> FloatArray:
        """K x for ``x`` of shape ``(..., n)``."""
        if self.diagonal is not None:
            return np.asarray(self.diagonal * x)
        return np.asarray(x @ self.matrix.T)

    @property
    def is_zero(self) -> bool:
        """Whether K = 0."""
        return not np.any(self.matrix)

    def __repr__(self) -> str:
        # array2string costs tens of µs; every simulate() result names its controller, so the
        # text is kept, for all gains of equal values (a batch holds hundreds), until numpy's
        # print options change
        shown = self.diagonal if self.diagonal is not None else self.matrix
        key, options = (shown.shape, shown.tobytes()), np.get_printoptions()
        cached = _GAIN_TEXT.get(key)
        if cached is not None and cached[0] == options:
            return cached[1]
        if len(_GAIN_TEXT) >= _GAIN_TEXT_MAX:
            _GAIN_TEXT.clear()
        text = np.array2string(shown, precision=4, separator=", ")
        _GAIN_TEXT[key] = (options, text)
        return text


class _Condition(NamedTuple):
    """One stability condition ``lhs > rhs`` (``lhs >= rhs`` when not strict), per joint."""

    text: str
    lhs_name: str
    lhs: FloatArray
    rhs_name: str
    rhs: FloatArray
    strict: bool


def pd_gains(omega_n: ArrayLike, zeta: ArrayLike = 1.0, *, dof: int | None = None) -> PDGains:
    """PD gains placing the poles of the CT error dynamics ``ë + Kd ė + Kp e = 0``.

    The characteristic polynomial ``s² + Kd s + Kp`` is made ``s² + 2ζωn s + ωn²``::

        Kp = ωn²,    Kd = 2ζωn,

    whose poles are ``-ζωn ± ωn √(ζ² - 1)``.

    Args:
        omega_n: natural frequencies ``ωn`` [rad/s], scalar or ``(dof,)``, > 0.
        zeta: damping ratios ``ζ`` [-], scalar or ``(dof,)``, > 0 (1 is critical damping).
        dof: the number of joints, needed only to broadcast scalars to more than one joint.

    Returns:
        The gains ``kp`` [1/s²] and ``kd`` [1/s], each of shape ``(dof,)``.

    Raises:
        ShapeError: an argument is neither a scalar nor of the common shape ``(dof,)``.
        InvalidParameterError: ``omega_n`` or ``zeta`` is not > 0, or ``dof`` is not >= 1.
    """
    omega, damping = _per_joint(dof, omega_n=omega_n, zeta=zeta)
    _require_positive_entries(omega, "omega_n")
    _require_positive_entries(damping, "zeta")
    return PDGains(kp=omega**2, kd=2.0 * damping * omega)


def pid_gains(
    omega_n: ArrayLike,
    zeta: ArrayLike = 1.0,
    pole: ArrayLike | None = None,
    *,
    dof: int | None = None,
) -> PIDGains:
    """PID gains placing the poles of the CT error dynamics ``e⃛ + Kd ë + Kp ė + Ki e = 0``.

    The characteristic polynomial ``s³ + Kd s² + Kp s + Ki`` is made
    ``(s² + 2ζωn s + ωn²)(s + a)``; matching coefficients::

        Kd = 2ζωn + a,    Kp = 2ζωn·a + ωn²,    Ki = ωn²·a.

    Args:
        omega_n: natural frequencies ``ωn`` of the pole pair [rad/s], scalar or ``(dof,)``, > 0.
        zeta: damping ratios ``ζ`` of the pair [-], scalar or ``(dof,)``, > 0.
        pole: ``a``, where the third pole sits at ``s = -a`` [1/s], scalar or ``(dof,)``, > 0.
            Default ``a = ωn``: the integral pole is then as fast as the pair (with ``ζ = 1``
            all three poles sit at ``-ωn``), so adding integral action does not slow the
            settling of the PD design; a small ``a`` leaves a slow ``e^(-a t)`` tail.
        dof: the number of joints, needed only to broadcast scalars to more than one joint.

    Returns:
        The gains ``kp`` [1/s²], ``kd`` [1/s] and ``ki`` [1/s³], each of shape ``(dof,)``.

    Raises:
        ShapeError: an argument is neither a scalar nor of the common shape ``(dof,)``.
        InvalidParameterError: ``omega_n``, ``zeta`` or ``pole`` is not > 0, or ``dof`` < 1.
    """
    omega, damping, a = _per_joint(
        dof, omega_n=omega_n, zeta=zeta, pole=omega_n if pole is None else pole
    )
    _require_positive_entries(omega, "omega_n")
    _require_positive_entries(damping, "zeta")
    _require_positive_entries(a, "pole")
    return PIDGains(
        kp=2.0 * damping * omega * a + omega**2,
        kd=2.0 * damping * omega + a,
        ki=omega**2 * a,
    )


def pid_from_ki(
    ki: ArrayLike, omega_n: ArrayLike, zeta: ArrayLike = 1.0, *, dof: int | None = None
) -> PIDDesign:
    """The PID design with a given integral gain ``Ki`` and pole pair ``(ωn, ζ)``.

    This is the design procedure of the 2-DOF lab report: ``Ki`` is fixed and the third pole
    follows from ``Ki = ωn²·a``, i.e. ``a = Ki / ωn²``; then ``Kd = 2ζωn + a`` and
    ``Kp = 2ζωn·a + ωn²`` as in :func:`pid_gains`. The report's values are reproduced:

    * ``Ki = 500, ωn = 50, ζ = 1`` gives ``a = 0.2``, ``Kp = 2520``, ``Kd = 100.2`` (CT PID,
      section 2.2; the report's text says ``ωn = 8`` rad/s, but its gains are those of
      ``ωn = 50`` rad/s — ``ωn = 8`` would give ``Kp = 189.6``, ``Kd = 23.8``);
    * ``Ki = 1000, ωn = 50`` gives ``Kp = 2540``, ``Kd = 100.4``, and ``Ki = 1000, ωn = 10``
      gives ``Kp = 300``, ``Kd = 30`` (independent-joint PID, section 3.2).

    Args:
        ki: integral gains ``Ki`` [1/s³], scalar or ``(dof,)``, > 0.
        omega_n: natural frequencies ``ωn`` of the pole pair [rad/s], scalar or ``(dof,)``, > 0.
        zeta: damping ratios ``ζ`` of the pair [-], scalar or ``(dof,)``, > 0.
        dof: the number of joints, needed only to broadcast scalars to more than one joint.

    Returns:
        The design: ``omega_n``, ``zeta``, ``pole = Ki / ωn²`` and the gains (whose ``ki`` is
        the given ``Ki``), each of shape ``(dof,)``.

    Raises:
        ShapeError: an argument is neither a scalar nor of the common shape ``(dof,)``.
        InvalidParameterError: ``ki``, ``omega_n`` or ``zeta`` is not > 0, or ``dof`` < 1.
    """
    integral, omega, damping = _per_joint(dof, ki=ki, omega_n=omega_n, zeta=zeta)
    _require_positive_entries(integral, "ki")
    _require_positive_entries(omega, "omega_n")
    _require_positive_entries(damping, "zeta")
    a = integral / omega**2
    gains = PIDGains(
        kp=2.0 * damping * omega * a + omega**2,
        kd=2.0 * damping * omega + a,
        ki=integral,
    )
    return PIDDesign(omega_n=omega, zeta=damping, pole=a, gains=gains)


def pid_design(kp: ArrayLike, kd: ArrayLike, ki: ArrayLike) -> PIDDesign:
    """Factor the CT PID polynomial: the inverse of :func:`pid_gains`.

    ``s³ + Kd s² + Kp s + Ki`` is written as ``(s² + 2ζωn s + ωn²)(s + a)``. The third pole
    ``-a`` is the real root of smallest magnitude and the pair is the other two roots
    ``r₁, r₂``: ``ωn² = r₁ r₂`` and ``2ζωn = -(r₁ + r₂)``. When all three roots are real
    this makes ``-a`` the slowest pole and ``ζ >= 1`` (the lab's ``Kp = 2520, Kd = 100.2,
    Ki = 500`` give back ``ωn = 50``, ``ζ = 1``, ``a = 0.2``); a design whose ``a`` is faster
    than a real pair is recovered as an equivalent factorisation, not the original one. The
    split is ill-conditioned when ``-a`` coincides with the pair (a triple root, as for the
    default pole of :func:`pid_gains` with ``ζ = 1``): expect relative errors near 1e-5 there.

    The gains are checked first with :func:`check_ct_pid`. ``Ki = 0`` gives ``a = 0`` (PD).

    Args:
        kp: proportional gains ``Kp`` [1/s²], scalar or ``(dof,)``.
        kd: derivative gains ``Kd`` [1/s], scalar or ``(dof,)``.
        ki: integral gains ``Ki`` [1/s³], scalar or ``(dof,)``.

    Returns:
        ``omega_n`` [rad/s], ``zeta`` [-], ``pole`` [1/s] and the gains, each ``(dof,)``.

    Raises:
        ShapeError: an argument is neither a scalar nor of the common shape ``(dof,)``.
        UnstableGainsError: a stability condition of :func:`check_ct_pid` is violated, or the
            polynomial has no factor ``s² + 2ζωn s + ωn²`` with ``ωn > 0`` (``Kp = Ki = 0``).

    Warns:
        MarginalStabilityWarning: a stability condition holds with equality (then ``ζ = 0``
            or ``a = 0`` up to rounding).
    """
    p, d, i = _per_joint(None, kp=kp, kd=kd, ki=ki)
    _check_ct(p, d, i, _DEFAULT_RTOL, stacklevel=4)
    omega_sq = np.empty_like(p)
    pair_sum = np.empty_like(p)
    a = np.empty_like(p)
    for joint, row in enumerate(np.column_stack([np.ones_like(p), d, p, i])):
        roots = np.roots(row).astype(np.complex128)
        real = np.flatnonzero(roots.imag == 0.0)  # a real cubic has at least one real root
        third = real[np.argmin(np.abs(roots[real]))]
        pair = np.delete(roots, third)
        a[joint] = -roots[third].real
        omega_sq[joint] = (pair[0] * pair[1]).real
        pair_sum[joint] = (pair[0] + pair[1]).real
    degenerate = np.flatnonzero(omega_sq <= 0.0)
    if degenerate.size:
        detail = "; ".join(
            f"joint {j}: s^3 + {d[j]:.6g} s^2 + {p[j]:.6g} s + {i[j]:.6g} has no factor "
            "s^2 + 2ζωn s + ωn^2 with ωn > 0"
            for j in degenerate
        )
        raise UnstableGainsError("Kp > 0", degenerate.tolist(), detail)
    omega = np.sqrt(omega_sq)
    return PIDDesign(
        omega_n=omega, zeta=-pair_sum / (2.0 * omega), pole=a, gains=PIDGains(kp=p, kd=d, ki=i)
    )


def characteristic_polynomial(
    kp: ArrayLike,
    kd: ArrayLike,
    ki: ArrayLike | None = None,
    *,
    inertia: ArrayLike = 1.0,
    damping: ArrayLike = 0.0,
) -> FloatArray:
    """Closed-loop characteristic polynomials, one row per joint, highest power first.

    For the joint model ``J θ̈ + B θ̇ = u`` (``J = 1, B = 0`` is the CT error dynamics)::

        PD:   Δ(s) = J s² + (B + Kd) s + Kp            -> row [J, B + Kd, Kp]
        PID:  Δ(s) = J s³ + (B + Kd) s² + Kp s + Ki    -> row [J, B + Kd, Kp, Ki]

    Args:
        kp: proportional gains ``Kp`` [1/s² for CT, N·m/rad for a joint], scalar or ``(dof,)``.
        kd: derivative gains ``Kd`` [1/s, N·m·s/rad], scalar or ``(dof,)``.
        ki: integral gains ``Ki`` [1/s³, N·m/(rad·s)], scalar or ``(dof,)``; ``None`` for PD.
        inertia: joint inertias ``J`` [kg·m²], scalar or ``(dof,)``, > 0.
        damping: viscous damping ``B`` [N·m·s/rad], scalar or ``(dof,)``.

    Returns:
        The coefficients, shape ``(dof, 3)`` for PD or ``(dof, 4)`` for PID.

    Raises:
        ShapeError: an argument is neither a scalar nor of the common shape ``(dof,)``.
        InvalidParameterError: ``inertia`` is not > 0.
    """
    if ki is None:
        p, d, j, b = _per_joint(None, kp=kp, kd=kd, inertia=inertia, damping=damping)
        columns = [j, b + d, p]
    else:
        p, d, i, j, b = _per_joint(None, kp=kp, kd=kd, ki=ki, inertia=inertia, damping=damping)
        columns = [j, b + d, p, i]
    _require_positive_entries(j, "inertia")
    return np.column_stack(columns)


def closed_loop_poles(
    kp: ArrayLike,
    kd: ArrayLike,
    ki: ArrayLike | None = None,
    *,
    inertia: ArrayLike = 1.0,
    damping: ArrayLike = 0.0,
) -> ComplexArray:
    """The roots of :func:`characteristic_polynomial`, per joint (same arguments).

    Returns:
        The poles [1/s], complex, shape ``(dof, 2)`` for PD or ``(dof, 3)`` for PID, each row
        sorted by real part, then imaginary part.

    Raises:
        ShapeError: an argument is neither a scalar nor of the common shape ``(dof,)``.
        InvalidParameterError: ``inertia`` is not > 0.
    """
    rows = characteristic_polynomial(kp, kd, ki, inertia=inertia, damping=damping)
    return np.array([np.sort_complex(np.roots(row)) for row in rows], dtype=np.complex128)


def sampled_ct_eigenvalues(kp: ArrayLike, kd: ArrayLike, period: float) -> ComplexArray:
    """The eigenvalues of the computed-torque PD loop sampled with a zero-order hold, per joint.

    With exact computed torque each joint's error is a double integrator driven by the PD law
    held over the period T: ë(t) = −(Kp e_k + Kd ė_k) for t in [t_k, t_k + T). Its one-period map
    is

        x_{k+1} = (A − b K) x_k,   x = (e, ė),   A = [[1, T], [0, 1]],   b = (T²/2, T),
        K = (Kp, Kd),

    whose eigenvalues z decide the sampled loop: |z| < 1 decays, |z| = 1 is marginal, |z| > 1
    grows; a negative real z alternates sign every period (ringing at the Nyquist frequency).
    For Kp = 100, Kd = 20: 0.989 and 0.991 at T = 1 ms, 0.18 and 0.70 at 50 ms, −1 and 0.5 at
    100 ms, −2.48 and 0.35 at 150 ms.

    Args:
        kp: proportional gains [1/s²], scalar or ``(dof,)``.
        kd: derivative gains [1/s], scalar or ``(dof,)``.
        period: the control period T [s].

    Returns:
        The eigenvalues, complex, shape ``(dof, 2)``, each row sorted by real part.

    Raises:
        ShapeError: the gains are neither scalars nor of one shape ``(dof,)``.
        InvalidParameterError: ``period`` is not a finite number > 0.
    """
    require_positive(period, "period")
    kp_j, kd_j = _per_joint(None, kp=kp, kd=kd)
    T = float(period)
    rows = []
    for p, d in zip(kp_j, kd_j, strict=True):
        closed = np.array([[1.0 - 0.5 * T * T * p, T - 0.5 * T * T * d], [-T * p, 1.0 - T * d]])
        rows.append(np.sort_complex(np.linalg.eigvals(closed).astype(np.complex128)))
    return np.array(rows, dtype=np.complex128)


def routh_hurwitz(coefficients: ArrayLike) -> RouthResult:
    """The Routh–Hurwitz test of ``c₀ sⁿ + c₁ sⁿ⁻¹ + ... + cₙ``.

    Rows 0 and 1 of the Routh array hold ``c₀, c₂, c₄, ...`` and ``c₁, c₃, c₅, ...``; each
    further entry is ``r[k][j] = (r[k-1][0] r[k-2][j+1] - r[k-2][0] r[k-1][j+1]) / r[k-1][0]``.
    The number of sign changes down the first column is the number of roots in the open
    right half-plane.

    An entry is taken as exactly zero when it is the difference of two products that cancel
    to within 1e-12 of their size. Two zero cases are handled:

    * a row of zeros (roots symmetric about the origin, such as ``±jω``) is replaced by the
      coefficients of the derivative of the auxiliary polynomial formed from the row above;
    * a lone zero in the first column is replaced by a small ``ε > 0`` (1e-9 times the row's
      largest entry), i.e. the ``ε -> 0⁺`` limit of the count.

    Either case sets ``marginal``: the polynomial is not Hurwitz.

    Args:
        coefficients: ``c₀, ..., cₙ`` with ``n >= 1``, highest power first, ``c₀ != 0``.

    Returns:
        The Routh array, its first column, the number of sign changes, ``stable`` and
        ``marginal``.

    Raises:
        ShapeError: ``coefficients`` is not a vector of length >= 2.
        InvalidParameterError: the coefficients are not finite, or ``c₀ = 0``.
    """
    c = as_float_array(coefficients, "coefficients")
    if c.ndim != 1 or c.size < 2:
        raise ShapeError("coefficients", "(n + 1,) with n >= 1", c.shape)
    if c[0] == 0.0:
        raise InvalidParameterError(
            "coefficients", c.tolist(), "the leading coefficient must be nonzero"
        )
    degree = c.size - 1
    table = np.zeros((degree + 1, degree // 2 + 1))
    table[0, : c[0::2].size] = c[0::2]
    table[1, : c[1::2].size] = c[1::2]
    marginal = False
    for k in range(1, degree + 1):
        if k >= 2:
            above, row = table[k - 2], table[k - 1]
            first = row[0] * above[1:]
            second = above[0] * row[1:]
            difference = first - second
            cancelled = np.abs(difference) <= _ROUTH_ZERO_RTOL * (np.abs(first) + np.abs(second))
            table[k, :-1] = np.where(cancelled, 0.0, difference) / row[0]
        if not np.any(table[k]):
            marginal = True
            power = degree - k + 1  # the auxiliary polynomial is built from row k - 1
            table[k] = table[k - 1] * (power - 2.0 * np.arange(table.shape[1])).clip(min=0.0)
        if table[k, 0] == 0.0:
            marginal = True
            table[k, 0] = _ROUTH_EPSILON * float(np.max(np.abs(table[k])))
    first_column = table[:, 0].copy()
    signs = np.sign(first_column)
    sign_changes = int(np.count_nonzero(signs[1:] != signs[:-1]))
    return RouthResult(
        table=table,
        first_column=first_column,
        sign_changes=sign_changes,
        stable=sign_changes == 0 and not marginal,
        marginal=marginal,
    )


def check_ct_pid(
    kp: ArrayLike, kd: ArrayLike, ki: ArrayLike | None = None, *, rtol: float = _DEFAULT_RTOL
) -> None:
    """Check the stability of the CT error dynamics with a PD or PID outer loop.

    Routh–Hurwitz on ``s² + Kd s + Kp`` (PD) gives ``Kp > 0`` and ``Kd > 0``; on
    ``s³ + Kd s² + Kp s + Ki`` (PID) it gives ``Kp > 0``, ``Kd > 0``, ``Ki >= 0`` and
    ``Kd·Kp > Ki`` (``Ki = 0`` is a PD loop with an idle integrator).

    A condition ``lhs > rhs`` holds with equality when ``|lhs - rhs| <= rtol·max(|lhs|, |rhs|)``
    (for ``rhs = 0`` only ``lhs = 0`` does); the loop is then marginally stable and a warning is
    issued instead of an error.

    Args:
        kp: proportional gains ``Kp`` [1/s²], scalar or ``(dof,)``.
        kd: derivative gains ``Kd`` [1/s], scalar or ``(dof,)``.
        ki: integral gains ``Ki`` [1/s³], scalar or ``(dof,)``; ``None`` for a PD loop.
        rtol: the relative tolerance of equality, >= 0.

    Raises:
        ShapeError: an argument is neither a scalar nor of the common shape ``(dof,)``.
        InvalidParameterError: ``rtol`` is negative.
        UnstableGainsError: a condition is violated; the first violated one (in the order
            above) is named in ``condition``, with every joint that violates it in ``joints``.

    Warns:
        MarginalStabilityWarning: a condition holds with equality (one warning per condition).
    """
    tolerance = require_positive(rtol, "rtol", strict=False)
    if ki is None:
        p, d = _per_joint(None, kp=kp, kd=kd)
        i = None
    else:
        p, d, i = _per_joint(None, kp=kp, kd=kd, ki=ki)
    _check_ct(p, d, i, tolerance, stacklevel=4)


def check_joint_pid(
    kp: ArrayLike,
    kd: ArrayLike,
    ki: ArrayLike,
    *,
    inertia: ArrayLike,
    damping: ArrayLike = 0.0,
    rtol: float = _DEFAULT_RTOL,
) -> None:
    """Check the stability of independent-joint PID loops on ``J θ̈ + B θ̇ = u``.

    Routh–Hurwitz on ``Δ(s) = J s³ + (B + Kd) s² + Kp s + Ki`` with ``J > 0`` gives
    ``B + Kd > 0``, ``Ki >= 0`` and ``Ki < (B + Kd)·Kp / J``, which with ``Ki > 0`` implies
    ``Kp > 0``. ``Ki = 0`` is a PD loop, ``Δ(s) = s (J s² + (B + Kd) s + Kp)``, whose
    condition is ``Kp > 0``. The conditions checked, in order, are therefore ``B + Kd > 0``,
    ``Kp > 0``, ``Ki >= 0`` and ``Ki < (B + Kd)*Kp/J``; equality is treated as in
    :func:`check_ct_pid`.

    Args:
        kp: proportional gains ``Kp`` [N·m/rad], scalar or ``(dof,)``.
        kd: derivative gains ``Kd`` [N·m·s/rad], scalar or ``(dof,)``.
        ki: integral gains ``Ki`` [N·m/(rad·s)], scalar or ``(dof,)``.
        inertia: joint inertias ``J`` [kg·m²] (reflected to the joint), scalar or ``(dof,)``, > 0.
        damping: viscous damping ``B`` [N·m·s/rad], scalar or ``(dof,)``.
        rtol: the relative tolerance of equality, >= 0.

    Raises:
        ShapeError: an argument is neither a scalar nor of the common shape ``(dof,)``.
        InvalidParameterError: ``inertia`` is not > 0 or ``rtol`` is negative.
        UnstableGainsError: a condition is violated; the first violated one is named in
            ``condition``, with every joint that violates it in ``joints``.

    Warns:
        MarginalStabilityWarning: a condition holds with equality (one warning per condition).
    """
    tolerance = require_positive(rtol, "rtol", strict=False)
    p, d, i, j, b = _per_joint(None, kp=kp, kd=kd, ki=ki, inertia=inertia, damping=damping)
    _require_positive_entries(j, "inertia")
    zero = np.zeros_like(p)
    conditions = [
        _Condition("B + Kd > 0", "B + Kd", b + d, "0", zero, strict=True),
        _Condition("Kp > 0", "Kp", p, "0", zero, strict=True),
        _Condition("Ki >= 0", "Ki", i, "0", zero, strict=False),
        _Condition("Ki < (B + Kd)*Kp/J", "(B + Kd)*Kp/J", (b + d) * p / j, "Ki", i, strict=True),
    ]
    _enforce(conditions, tolerance, stacklevel=3)


def _check_ct(
    kp: FloatArray, kd: FloatArray, ki: FloatArray | None, rtol: float, *, stacklevel: int
) -> None:
    """Enforce the CT PD/PID conditions of :func:`check_ct_pid` on validated vectors."""
    zero = np.zeros_like(kp)
    conditions = [
        _Condition("Kp > 0", "Kp", kp, "0", zero, strict=True),
        _Condition("Kd > 0", "Kd", kd, "0", zero, strict=True),
    ]
    if ki is not None:
        conditions += [
            _Condition("Ki >= 0", "Ki", ki, "0", zero, strict=False),
            _Condition("Kd*Kp > Ki", "Kd*Kp", kd * kp, "Ki", ki, strict=True),
        ]
    _enforce(conditions, rtol, stacklevel=stacklevel)


def _enforce(conditions: list[_Condition], rtol: float, *, stacklevel: int) -> None:
    """Raise for the first violated condition, else warn for each one that holds with equality."""
    marginal: list[tuple[_Condition, NDArray[np.intp]]] = []
    for condition in conditions:
        margin = condition.lhs - condition.rhs
        tolerance = rtol * np.maximum(np.abs(condition.lhs), np.abs(condition.rhs))
        violated = np.flatnonzero(margin < -tolerance)
        if violated.size:
            raise UnstableGainsError(
                condition.text, violated.tolist(), _describe(condition, violated, violated=True)
            )
        if condition.strict:
            equal = np.flatnonzero(np.abs(margin) <= tolerance)
            if equal.size:
                marginal.append((condition, equal))
    for condition, joints in marginal:
        warnings.warn(
            MarginalStabilityWarning(
                f"stability condition {condition.text} holds with equality for joints "
                f"{joints.tolist()} ({_describe(condition, joints, violated=False)}): "
                "the loop is only marginally stable"
            ),
            stacklevel=stacklevel,
        )


def _describe(condition: _Condition, joints: NDArray[np.intp], *, violated: bool) -> str:
    """``"joint 0: Kd*Kp = 100 < Ki = 500; ..."``, or ``"joint 0: Kd*Kp = 1, Ki = 1"`` if equal."""
    parts = []
    for j in joints:
        text = f"joint {j}: {condition.lhs_name} = {condition.lhs[j]:.6g}"
        if condition.rhs_name == "0":
            text += " < 0" if violated else ""
        else:
            relation = " <" if violated else ","
            text += f"{relation} {condition.rhs_name} = {condition.rhs[j]:.6g}"
        parts.append(text)
    return "; ".join(parts)


def _per_joint(dof: int | None, **values: ArrayLike) -> list[FloatArray]:
    """Convert per-joint arguments to float vectors of one common shape ``(dof,)``.

    Scalars broadcast. Without ``dof`` the length comes from the first vector argument, or is 1
    when every argument is a scalar.

    Raises:
        ShapeError: an argument is not a scalar or a vector of the common length (>= 1).
        InvalidParameterError: a value is not finite, or ``dof`` is not an integer >= 1.
    """
    arrays = {name: as_float_array(value, name) for name, value in values.items()}
    for name, array in arrays.items():
        if array.ndim > 1:
            raise ShapeError(
                name, "scalar or (dof,)" if dof is None else f"scalar or ({dof},)", array.shape
            )
    if dof is None:
        lengths = {name: array.size for name, array in arrays.items() if array.ndim == 1}
        size = next(iter(lengths.values()), 1)
        if size == 0:
            raise ShapeError(next(iter(lengths)), "scalar or (n,) with n >= 1", (0,))
    elif isinstance(dof, bool) or not isinstance(dof, (int, np.integer)) or dof < 1:
        raise InvalidParameterError("dof", dof, "must be an integer >= 1")
    else:
        size = int(dof)
    return [as_vector(array, size, name) for name, array in arrays.items()]


def _require_positive_entries(values: FloatArray, name: str) -> None:
    """Raise :class:`InvalidParameterError` naming the joints where ``values`` is not > 0."""
    bad = np.flatnonzero(values <= 0.0)
    if bad.size:
        raise InvalidParameterError(
            name, values[bad].tolist(), f"must be > 0 (joints {bad.tolist()})"
        )


# ---------------------------------------------------------------------- joint torque loops
#
# An SEA joint with its link held fixed (q = q̇ = 0) under the torque loop of
# :class:`ctkit.controllers.JointTorqueLoop`,
#
#     B θ̈ + B_m θ̇ + τ_s = τ_m,   τ_s = K θ + D θ̇,   τ_m = τ_d + K_τ (τ_d − τ_s) − D_τ K θ̇,
#
# (the loop's τ̇_s is the elastic part K (θ̇ − q̇)) has the closed-loop transfer function
#
#     τ_s / τ_d = (1 + K_τ)(D s + K) / (B s² + (B_m + (1 + K_τ) D + D_τ K) s + (1 + K_τ) K),
#
# a second-order low-pass of unit DC gain, natural frequency ω_τ = √((1 + K_τ) K / B) (the
# locked-link bandwidth) and damping ratio ζ_τ = (B_m + (1 + K_τ) D + D_τ K) / (2 B ω_τ).

TORQUE_LOOP_SEPARATION = 5.0
"""The time-scale separation ω_τ / ωn below which :func:`check_torque_loop_bandwidth` warns.

The outer loop (a CT with error dynamics s² + 2ζωn s + ωn²) is designed as if the torque loop
were a perfect torque source; the inner loop's low-pass adds, at the outer loop's ωn, the phase
lag atan2(2ζ_τ r⁻¹, 1 − r⁻²) with r = ω_τ/ωn: 16° for ζ_τ = 0.7 and 23° for ζ_τ = 1 at r = 5,
which the outer loop's phase margin absorbs. Below r = 5 the inner loop's poles sit near the outer
loop's and the rigid design no longer predicts the response.
"""


class TorqueLoopGains(NamedTuple):
    """The gains of a joint torque loop, per joint ``(nv,)``.

    Attributes:
        gain: K_τ [-], the torque-error gain (0 on rigid joints).
        derivative: D_τ [s], the torque-derivative gain (0 on rigid joints).
    """

    gain: FloatArray
    derivative: FloatArray


def stiffness_vector(stiffness: ArrayLike, size: int | None = None) -> FloatArray:
    """Spring stiffnesses K [N·m/rad] per joint: > 0, ``np.inf`` for a rigid joint.

    Args:
        stiffness: a scalar or a vector.
        size: the number of joints a scalar is repeated for (a vector must have it), or ``None``.

    Raises:
        InvalidParameterError: a stiffness is NaN, not > 0, or not a real number.
        ShapeError: neither a scalar nor a vector (of ``size``).
    """
    try:
        raw = np.asarray(stiffness)
        if raw.dtype.kind not in "fiub":
            raise TypeError(f"dtype {raw.dtype}")
        values = np.array(raw, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError("stiffness", stiffness, "expected real numbers") from exc
    if values.ndim > 1:
        raise ShapeError("stiffness", "scalar or (nv,)", values.shape)
    if np.any(np.isnan(values)) or np.any(values <= 0.0):
        raise InvalidParameterError(
            "stiffness", stiffness, "K must be > 0 [N·m/rad] per joint (np.inf: a rigid joint)"
        )
    if size is None:
        return values.reshape(-1)
    if values.ndim == 0:
        return np.full(size, float(values))
    if values.shape != (size,):
        raise ShapeError("stiffness", f"scalar or ({size},)", values.shape)
    return values


def torque_loop_gains(
    stiffness: ArrayLike,
    motor_inertia: ArrayLike,
    bandwidth: ArrayLike,
    damping_ratio: ArrayLike = 1.0,
    *,
    motor_damping: ArrayLike = 0.0,
    spring_damping: ArrayLike = 0.0,
) -> TorqueLoopGains:
    """The torque-loop gains that give the locked-link loop ω_τ and ζ_τ.

    K_τ = ω_τ² B / K − 1 and D_τ = (2 ζ_τ ω_τ B − B_m − (1 + K_τ) D) / K, from the locked-link
    transfer function above (module section "joint torque loops"). Rigid joints (K = inf) get 0.

    Args:
        stiffness: K [N·m/rad] per joint (np.inf: rigid).
        motor_inertia: B [kg·m²], link side, > 0.
        bandwidth: ω_τ [rad/s], > 0; at least √(K/B), the open-loop spring mode (K_τ >= 0).
        damping_ratio: ζ_τ, > 0.
        motor_damping: B_m [N·m·s/rad], >= 0.
        spring_damping: D [N·m·s/rad], >= 0.

    Raises:
        InvalidParameterError: a parameter out of range, ω_τ below √(K/B) (the loop would slow
            the spring down: K_τ < 0), or the passive damping alone exceeding ζ_τ (D_τ < 0).
        ShapeError: the per-joint arguments do not share one length.
    """
    size = _common_size(
        stiffness, motor_inertia, bandwidth, damping_ratio, motor_damping, spring_damping
    )
    inertia, omega, zeta, friction, damping = _per_joint(
        size,
        motor_inertia=motor_inertia,
        bandwidth=bandwidth,
        damping_ratio=damping_ratio,
        motor_damping=motor_damping,
        spring_damping=spring_damping,
    )
    k = stiffness_vector(stiffness, size)
    for values, name in ((inertia, "motor_inertia"), (omega, "bandwidth"), (zeta, "damping_ratio")):
        _require_positive_entries(values, name)
    for values, name in ((friction, "motor_damping"), (damping, "spring_damping")):
        if np.any(values < 0.0):
            raise InvalidParameterError(name, values.tolist(), "must be >= 0 per joint")
    elastic = np.isfinite(k)
    ks = np.where(elastic, k, 1.0)
    gain = np.where(elastic, omega**2 * inertia / ks - 1.0, 0.0)
    slow = np.flatnonzero(gain < 0.0)
    if slow.size:
        spring_mode = np.sqrt(ks / inertia)
        raise InvalidParameterError(
            "bandwidth",
            omega[slow].tolist(),
            f"below the open-loop spring mode √(K/B) = {spring_mode[slow].tolist()} rad/s of "
            f"joints {slow.tolist()}: a torque loop this slow would need K_τ < 0; raise it",
        )
    derivative = np.where(
        elastic, (2.0 * zeta * omega * inertia - friction - (1.0 + gain) * damping) / ks, 0.0
    )
    over = np.flatnonzero(derivative < 0.0)
    if over.size:
        raise InvalidParameterError(
            "damping_ratio",
            zeta[over].tolist(),
            f"the motor and spring damping alone already exceed it on joints {over.tolist()} "
            "(D_τ would be < 0): raise damping_ratio",
        )
    return TorqueLoopGains(gain=gain, derivative=derivative)


def torque_loop_bandwidth(
    stiffness: ArrayLike, motor_inertia: ArrayLike, gain: ArrayLike
) -> FloatArray:
    """The locked-link bandwidth ω_τ = √((1 + K_τ) K / B) [rad/s] per joint (inf where rigid).

    Raises:
        InvalidParameterError: K not > 0, B not > 0 on an elastic joint, or K_τ <= −1.
        ShapeError: the arguments do not share one length.
    """
    size = _common_size(stiffness, motor_inertia, gain)
    k = stiffness_vector(stiffness, size)
    inertia, kt = _per_joint(size, motor_inertia=motor_inertia, gain=gain)
    elastic = np.isfinite(k)
    _require_positive_entries(inertia[elastic], "motor_inertia")
    _require_positive_entries(1.0 + kt, "1 + gain")
    ratio = np.divide((1.0 + kt) * k, inertia, out=np.full(k.shape, np.inf), where=elastic)
    bandwidth: FloatArray = np.sqrt(ratio)
    return bandwidth


def torque_loop_polynomials(
    stiffness: ArrayLike,
    motor_inertia: ArrayLike,
    gain: ArrayLike,
    derivative: ArrayLike,
    *,
    motor_damping: ArrayLike = 0.0,
    spring_damping: ArrayLike = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """The locked-link transfer function τ_s/τ_d of each elastic joint's torque loop.

    num(s) = (1 + K_τ)(D s + K),  den(s) = B s² + (B_m + (1 + K_τ) D + D_τ K) s + (1 + K_τ) K.

    Args:
        stiffness: K [N·m/rad] per joint, finite (an elastic joint).
        motor_inertia: B [kg·m²].
        gain: K_τ [-].
        derivative: D_τ [s].
        motor_damping: B_m [N·m·s/rad].
        spring_damping: D [N·m·s/rad].

    Returns:
        ``(num, den)``, each ``(nv, 3)``: the coefficients of s², s, 1 per joint.

    Raises:
        InvalidParameterError: a stiffness is not finite and > 0.
        ShapeError: the arguments do not share one length.
    """
    size = _common_size(stiffness, motor_inertia, gain, derivative, motor_damping, spring_damping)
    k = stiffness_vector(stiffness, size)
    if not np.all(np.isfinite(k)):
        raise InvalidParameterError("stiffness", stiffness, "a rigid joint has no torque loop")
    inertia, kt, dt, friction, damping = _per_joint(
        size,
        motor_inertia=motor_inertia,
        gain=gain,
        derivative=derivative,
        motor_damping=motor_damping,
        spring_damping=spring_damping,
    )
    loop = 1.0 + kt
    num = np.stack([np.zeros_like(k), loop * damping, loop * k], axis=-1)
    den = np.stack([inertia, friction + loop * damping + dt * k, loop * k], axis=-1)
    return num, den


def check_torque_loop_bandwidth(
    torque_bandwidth: ArrayLike,
    omega_n: ArrayLike,
    *,
    separation: float = TORQUE_LOOP_SEPARATION,
    stacklevel: int = 2,
) -> bool:
    """Warn when a torque loop is not ``separation`` times faster than the outer loop.

    The rule (see :data:`TORQUE_LOOP_SEPARATION`): ω_τ >= separation × ωn on every joint.

    Args:
        torque_bandwidth: ω_τ [rad/s] per joint (inf on rigid joints).
        omega_n: the outer loop's natural frequency ωn [rad/s] per joint.
        separation: the ratio asked for, > 0.
        stacklevel: for :func:`warnings.warn`.

    Returns:
        Whether the rule holds on every joint.

    Warns:
        TorqueLoopBandwidthWarning: naming the joints, their ω_τ and ωn, and the fix.
    """
    ratio = require_positive(separation, "separation")
    bandwidth = np.asarray(torque_bandwidth, dtype=np.float64).reshape(-1)
    (omega,) = _per_joint(bandwidth.size, omega_n=omega_n)
    slow = np.flatnonzero(bandwidth < ratio * omega)
    if not slow.size:
        return True
    warnings.warn(
        TorqueLoopBandwidthWarning(
            f"the torque loop of joints {slow.tolist()} (ω_τ = {bandwidth[slow].tolist()} rad/s) "
            f"is not {ratio:g}× faster than the outer loop (ωn = {omega[slow].tolist()} rad/s): "
            "the rigid design does not hold; raise the torque-loop gain (ω_τ = √((1 + K_τ) K / B)) "
            "or lower the outer loop's ωn",
            slow.tolist(),
        ),
        stacklevel=stacklevel,
    )
    return False


def _common_size(*values: ArrayLike) -> int:
    """The length of the first vector among ``values`` (1 when all are scalars)."""
    return next((int(np.size(value)) for value in values if np.ndim(value) == 1), 1)
