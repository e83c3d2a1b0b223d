"""ctkit: model-based robot-arm control on top of Pinocchio.

Load an arm, pick a controller, simulate it honestly (a sampled controller, a continuous plant),
and look at the result::

    import numpy as np
    import ctkit
    from ctkit.controllers import ComputedTorque
    from ctkit.gains import pd_gains
    from ctkit.trajectory import Sinusoid

    arm = ctkit.load_robot("planar2dof")
    gains = pd_gains(omega_n=10.0, zeta=1.0, dof=arm.nv)
    result = ctkit.simulate(arm, ComputedTorque(arm, gains.kp, gains.kd),
                            Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2]), 10.0, q0=np.zeros(2))
    print(result.metrics().table())
"""

import sys as _sys
import types as _types
from importlib import metadata as _metadata

from ctkit.exceptions import (
    BatchSimulationError,
    CtkitError,
    CtkitWarning,
    FrameNotFoundError,
    GripperLockWarning,
    InertiaError,
    InvalidParameterError,
    JointLimitWarning,
    JointNotFoundError,
    NonFiniteError,
    RobotLoadError,
    RobotLoadWarning,
    RobotNotFoundError,
    ShapeError,
    SimulationDivergedError,
    SimulationError,
    UnstableGainsError,
)
from ctkit.formats.inspection import RobotDescription
from ctkit.identification.estimate import ModelEstimate
from ctkit.identification.parameters import ParameterSet
from ctkit.model import JointLimits, RobotModel
from ctkit.result import Metrics, SimulationResult
from ctkit.robots import list_robots, load_robot
from ctkit.sim.lockstep import simulate_batch
from ctkit.sim.serial import simulate


class _Package(_types.ModuleType):
    """The package's module type: ``ctkit.simulate`` stays the function.

    Importing the deprecated submodule ``ctkit.simulate`` makes the import system bind it as the
    package's attribute of that name; this type ignores that one binding.
    """

    def __setattr__(self, name: str, value: object) -> None:
        if name == "simulate" and isinstance(value, _types.ModuleType):
            return
        super().__setattr__(name, value)


_sys.modules[__name__].__class__ = _Package

try:
    __version__ = _metadata.version("ctkit")
    """The installed distribution's version (PEP 440), as ``ctkit --version`` prints it."""
except _metadata.PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "BatchSimulationError",
    "CtkitError",
    "CtkitWarning",
    "FrameNotFoundError",
    "GripperLockWarning",
    "InertiaError",
    "InvalidParameterError",
    "JointLimitWarning",
    "JointLimits",
    "JointNotFoundError",
    "Metrics",
    "ModelEstimate",
    "NonFiniteError",
    "ParameterSet",
    "RobotDescription",
    "RobotLoadError",
    "RobotLoadWarning",
    "RobotModel",
    "RobotNotFoundError",
    "ShapeError",
    "SimulationDivergedError",
    "SimulationError",
    "SimulationResult",
    "UnstableGainsError",
    "list_robots",
    "load_robot",
    "simulate",
    "simulate_batch",
]
