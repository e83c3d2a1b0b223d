"""Plants integrated by another physics engine, inside ctkit's own loops.

ctkit's loops (:func:`ctkit.simulate`, :func:`ctkit.simulate_batch`) sample the controller,
hold its command over the period, log, and call a stepper ``step(t, q, v, x, u) -> (q, v, x)``
between samples (:func:`ctkit.sim.steppers.make_stepper`). An :class:`EnginePlant` is a plant
whose stepper is another engine's (MuJoCo's: :class:`ctkit.mujoco.MujocoPlant`): everything
around the step — sampling, the controller contract, saturation, the logs, the errors, partial
results, Ctrl-C — is the same code as on ctkit's plant.

The engine enters a run as one :class:`EngineTerm`, the run's only plant term
(:attr:`ctkit.sim.spec.RunSpec.terms`): it adds no force of ctkit's (the engine has its own
physics), gives the loops its stepper (:meth:`EngineTerm.stepper`), logs its signals through
:meth:`~ctkit.sim.terms.Term.signals`, stacks a batch's scenarios (one engine state per
scenario) and tells the compiled kernel it cannot run it. :attr:`RunSpec.plant
<ctkit.sim.spec.RunSpec.plant>` stays the :class:`~ctkit.RobotModel` of the engine's robot: the
reference mapping, the sizes, the joint names and the results are the controller's model's.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

from ctkit._validation import FloatArray
from ctkit.model import RobotModel
from ctkit.sim.terms import Term

if TYPE_CHECKING:
    from ctkit.controllers.base import ForceSensor
    from ctkit.sim.spec import DisturbanceFunction, RunOptions
    from ctkit.sim.steppers import Stepper

__all__ = ["EnginePlant", "EngineTerm"]


class EngineTerm(Term):
    """A run's plant integrated by another engine: the loops take its stepper.

    The term adds no force of ctkit's: the engine's physics is its own.

    Attributes:
        integrator: the engine's integrator, as results name it (``"mujoco:RK4"``).
        force_sensor: the contact force sensor the controller is given
            (:attr:`ctkit.controllers.base.RunContext.force_sensor`), or ``None``.
    """

    acts = False
    integrator: str = "engine"
    force_sensor: ForceSensor | None = None

    @abstractmethod
    def stepper(self, dt: float, n_sub: int) -> Stepper:
        """The stepper ``step(t, q, v, x, u) -> (q, v, x)`` over one control period.

        ``dt`` [s] is the period, ``n_sub`` the engine steps in it; ``u`` [N·m] is the held
        input, ``(nv,)`` or ``(B, nv)`` for a batch.
        """


class EnginePlant(ABC):
    """A plant integrated by another engine, accepted where a :class:`~ctkit.RobotModel` is.

    :func:`ctkit.simulate` and :func:`ctkit.simulate_batch` take it as their plant.

    Attributes:
        robot: the controller-side model of the engine's robot (its joints, in its order).
    """

    robot: RobotModel

    @property
    def name(self) -> str:
        """The robot's name."""
        return self.robot.name

    @property
    def nq(self) -> int:
        """The robot's configuration size."""
        return self.robot.nq

    @property
    def nv(self) -> int:
        """The robot's velocity size."""
        return self.robot.nv

    @abstractmethod
    def bind(
        self,
        options: RunOptions,
        dt: float,
        steps: int,
        load: DisturbanceFunction | None,
        q0: FloatArray,
        v0: FloatArray,
    ) -> tuple[EngineTerm, int]:
        """One run's engine term and its engine steps per control period ``dt`` [s].

        ``steps`` is the run's samples, ``load`` its state-dependent disturbance (or ``None``),
        ``q0`` and ``v0`` its initial state (the engine's state starts there).

        Raises:
            InvalidParameterError: an option of ctkit's plant that does not apply to the
                engine (the message names it and the engine's way), or a period that is not a
                whole number of engine steps.
        """
