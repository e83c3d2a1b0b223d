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

Two more parameters, of the loop as it runs on the bench (:mod:`ctkit.sensing`), are
:data:`BENCH_PARAMETERS`: a scenario has them only when the study sweeps them (a study whose
scenarios state one gets it in every scenario, at its default where not stated), so that a study
without them keeps its columns and its fingerprint:

========================  ====================================================  ===========
name                      meaning                                               default
========================  ====================================================  ===========
``delay``                 the command's delay d [control periods]               0
``bits``                  joint encoders of this many bits, r = 2π / 2^bits;    0
                          0: the study's ``sensors`` as given
========================  ====================================================  ===========
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ctkit.exceptions import InvalidParameterError

__all__ = ["BENCH_PARAMETERS", "PARAMETERS", "complete", "grid", "random_sample"]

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
"""The study parameters and their defaults: a scenario states only the ones it changes."""

BENCH_PARAMETERS: Mapping[str, ParameterValue] = {"delay": 0, "bits": 0}
"""The bench's parameters and their defaults: in a scenario only when its study sweeps them."""

_INTEGERS = ("seed", "delay", "bits")  # parameters whose values are whole numbers
_MOST_BITS = 64  # an encoder's bits per revolution: 1-64, as ctkit.sensing.Sensors takes them


# The valid range of each numeric parameter: (lowest, whether the lowest is allowed, unit).
_RANGES: Mapping[str, tuple[float, bool, str]] = {
    "omega_n": (0.0, False, "rad/s"),
    "zeta": (0.0, False, "-"),
    "payload": (0.0, True, "kg"),
    "inertia_scale": (0.0, False, "-"),
    "perturbation": (0.0, True, "-"),
    "seed": (0.0, True, "-"),
    "dt": (0.0, False, "s"),
    "disturbance": (-math.inf, False, "N·m"),
    "delay": (0.0, True, "control periods"),
    "bits": (0.0, True, "bits"),
}


def complete(scenario: Mapping[str, Any]) -> Scenario:
    """A scenario with every parameter: the given values over the defaults of :data:`PARAMETERS`.

    Numbers may be Python or numpy scalars; ``seed``, ``delay`` and ``bits`` must be integers
    (or integer-valued floats), the others finite and within their range: ``payload``,
    ``perturbation``, ``seed`` and ``delay`` >= 0, ``bits`` 0–64, ``omega_n``, ``zeta``,
    ``inertia_scale`` and ``dt`` > 0. The :data:`BENCH_PARAMETERS` the scenario states follow
    the others, in that mapping's order.

    Raises:
        InvalidParameterError: not a mapping, an unknown parameter name, a value of the wrong type
            or out of its range.
    """
    if not isinstance(scenario, Mapping):
        raise InvalidParameterError(
            "scenario",
            scenario,
            "expected a mapping of parameter names to values (as grid or random_sample give)",
        )
    unknown = sorted(set(scenario) - set(PARAMETERS) - set(BENCH_PARAMETERS))
    if unknown:
        raise InvalidParameterError(
            "scenario",
            unknown,
            f"unknown parameter(s); valid names are {sorted({**PARAMETERS, **BENCH_PARAMETERS})}",
        )
    full: Scenario = dict(PARAMETERS)
    full.update({name: BENCH_PARAMETERS[name] for name in BENCH_PARAMETERS if name in scenario})
    for name, value in scenario.items():
        full[name] = _value(name, value)
    return full


