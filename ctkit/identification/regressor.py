"""The Slotine–Li regressor Y(q, q̇, q̇_r, q̈_r), exact, from Pinocchio's joint-torque regressor.

Adaptive control needs the reference torque written linearly in the inertial parameters π (ten
per joint's body, in Pinocchio's order; see :meth:`ctkit.RobotModel.inertial_parameters`):

    Y(q, q̇, q̇_r, q̈_r) π = M(q) q̈_r + C(q, q̇) q̇_r + g(q),

with the Coriolis matrix C of ``pin.computeCoriolisMatrix`` (Ṁ − 2C skew-symmetric, the property
the Slotine–Li stability proof needs). Pinocchio's ``computeJointTorqueRegressor`` gives the
regressor Y_τ(q, u, a) of inverse dynamics, Y_τ π = M a + C(q, u) u + g, where C multiplies the
velocity it is evaluated at. The Slotine–Li form follows from two such calls, never from hand
derivation:

* Pinocchio's C is the Christoffel matrix, C(q, u)w = Σ_jk Γ_ijk u_j w_k with Γ_ijk symmetric in
  (j, k), so C(q, u)w = C(q, w)u (checked by :func:`check_christoffel_coriolis`);
* hence the polarisation identity C(q, q̇)q̇_r = ¼[h(q̇ + q̇_r) − h(q̇ − q̇_r)], h(u) = C(q, u)u;
* and, as RNEA is linear in a and its gravity term enters each call once,

      Y = (5/4) Y_τ(q, (q̇ + q̇_r)/√5, (4/5) q̈_r) − (1/4) Y_τ(q, q̇ − q̇_r, 0),

  since (5/4)[(4/5) M q̈_r + (1/5) h(q̇ + q̇_r) + g] − (1/4)[h(q̇ − q̇_r) + g] is the sum above.

Two regressor calls cost about 15 µs on the Panda (``benchmarks/bench_regressor.py``); building the
columns one parameter direction at a time (M, C and g of a model whose body inertia is that
direction) gives the same matrix to round-off for about 100 times the cost (1.5 ms), and is what
the tests compare with.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_vector
from ctkit.exceptions import InvalidParameterError
from ctkit.model import RobotModel

__all__ = ["check_christoffel_coriolis", "mass_matrix_of", "slotine_li_regressor"]

_SQRT5 = math.sqrt(5.0)


def slotine_li_regressor(
    model: RobotModel, q: ArrayLike, v: ArrayLike, v_ref: ArrayLike, a_ref: ArrayLike
) -> FloatArray:
    """Y(q, q̇, q̇_r, q̈_r) ``(nv, 10·(njoints − 1))`` with Y π = M q̈_r + C(q, q̇) q̇_r + g [N·m].

    Args:
        model: the robot model; π is its :meth:`~ctkit.RobotModel.inertial_parameters` layout.
        q: configuration ``(nq,)`` [rad].
        v: measured velocity q̇ ``(nv,)`` [rad/s] (the one C is evaluated at).
        v_ref: reference velocity q̇_r ``(nv,)`` [rad/s] (the one C multiplies).
        a_ref: reference acceleration q̈_r ``(nv,)`` [rad/s²].

    Returns:
        The regressor: column 10·(j − 1) + k belongs to parameter k of joint j's body.

    Raises:
        ShapeError: an argument has the wrong shape.
    """
    v, v_ref, a = (
        _tangent(value, model.nv, name)
        for value, name in ((v, "v"), (v_ref, "v_ref"), (a_ref, "a_ref"))
    )
    forward = model.torque_regressor(q, (v + v_ref) / _SQRT5, 0.8 * a)
    backward = model.torque_regressor(q, v - v_ref, np.zeros_like(a))
    regressor: FloatArray = 1.25 * forward - 0.25 * backward
    return regressor


def mass_matrix_of(model: RobotModel, q: ArrayLike, pi: ArrayLike) -> FloatArray:
    """M(q; π) ``(nv, nv)`` [kg·m²]: the inertia matrix of ``model`` with parameters π.

    Inverse dynamics is linear in π and in q̈, so column j is (Y_τ(q, 0, e_j) − Y_τ(q, 0, 0)) π;
    nv + 1 regressor calls, from estimated parameters that no Pinocchio model holds.

    Args:
        model: the robot model; π is in its :meth:`~ctkit.RobotModel.inertial_parameters` layout.
        q: configuration ``(nq,)`` [rad].
        pi: inertial parameters ``(10·(njoints − 1),)``.

    Raises:
        ShapeError: an argument has the wrong shape.
    """
    parameters = as_vector(pi, 10 * (model.model.njoints - 1), "pi", broadcast=False)
    zero = np.zeros(model.nv)
    gravity = model.torque_regressor(q, zero, zero) @ parameters
    columns = [
        model.torque_regressor(q, zero, unit) @ parameters - gravity for unit in np.eye(model.nv)
    ]
    inertia = np.column_stack(columns)
    symmetric: FloatArray = 0.5 * (inertia + inertia.T)
    return symmetric


def _tangent(value: ArrayLike, nv: int, name: str) -> FloatArray:
    """``value`` as a float64 ``(nv,)`` vector: as it is when it already is one."""
    if isinstance(value, np.ndarray) and value.shape == (nv,) and value.dtype == np.float64:
        return value
    return as_vector(value, nv, name, broadcast=False)


def check_christoffel_coriolis(model: RobotModel, seed: int = 0, rtol: float = 1e-9) -> None:
    """Check that the model's C(q, u)w is symmetric in (u, w), as the regressor assumes.

    True for chains of one-degree-of-freedom joints (revolute, prismatic, continuous), whose C is
    then the Christoffel matrix; false for multi-DOF joints with velocities in a moving frame
    (spherical, planar, free-flyer), where C(q, u)w carries a gyroscopic term ω_u × (I ω_w) that
    is not symmetric. Checked at one random state so that such a joint gives an error instead of
    a silently wrong regressor.

    Args:
        model: the robot model.
        seed: the seed of the random state.
        rtol: the tolerance relative to ‖C(q, u)w‖.

    Raises:
        InvalidParameterError: C(q, u)w ≠ C(q, w)u for this model.
    """
    rng = np.random.default_rng(seed)
    q = model.random_configuration(rng)
    u, w = rng.standard_normal((2, model.nv))
    uw = model.coriolis_matrix(q, u) @ w
    wu = model.coriolis_matrix(q, w) @ u
    scale = max(float(np.abs(uw).max()), 1.0)
    if float(np.abs(uw - wu).max()) > rtol * scale:
        raise InvalidParameterError(
            "model",
            model.name,
            "its Coriolis matrix C(q, u)w is not symmetric in (u, w) (a spherical, planar or "
            "free-flyer joint?), so the Slotine–Li regressor cannot be built from Pinocchio's "
            "torque regressor; model the arm with revolute, prismatic or continuous joints",
        )
