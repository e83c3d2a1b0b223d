"""Properties: a mutated URDF loads faithfully, or raises a named error.

Random mutations of a valid URDF (the 3-DOF arm of tests/robot_files.py): attributes removed,
numbers replaced by garbage (``"abc"``, ``"1,5"``, empty, ``nan``, ``inf``, ``1e400``), negated,
and joint limits swapped. Whatever the mutation, ``load_robot`` either returns a model whose total
mass equals the mass the mutated file states, with finite limits in order and a finite, positive
definite M at home, or raises ``RobotLoadError`` — never another exception, never a silently
changed model.
"""

from __future__ import annotations

import math
import os
import tempfile
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from _mutations import OPERATIONS as MUTATION_OPERATIONS
from _mutations import Mutation, classify, mutate_urdf, mutation_base
from hypothesis import given, settings
from hypothesis import strategies as st
from robot_files import arm_urdf

import ctkit

BASE = ET.fromstring(arm_urdf())
TARGETS = [
    (index, attribute)
    for index, element in enumerate(BASE.iter())
    for attribute in sorted(element.attrib)
]
GARBAGE = ("abc", "1,5", "", "nan", "inf", "-inf", "1e400", "0x10", "--1", "1 2")
OPERATIONS = ("remove", "garbage", "negate", "swap limits")


def stated_mass(root: ET.Element) -> float | None:
    """The total mass the file states, or None when a mass is missing or not a finite number."""
    total = 0.0
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = inertial.find("mass")
        try:
            value = float(mass.get("value", "")) if mass is not None else math.nan
        except ValueError:
            return None
        if not math.isfinite(value):
            return None
        total += value
    return total


def mutate(mutations: list[tuple[int, str, str]]) -> ET.Element:
    root = ET.fromstring(arm_urdf())
    elements = list(root.iter())
    for target, operation, garbage in mutations:
        index, attribute = TARGETS[target]
        element = elements[index]
        if operation == "remove":
            element.attrib.pop(attribute, None)
        elif operation == "garbage":
            element.set(attribute, garbage)
        elif operation == "negate":
            value = element.get(attribute, "")
            element.set(attribute, " ".join(f"-{part}" for part in value.split()) or "-1")
        elif element.tag == "limit" and "lower" in element.attrib and "upper" in element.attrib:
            lower, upper = element.get("lower", ""), element.get("upper", "")
            element.set("lower", upper)
            element.set("upper", lower)
    return root


@settings(max_examples=120, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.integers(0, len(TARGETS) - 1),
            st.sampled_from(OPERATIONS),
            st.sampled_from(GARBAGE),
        ),
        min_size=1,
        max_size=3,
    )
)
def test_a_mutated_urdf_loads_faithfully_or_raises_robot_load_error(
    mutations: list[tuple[int, str, str]],
) -> None:
    root = mutate(mutations)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "mutated.urdf"
        path.write_text(ET.tostring(root, encoding="unicode"))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ctkit.RobotLoadWarning)
                robot = ctkit.load_robot(path)
        except ctkit.RobotLoadError:
            return
    expected = stated_mass(root)
    assert expected is not None, "a mass that is not a number was loaded"
    assert math.isclose(robot.total_mass, expected, rel_tol=1e-12, abs_tol=1e-12)
    lower, upper = robot.limits.lower, robot.limits.upper
    assert np.all(lower <= upper)
    M = robot.mass_matrix(robot.home())
    assert np.all(np.isfinite(M))
    assert np.linalg.eigvalsh(M).min() > 0


BASE_TEXT = mutation_base()


@settings(max_examples=int(os.environ.get("CTKIT_URDF_MUTATIONS", "80")), deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from(MUTATION_OPERATIONS),
            st.integers(0, 999),
            st.integers(0, 999),
            st.integers(0, 999),
        ),
        min_size=1,
        max_size=3,
    )
)
def test_a_respelled_retyped_or_huge_urdf_loads_as_it_means_or_raises_a_named_error(
    mutations: list[Mutation],
) -> None:
    """Respelled numbers in every numeric attribute (spaces, underscores, Arabic and full-width
    digits, a Unicode minus, tabs, newlines, character references, ...), huge and tiny
    magnitudes, joint types × massless child links: ``load_robot`` either raises a
    ``CtkitError`` or returns the model the file means (every number as Python reads it,
    compared by inertias, joint placements, limits, damping, friction and forward kinematics);
    never a raw exception, never a silently different model (``tests/_mutations.py``; the
    outcome counts of a large run: ``benchmarks/bench_urdf_mutations.py``)."""
    outcome = classify(mutate_urdf(BASE_TEXT, mutations))
    assert outcome in ("named error", "loaded unchanged"), (outcome, mutations)


def test_the_mutation_benchmark_finds_no_silent_change_and_no_raw_error(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """``benchmarks/bench_urdf_mutations.py`` in a quick mode: 60 seeded mutated files, each a
    named error or the very model Python's reading of its numbers gives (issue 23's counts)."""
    from _benchmarks import load_benchmark

    bench = load_benchmark("bench_urdf_mutations")
    assert bench.main(["--count", "60", "--seed", "3"]) == 0
    counts = {
        name.strip(): int(value)
        for name, value in (line.rsplit(":", 1) for line in capsys.readouterr().out.splitlines())
    }
    assert sum(counts.values()) == 60
    assert counts["loaded changed"] == 0
    assert counts["raw exception"] == 0
    assert counts["named error"] > 0
