"""Mutations shared by property tests: byte-level damage of result and study batch files, and
URDF mutations (respelled numbers, huge and tiny magnitudes, joint types, massless links)."""

from __future__ import annotations

import math
import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence


def damage_bytes(data: bytes, kind: str, where: float, value: int) -> bytes | None:
    """Truncate ``data`` at the fraction ``where``, or flip bits ``value`` of the byte there.

    Returns ``None`` for any other ``kind`` (the caller's own, structural mutations).
    """
    if kind == "truncate":
        return data[: int(where * len(data))]
    if kind == "flip":
        position = min(int(where * len(data)), len(data) - 1)
        return data[:position] + bytes([data[position] ^ value]) + data[position + 1 :]
    return None


# ------------------------------------------------------------------------- URDF mutations
#
# Shared by tests/test_urdf_properties.py (a bounded hypothesis run) and
# benchmarks/bench_urdf_mutations.py (N seeded mutations, the four outcome counts).


NUMERIC_ATTRIBUTES: dict[str, tuple[str, ...]] = {
    "origin": ("xyz", "rpy"),
    "axis": ("xyz",),
    "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
    "limit": ("lower", "upper", "effort", "velocity"),
    "dynamics": ("damping", "friction"),
    "mimic": ("multiplier", "offset"),
    "box": ("size",),
}
"""The numeric attributes a mutation respells (the URDF numbers that reach the dynamics)."""

RESPELLINGS = (
    "lead space",
    "trail space",
    "both spaces",
    "double space",
    "underscore",
    "arabic digits",
    "full-width digits",
    "plus sign",
    "exponent",
    "upper exponent",
    "leading zeros",
    "trailing dot",
    "unicode minus",
    "no-break space",
    "tab",
    "newline",
    "character reference",
)
"""Ways to write the same numbers differently (Python's ``float`` reads most of them)."""

MAGNITUDES = ("1e308", "-1e308", "1.7976931348623157e308", "1e300", "1e-300", "1e-320", "5e-324")
"""Huge and tiny magnitudes (finite for Python, at or near the ends of the doubles)."""

GARBAGE = ("abc", "1,5", "", "nan", "inf", "-inf", "1e400", "0x10", "--1", "1 2")
"""Values that are not one finite number."""

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
OPERATIONS = ("remove", "garbage", "negate", "swap limits", "respell", "magnitude", "joint type")
"""What a mutation does; ``joint type`` retypes a joint and may strip its child's inertial."""

_ARABIC = str.maketrans("0123456789", "٠١٢٣٤٥٦٧٨٩")
_FULL_WIDTH = str.maketrans("0123456789.", "０１２３４５６７８９．")
_MARK = "\x00"  # stands for a character the XML writer must not normalise (tab, newline, &#..;)


def _respell_part(part: str, style: str) -> str:
    if style == "underscore" and re.search(r"\d\d", part):
        return re.sub(r"(\d)(\d)", r"\1_\2", part, count=1)
    if style == "arabic digits":
        return part.translate(_ARABIC)
    if style == "full-width digits":
        return part.translate(_FULL_WIDTH)
    if style == "plus sign" and not part.startswith("-"):
        return f"+{part}"
    if style in ("exponent", "upper exponent"):
        mark = "e" if style == "exponent" else "E"
        return f"{float(part) * 10:g}{mark}-1" if "e" not in part.lower() else part
    if style == "leading zeros":
        return f"-00{part[1:]}" if part.startswith("-") else f"00{part}"
    if style == "trailing dot" and re.fullmatch(r"-?\d+", part):
        return f"{part}."
    if style == "unicode minus" and part.startswith("-"):
        return f"\u2212{part[1:]}"
    return part


def respell(value: str, style: str) -> str:
    """``value`` (numbers separated by spaces) written in another ``style`` of :data:`RESPELLINGS`.

    Tabs, newlines and character references come back as ``\\x00`` marks (``tab``,
    ``newline``, ``ref``) that :func:`to_text` writes out after the XML serialiser ran.
    """
    parts = value.split()
    if style == "lead space":
        return f" {value}"
    if style == "trail space":
        return f"{value} "
    if style == "both spaces":
        return f" {value} "
    if style == "double space":
        return "  ".join(parts)
    if style == "no-break space":
        return "\u00a0".join(parts) if len(parts) > 1 else f"\u00a0{value}"
    if style == "tab":
        return f"{_MARK}tab".join(parts) if len(parts) > 1 else f"{value}{_MARK}tab"
    if style == "newline":
        return f"{value}{_MARK}newline"
    if style == "character reference":
        return f"{_MARK}ref".join(parts) if len(parts) > 1 else f"{value}{_MARK}ref"
    return " ".join(_respell_part(part, style) for part in parts)


