"""ctkit's compiled closed loop; ctkit uses it through :mod:`ctkit.sim.compiled`.

The extension is built against the Pinocchio of the environment it was installed into; it is
only correct beside that very version, so :data:`PINOCCHIO_VERSION` says which one it was.
"""

from ctkit_kernel._core import PINOCCHIO_VERSION

__all__ = ["PINOCCHIO_VERSION"]
