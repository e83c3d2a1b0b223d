"""Identification: regressor, parameter sets, adaptation, estimates, identification from logs.

Modules: :mod:`~ctkit.identification.regressor` (the Slotine–Li regressor),
:mod:`~ctkit.identification.parameters` (:class:`ParameterSet`),
:mod:`~ctkit.identification.adaptation` (:func:`excitation`),
:mod:`~ctkit.identification.estimate` (:class:`ModelEstimate`); from logged runs:
:mod:`~ctkit.identification.base_parameters`, :mod:`~ctkit.identification.recording`,
:mod:`~ctkit.identification.fit` (:func:`identify`), :mod:`~ctkit.identification.consistent`,
:mod:`~ctkit.identification.excitation_design` (:func:`optimise_excitation`).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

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

if TYPE_CHECKING:
    from ctkit.identification.excitation_design import optimise_excitation
    from ctkit.identification.fit import Identification, Validation, identify
    from ctkit.identification.recording import Recording, read_recording

# identification from logged runs: imported on first use, so that ``import ctkit`` does not load
# scipy's signal, optimize and linalg packages
_LAZY = {
    "Identification": "ctkit.identification.fit",
    "Recording": "ctkit.identification.recording",
    "Validation": "ctkit.identification.fit",
    "identify": "ctkit.identification.fit",
    "optimise_excitation": "ctkit.identification.excitation_design",
    "read_recording": "ctkit.identification.recording",
}


def __getattr__(name: str) -> Any:
    """The identification names, imported from their modules on first use."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ctkit.identification' has no attribute {name!r}")


__all__ = [
    "Convergence",
    "DynamicsModel",
    "Excitation",
    "Identification",
    "ModelEstimate",
    "ParameterSet",
    "Recording",
    "Validation",
    "as_estimate",
    "average_inertia",
    "check_christoffel_coriolis",
    "convergence",
    "excitation",
    "identify",
    "mass_matrix_of",
    "optimise_excitation",
    "read_recording",
    "slotine_li_regressor",
    "workspace_samples",
]
