"""Identification: regressor, inertial parameter sets, adaptation laws, model estimates.

Modules: :mod:`~ctkit.identification.regressor` (the Slotine–Li regressor),
:mod:`~ctkit.identification.parameters` (:class:`ParameterSet`),
:mod:`~ctkit.identification.adaptation` (:func:`excitation`),
:mod:`~ctkit.identification.estimate` (:class:`ModelEstimate`).
"""

from ctkit.identification.adaptation import Excitation, excitation
from ctkit.identification.estimate import (
    DynamicsModel,
    ModelEstimate,
    as_estimate,
    average_inertia,
    workspace_samples,
)
from ctkit.identification.parameters import Convergence, ParameterSet, convergence
from ctkit.identification.regressor import (
    check_christoffel_coriolis,
    mass_matrix_of,
    slotine_li_regressor,
)

__all__ = [
    "Convergence",
    "DynamicsModel",
    "Excitation",
    "ModelEstimate",
    "ParameterSet",
    "as_estimate",
    "average_inertia",
    "check_christoffel_coriolis",
    "convergence",
    "excitation",
    "mass_matrix_of",
    "slotine_li_regressor",
    "workspace_samples",
]
