"""Deprecated module path: use :mod:`ctkit.identification.regressor` instead.

This re-export of ``ctkit.regressor`` stays for one release (see docs/architecture.md).
"""

from ctkit.identification.regressor import (
    check_christoffel_coriolis,
    mass_matrix_of,
    slotine_li_regressor,
)

__all__ = ["check_christoffel_coriolis", "mass_matrix_of", "slotine_li_regressor"]
