"""Deprecated module path: use :mod:`ctkit.taskspace.contact` instead.

This re-export of ``ctkit.contact`` stays for one release (see docs/architecture.md).
"""

from ctkit.taskspace.contact import AttachedContact, ContactPlane, ContactReading

__all__ = ["AttachedContact", "ContactPlane", "ContactReading"]
