"""Deprecated module path: use :mod:`ctkit.identification.regressor` (removed in ctkit 0.4.0).

Importing ``ctkit.regressor`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.identification.regressor`.
"""

from ctkit._deprecated import warn_moved
from ctkit.identification.regressor import (
    check_christoffel_coriolis,
    mass_matrix_of,
    slotine_li_regressor,
)

__all__ = ["check_christoffel_coriolis", "mass_matrix_of", "slotine_li_regressor"]

warn_moved(__name__)