def to_text(root: ET.Element) -> str:
    """The document of ``root``, with the marks of :func:`respell` written out raw."""
    text = ET.tostring(root, encoding="unicode")
    return (
        text.replace(f"{_MARK}tab", "\t")
        .replace(f"{_MARK}newline", "\n")
        .replace(f"{_MARK}ref", "&#9;")
    )


def numeric_targets(root: ET.Element) -> list[tuple[int, str]]:
    """``(element index, attribute)`` of every numeric attribute present in ``root``."""
    return [
        (index, attribute)
        for index, element in enumerate(root.iter())
        for attribute in NUMERIC_ATTRIBUTES.get(element.tag, ())
        if attribute in element.attrib
    ]


def all_targets(root: ET.Element) -> list[tuple[int, str]]:
    """``(element index, attribute)`` of every attribute in ``root``."""
    return [
        (index, attribute)
        for index, element in enumerate(root.iter())
        for attribute in sorted(element.attrib)
    ]


Mutation = tuple[str, int, int, int]
"""``(operation, target, choice, extra)``: integers index the operation's own lists."""


def mutate_urdf(text: str, mutations: Sequence[Mutation]) -> str:
    """``text`` with each mutation applied in turn; the mutated document (see :func:`to_text`).

    ``target`` indexes every attribute (remove, garbage, negate), every numeric attribute
    (respell, magnitude), or every joint (joint type, swap limits), modulo their counts;
    ``choice`` indexes the garbage, respelling, magnitude or joint type; for ``joint type`` an
    odd ``extra`` also strips the child link's ``<inertial>`` (a massless link).
    """
    root = ET.fromstring(text)
    for operation, target, choice, extra in mutations:
        elements = list(root.iter())
        if operation in ("remove", "garbage", "negate"):
            targets = all_targets(root)
            index, attribute = targets[target % len(targets)]
            element = elements[index]
            if operation == "remove":
                element.attrib.pop(attribute, None)
            elif operation == "garbage":
                element.set(attribute, GARBAGE[choice % len(GARBAGE)])
            else:
                value = element.get(attribute, "")
                element.set(attribute, " ".join(f"-{part}" for part in value.split()) or "-1")
        elif operation in ("respell", "magnitude"):
            targets = numeric_targets(root)
            index, attribute = targets[target % len(targets)]
            element = elements[index]
            value = element.get(attribute, "")
            if operation == "respell":
                element.set(attribute, respell(value, RESPELLINGS[choice % len(RESPELLINGS)]))
            else:
                parts = value.split() or ["0"]
                parts[extra % len(parts)] = MAGNITUDES[choice % len(MAGNITUDES)]
                element.set(attribute, " ".join(parts))
        else:
            joints = root.findall("joint")
            joint = joints[target % len(joints)]
            if operation == "swap limits":
                limit = joint.find("limit")
                if limit is not None and "lower" in limit.attrib and "upper" in limit.attrib:
                    lower, upper = limit.get("lower", ""), limit.get("upper", "")
                    limit.set("lower", upper)
                    limit.set("upper", lower)
            else:
                joint.set("type", JOINT_TYPES[choice % len(JOINT_TYPES)])
                if extra % 2:
                    child = joint.find("child")
                    name = child.get("link") if child is not None else None
                    for link in root.findall("link"):
                        inertial = link.find("inertial")
                        if link.get("name") == name and inertial is not None:
                            link.remove(inertial)
    return to_text(root)


OUTCOMES = ("named error", "loaded unchanged", "loaded changed", "raw exception")
"""How a mutated file ends: refused by a ``CtkitError``, loaded as the file means, loaded as
something else (a silently different model), or refused by any other exception."""


