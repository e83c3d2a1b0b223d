"""Physical consistency of link inertias, checked when a robot is loaded.

A rigid body's inertial parameters (mass m, centre of mass c, rotational inertia Ī about the
centre of mass) are physically realisable exactly when its pseudo-inertia

    J = [[Σ + m c cᵀ, m c], [m cᵀ, m]],   Σ = ½ tr(Ī) 𝟙 − Ī,

is positive semidefinite (Wensing, Kim, Slotine, "Linear matrix inequalities for physically
consistent inertial parameter identification", IEEE RA-L 2017). About the centre of mass this
splits into ``m ≥ 0`` and ``Σ ⪰ 0``; the eigenvalues of Σ are ``½ (λⱼ + λₖ − λᵢ)`` for the
principal moments λ of Ī, so ``Σ ⪰ 0`` is the triangle inequality ``λⱼ + λₖ ≥ λᵢ``, which in
turn implies ``Ī ⪰ 0``. ctkit also asks for a finite mass, and a positive one wherever the link
has any rotational inertia (a link with neither mass nor inertia is a massless frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ctkit._validation import FloatArray

__all__ = ["InertiaProblem", "LinkInertia", "inertia_problems", "pseudo_inertia"]

RELATIVE_TOLERANCE = 1e-6
"""Slack of the eigenvalue tests, relative to the trace of Ī (rounding in files) [-]."""

ABSOLUTE_TOLERANCE = 1e-12
"""Slack of the eigenvalue tests added to the relative one (round-off of zero tensors) [kg·m²]."""


@dataclass(frozen=True)
class LinkInertia:
    """The inertial parameters of one link as its file states them.

    Attributes:
        link: the link's (MJCF: the body's) name.
        mass: its mass [kg].
        com: its centre of mass in the link frame, shape ``(3,)`` [m].
        inertia: its rotational inertia about the centre of mass, shape ``(3, 3)`` [kg·m²].
    """

    link: str
    mass: float
    com: FloatArray
    inertia: FloatArray


@dataclass(frozen=True)
class InertiaProblem:
    """One physical-consistency violation.

    Attributes:
        link: the link's name.
        value: the offending value, as text (with units).
        reason: what is wrong.
        fix: how to repair the file.
        massless: the problem is rotational inertia on a link without mass (which
            :func:`ctkit.load_robot` refuses only where that link can move something).
    """

    link: str
    value: str
    reason: str
    fix: str
    massless: bool = False

    def message(self) -> str:
        """The problem in one sentence: link, value, reason and fix."""
        return f"link {self.link!r}: {self.reason} ({self.value}); {self.fix}"


def pseudo_inertia(link: LinkInertia) -> FloatArray:
    """The 4×4 pseudo-inertia J of a link about its frame's origin [kg·m², kg·m, kg].

    J = [[Σ + m c cᵀ, m c], [m cᵀ, m]] with Σ = ½ tr(Ī) 𝟙 − Ī (Wensing, Kim, Slotine 2017).
    """
    sigma = 0.5 * np.trace(link.inertia) * np.eye(3) - link.inertia
    h = link.mass * link.com
    J = np.zeros((4, 4))
    J[:3, :3] = sigma + link.mass * np.outer(link.com, link.com)
    J[:3, 3] = h
    J[3, :3] = h
    J[3, 3] = link.mass
    return J


def inertia_problems(link: LinkInertia) -> list[InertiaProblem]:
    """Every way ``link``'s inertial parameters are not those of a physical body (empty if fine).

    Checks, in order: a finite mass, a non-negative mass, finite inertia entries, a symmetric
    tensor, non-negative principal moments (Ī ⪰ 0), the triangle inequality (λⱼ + λₖ ≥ λᵢ, i.e.
    a positive semidefinite pseudo-inertia), and a positive mass wherever Ī ≠ 0.
    """
    name, mass, inertia = link.link, link.mass, link.inertia
    if not math.isfinite(mass):
        return [InertiaProblem(name, f"mass = {mass!r}", "the mass is not finite", "give it in kg")]
    problems: list[InertiaProblem] = []
    if mass < 0:
        problems.append(
            InertiaProblem(
                name,
                f"mass = {mass:g} kg",
                "the mass is negative",
                "a mass is positive: fix its sign (in kg)",
            )
        )
    if not np.all(np.isfinite(inertia)) or not np.all(np.isfinite(link.com)):
        problems.append(
            InertiaProblem(
                name,
                f"inertia = {inertia.tolist()}, com = {link.com.tolist()}",
                "the inertia or the centre of mass is not finite",
                "give finite numbers (kg·m², m)",
            )
        )
        return problems
    # scaled by the largest entry, so that huge tensors (1e308 kg·m²) do not overflow
    scale = float(np.max(np.abs(inertia)))
    unit = inertia / scale if scale > 0 else inertia
    slack = RELATIVE_TOLERANCE * scale * float(np.trace(np.abs(unit))) + ABSOLUTE_TOLERANCE
    if not np.allclose(unit, unit.T, rtol=0.0, atol=slack / scale if scale > 0 else slack):
        problems.append(
            InertiaProblem(
                name,
                f"inertia = {inertia.tolist()} kg·m²",
                "the rotational inertia is not symmetric",
                "use one value per off-diagonal pair",
            )
        )
        return problems
    moments = np.linalg.eigvalsh(0.5 * (unit + unit.T)) * (scale if scale > 0 else 1.0)
    shown = ", ".join(f"{m:.6g}" for m in moments)
    if moments[0] < -slack:
        problems.append(
            InertiaProblem(
                name,
                f"principal moments {shown} kg·m²",
                "the rotational inertia about the centre of mass is not positive semidefinite",
                "moments of inertia are >= 0: check the signs of ixx, iyy, izz and the size of "
                "the products ixy, ixz, iyz",
            )
        )
    else:
        smallest, middle, largest = moments
        if smallest + middle < largest - slack:
            problems.append(
                InertiaProblem(
                    name,
                    f"principal moments {shown} kg·m²: {smallest:.6g} + {middle:.6g} < "
                    f"{largest:.6g}",
                    "the principal moments violate the triangle inequality I1 + I2 >= I3 "
                    "(the pseudo-inertia is not positive semidefinite: no body has these)",
                    "give the inertia about the centre of mass (not the link origin) and check "
                    "its units (kg·m²), for example recompute it from the link's geometry",
                )
            )
    if mass == 0 and moments[-1] > slack:
        problems.append(
            InertiaProblem(
                name,
                f"mass = 0 kg with principal moments {shown} kg·m²",
                "a link without mass has rotational inertia",
                "give its mass in kg, or remove the <inertial> of a massless link",
                massless=True,
            )
        )
    return problems
