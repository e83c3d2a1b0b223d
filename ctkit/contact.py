"""Deprecated module path: use :mod:`ctkit.taskspace.contact` (removed in ctkit 0.4.0).

Importing ``ctkit.contact`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.taskspace.contact`.
"""

from ctkit._deprecated import warn_moved
from ctkit.taskspace.contact import AttachedContact, ContactPlane, ContactReading

__all__ = ["AttachedContact", "ContactPlane", "ContactReading"]

warn_moved(__name__)
