"""Identification: regressor, inertial parameter sets, adaptation laws, model estimates.

Modules: regressor, parameters, adaptation, estimate; and the identification of a robot from
logged runs: base_parameters, recording, identify, consistent, excitation_design.
"""

# identification from logged runs (issue 28): imported on first use, so that ``import ctkit``
# does not load scipy's signal, optimize and linalg packages
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ctkit.identification.excitation_design import optimise_excitation
    from ctkit.identification.fit import Identification, Validation, identify
    from ctkit.identification.recording import Recording, read_recording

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
    # identification from logged runs (issue 28)
    "Identification",
    "Recording",
    "Validation",
    "identify",
    "optimise_excitation",
    "read_recording",
]