def _meaning(text: str) -> str | None:
    """The document with every numeric attribute rewritten as Python's ``float`` reads it.

    ``None`` when some numeric attribute is not numbers for Python (or not finite): such a file
    means no model, and loading it counts as *changed*. Character references and raw tabs and
    newlines are read as XML would (as whitespace).
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return None
    for element in root.iter():
        for attribute in NUMERIC_ATTRIBUTES.get(element.tag, ()):
            value = element.get(attribute)
            if value is None:
                continue
            try:
                numbers = [float(part) for part in value.split()]
            except ValueError:
                return None
            if not all(math.isfinite(v) for v in numbers):
                return None
            element.set(attribute, " ".join(repr(v) for v in numbers))
    return ET.tostring(root, encoding="unicode")


def _same_model(robot: object, reference_text: str) -> bool:
    """Whether ``robot`` (a loaded RobotModel) is the model ``reference_text`` describes."""
    import numpy as np
    import pinocchio as pin

    from ctkit.formats.messages import captured_stderr
    from ctkit.robots import reduce_model

    model = robot.model  # type: ignore[attr-defined]
    source = robot.source  # type: ignore[attr-defined]
    try:
        with captured_stderr():
            full = pin.buildModelFromXML(reference_text)
        ids = [full.getJointId(name) for name in source.locked_joints]
        reference = (
            reduce_model(full, ids, np.asarray(source.lock_configuration))[0] if ids else full
        )
    except Exception:  # the meaning itself is no valid model: what loaded is something else
        return False
    if (reference.nq, reference.nv, reference.njoints) != (model.nq, model.nv, model.njoints):
        return False
    if list(reference.names) != list(model.names):
        return False

    def close(a: object, b: object) -> bool:
        x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        return bool(np.allclose(x, y, rtol=1e-9, atol=1e-12, equal_nan=True))

    for a, b in zip(reference.inertias, model.inertias, strict=True):
        if not close(a.toDynamicParameters(), b.toDynamicParameters()):
            return False
    for a, b in zip(reference.jointPlacements, model.jointPlacements, strict=True):
        if not close(a.homogeneous, b.homogeneous):
            return False
    for field in (
        "lowerPositionLimit",
        "upperPositionLimit",
        "velocityLimit",
        "effortLimit",
        "damping",
        "friction",
        "armature",
    ):
        if not close(getattr(reference, field), getattr(model, field)):
            return False
    rd, md = reference.createData(), model.createData()
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = robot.random_configuration(rng)  # type: ignore[attr-defined]
        pin.forwardKinematics(reference, rd, q)
        pin.forwardKinematics(model, md, q)
        for a, b in zip(rd.oMi, md.oMi, strict=True):
            if not close(a.homogeneous, b.homogeneous):
                return False
    return True


def classify(text: str) -> str:
    """The outcome (one of :data:`OUTCOMES`) of loading the URDF document ``text`` with ctkit."""
    import tempfile
    from pathlib import Path

    import ctkit

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "mutated.urdf"
        path.write_text(text, encoding="utf-8")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                robot = ctkit.load_robot(path)
        except ctkit.CtkitError:
            return "named error"
        except Exception:
            return "raw exception"
    meaning = _meaning(text)
    if meaning is None or not _same_model(robot, meaning):
        return "loaded changed"
    return "loaded unchanged"


def mutation_base() -> str:
    """The URDF the mutations start from: the 3-DOF arm of ``robot_files`` with joint dynamics."""
    from robot_files import arm_urdf

    text = arm_urdf()
    for joint, (damping, friction) in {"j1": ("0.5", "0.1"), "j2": ("0.25", "0.05")}.items():
        text = re.sub(
            rf'(<joint name="{joint}" .*?)(</joint>)',
            rf'\1<dynamics damping="{damping}" friction="{friction}"/>\2',
            text,
            count=1,
        )
    return text


def random_mutations(rng: object, count: int) -> list[Mutation]:
    """``count`` random mutations drawn with ``rng`` (a :class:`random.Random`)."""
    draw = rng  # a random.Random: randrange, choice
    return [
        (
            draw.choice(OPERATIONS),  # type: ignore[attr-defined]
            draw.randrange(1000),  # type: ignore[attr-defined]
            draw.randrange(1000),  # type: ignore[attr-defined]
            draw.randrange(1000),  # type: ignore[attr-defined]
        )
        for _ in range(count)
    ]
