"""Sweeps: the scenarios of a study, as the product of parameter axes or as a random sample.

A scenario is a mapping from parameter names to values; the names are those of
:data:`PARAMETERS` (a value left out takes its default there):

========================  ====================================================  ===========
name                      meaning                                               default
========================  ====================================================  ===========
``controller``            the controller's name in the study's ``controllers``  ``"exact CT"``
``omega_n``               the outer loop's natural frequency ωn [rad/s]         10
``zeta``                  its damping ratio ζ [-]                               1
``payload``               a point mass at the end effector [kg]                 0
``inertia_scale``         factor on every body's mass and inertia [-]           1
``perturbation``          relative std of random inertial errors [-]            0
``seed``                  the seed of that perturbation                         0
``dt``                    the control period [s]                                0.001
``disturbance``           a constant load τ_D on every joint [N·m]              0
========================  ====================================================  ===========

The plant (the truth) carries the payload, scale and perturbation; the nominal model (what a
controller such as nominal CT knows) is the robot as loaded.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ctkit.exceptions import InvalidParameterError

__all__ = ["PARAMETERS", "complete", "grid", "random_sample"]

ParameterValue = float | int | str
Scenario = dict[str, ParameterValue]

PARAMETERS: Mapping[str, ParameterValue] = {
    "controller": "exact CT",
    "omega_n": 10.0,
    "zeta": 1.0,
    "payload": 0.0,
    "inertia_scale": 1.0,
    "perturbation": 0.0,
    "seed": 0,
    "dt": 1e-3,
    "disturbance": 0.0,
}


def complete(scenario: Mapping[str, Any]) -> Scenario:
    """A scenario with every parameter: the given values over the defaults of :data:`PARAMETERS`.

    Raises:
        InvalidParameterError: an unknown parameter name, or a value of the wrong type.
    """
    unknown = sorted(set(scenario) - set(PARAMETERS))
    if unknown:
        raise InvalidParameterError(
            "scenario", unknown, f"unknown parameter(s); valid names are {sorted(PARAMETERS)}"
        )
    full: Scenario = dict(PARAMETERS)
    for name, value in scenario.items():
        default = PARAMETERS[name]
        if isinstance(default, str):
            if not isinstance(value, str):
                raise InvalidParameterError(name, value, "expected a name (str)")
            full[name] = value
        elif name == "seed":
            full[name] = int(value)
        else:
            try:
                full[name] = float(value)
            except (TypeError, ValueError):
                raise InvalidParameterError(name, value, "expected a number") from None
    return full


def grid(**axes: Iterable[ParameterValue] | ParameterValue) -> list[Scenario]:
    """The product of parameter axes: one scenario per combination, the last axis fastest.

    Args:
        axes: parameter name -> the values it takes (a single value is an axis of one).

    Example:
        ``grid(payload=[0, 1, 2, 3], controller=["exact CT", "nominal CT"])`` gives 8 scenarios.

    Raises:
        InvalidParameterError: an unknown parameter, a bad value, or an empty axis.
    """
    names = list(axes)
    values = [_axis(name, axes[name]) for name in names]
    return [complete(dict(zip(names, combo, strict=True))) for combo in itertools.product(*values)]


def random_sample(
    count: int,
    *,
    seed: int = 0,
    **ranges: tuple[float, float] | Sequence[ParameterValue] | ParameterValue,
) -> list[Scenario]:
    """A Monte Carlo sample of ``count`` scenarios.

    Args:
        count: the number of scenarios.
        seed: the seed of the draws (the sample is repeatable).
        ranges: parameter name -> a ``(low, high)`` tuple (uniform draw), a list (uniform choice
            among its values) or a single value (fixed). A ``perturbation`` with no ``seed`` range
            gets a different seed per scenario.

    Raises:
        InvalidParameterError: ``count`` < 1, an unknown parameter or a bad range.
    """
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InvalidParameterError("count", count, "must be a positive integer")
    rng = np.random.default_rng(seed)
    columns: dict[str, list[Any]] = {}
    for name, spec in ranges.items():
        if isinstance(spec, tuple):
            low, high = _bounds(name, spec)
            columns[name] = rng.uniform(low, high, count).tolist()
        else:
            choices = _axis(name, spec)
            columns[name] = [choices[i] for i in rng.integers(0, len(choices), count)]
    if "perturbation" in columns and "seed" not in columns:
        columns["seed"] = rng.integers(0, 2**31 - 1, count).tolist()
    return [complete({name: column[i] for name, column in columns.items()}) for i in range(count)]


def _axis(name: str, values: Iterable[ParameterValue] | ParameterValue) -> list[ParameterValue]:
    if isinstance(values, (str, int, float)):
        return [values]
    axis = list(values)
    if not axis:
        raise InvalidParameterError(name, values, "an axis needs at least one value")
    return axis


def _bounds(name: str, spec: tuple[Any, ...]) -> tuple[float, float]:
    try:
        low, high = (float(x) for x in spec)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, spec, "a range is (low, high), two numbers") from None
    if not low <= high:
        raise InvalidParameterError(name, spec, "a range (low, high) needs low <= high")
    return low, high