def _value(name: str, value: Any) -> ParameterValue:
    """One parameter's value, checked and converted (str, int for the integers, float otherwise)."""
    if isinstance({**PARAMETERS, **BENCH_PARAMETERS}[name], str):
        if not isinstance(value, str):
            raise InvalidParameterError(name, value, "expected a name (str)")
        return value
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise InvalidParameterError(name, value, "expected a number")
    number = float(value)
    lowest, allowed, unit = _RANGES[name]
    if not math.isfinite(number):
        raise InvalidParameterError(name, value, "must be finite (no NaN or inf)")
    if number < lowest or (number == lowest and not allowed):
        raise InvalidParameterError(name, value, f"must be {'>=' if allowed else '>'} 0 [{unit}]")
    if name in _INTEGERS:
        if not number.is_integer():
            what = {"seed": "a seed", "delay": "a delay in control periods", "bits": "bits"}
            raise InvalidParameterError(name, value, f"{what[name]} is an integer")
        if name == "bits" and number > _MOST_BITS:
            raise InvalidParameterError(
                name, value, f"an encoder has 1–{_MOST_BITS} bits per revolution (0: none)"
            )
        return int(value) if isinstance(value, (int, np.integer)) else int(number)
    return number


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
        seed: the seed of the random generator (one integer: the sample is repeatable). It is not
            the scenarios' ``seed`` parameter: when ``perturbation`` is given, each scenario's
            perturbation seed is drawn from the generator, so every scenario gets its own
            inertial errors. For chosen perturbation seeds use :func:`grid` (``grid(seed=[...])``).
        ranges: parameter name -> a ``(low, high)`` tuple of finite numbers (uniform draw), a list
            (uniform choice among its values) or a single value (fixed).

    Raises:
        InvalidParameterError: ``count`` < 1, ``seed`` not one integer, an unknown parameter or a
            bad range.
    """
    if isinstance(count, (bool, np.bool_)) or not isinstance(count, (int, np.integer)) or count < 1:
        raise InvalidParameterError("count", count, "must be a positive integer")
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise InvalidParameterError(
            "seed",
            seed,
            "random_sample's seed is its generator's seed, one integer; the scenarios' "
            "perturbation seeds are drawn from it (for chosen ones use grid(seed=[...]))",
        )
    rng = np.random.default_rng(int(seed))
    columns: dict[str, list[Any]] = {}
    for name, spec in ranges.items():
        if isinstance(spec, tuple):
            columns[name] = _uniform(rng, name, spec, int(count))
        else:
            choices = _axis(name, spec)
            columns[name] = [choices[i] for i in rng.integers(0, len(choices), int(count))]
    if "perturbation" in columns:
        columns["seed"] = rng.integers(0, 2**31 - 1, int(count)).tolist()
    return [
        complete({name: column[i] for name, column in columns.items()}) for i in range(int(count))
    ]


def _axis(name: str, values: Iterable[ParameterValue] | ParameterValue) -> list[ParameterValue]:
    """The values of one axis: an iterable's items, or a single value (str or number) alone."""
    if isinstance(values, (str, int, float, np.generic)) or values is None:
        return [values]  # a bad value (None) is refused by complete
    try:
        axis = list(values)
    except TypeError:
        raise InvalidParameterError(
            name, values, "expected a value or a list of values (numbers, or names for controller)"
        ) from None
    if not axis:
        raise InvalidParameterError(name, values, "an axis needs at least one value")
    return axis


def _uniform(rng: np.random.Generator, name: str, spec: tuple[Any, ...], count: int) -> list[float]:
    """``count`` uniform draws in the range ``spec`` = (low, high)."""
    low, high = _bounds(name, spec)
    try:
        return rng.uniform(low, high, count).tolist()  # type: ignore[no-any-return]
    except OverflowError:
        raise InvalidParameterError(name, spec, "the range's width high - low overflows") from None


def _bounds(name: str, spec: tuple[Any, ...]) -> tuple[float, float]:
    try:
        low, high = (float(x) for x in spec)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, spec, "a range is (low, high), two numbers") from None
    if not (math.isfinite(low) and math.isfinite(high)):
        raise InvalidParameterError(name, spec, "a range (low, high) needs finite bounds")
    if not low <= high:
        raise InvalidParameterError(name, spec, "a range (low, high) needs low <= high")
    return low, high
