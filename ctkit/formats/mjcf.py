"""MJCF (MuJoCo's XML) as MuJoCo reads it: compiled by MuJoCo, then built as a Pinocchio model.

MuJoCo is the reference implementation of MJCF, so ctkit has one MJCF reader and it is MuJoCo's:
``mujoco.MjSpec.from_file(path).compile()`` follows ``<include>``, default classes, ``<frame>``,
``<compiler angle=...>`` (degrees unless the file says ``radian``), ``inertiafromgeom`` and mesh
inertia exactly as MuJoCo simulates the file. Pinocchio's own MJCF parser is not used (it keeps
only the first top-level body, drops the root body's pose, ignores ``<include>``, infers inertia
from geoms differently and reads no actuator). Without the ``mujoco`` package an MJCF file is
refused with a :class:`~ctkit.exceptions.RobotLoadError` that says ``pip install mujoco``.

The Pinocchio model is built from the compiled ``MjModel``:

* **Bodies**: every body, its pose relative to its parent (``body_pos``/``body_quat``, the root's
  relative to the world included) and every top-level body (a file with two arms loads whole).
  A body with no joint is welded to its parent: its inertia is appended to the parent's joint at
  its placement and it becomes a ``BODY`` frame; every body is a ``BODY`` frame named as in the
  file (an unnamed body is ``body{id}``, MuJoCo's body id).
* **Joints**, named as in the file (an unnamed one is ``{body}_joint``, or ``{body}_joint{k}``
  when its body has several). MuJoCo moves a body by its joints in order, each about (or along)
  its ``jnt_axis`` through its ``jnt_pos`` in the body frame, by ``q − qpos0`` (``qpos0`` is the
  joint's ``ref``): ``X_body = X_parent · B · Π_k [T(p_k) · R(a_k, q_k − ref_k) · T(−p_k)]``.
  Each joint becomes a Pinocchio joint placed at ``T(p_k) · R(a_k, −ref_k)`` after the previous
  one (the body's own frame follows the last joint at ``T(−p_k)``), so ctkit's ``q`` is MuJoCo's
  ``qpos``. A hinge is ``RX``/``RY``/``RZ`` about a positive unit axis and ``RevoluteUnaligned``
  otherwise (a negative unit axis keeps its sign, so ``q`` keeps MuJoCo's sign); a slide is the
  prismatic twin; a ball is ``Spherical`` (Pinocchio's quaternion order ``x, y, z, w``, not
  MuJoCo's ``w, x, y, z``). A free joint is refused (ctkit drives fixed-base arms).
* **Limits**: ``jnt_range`` (radians or metres as compiled) where ``jnt_limited``, else
  unbounded (a ball's quaternion coordinates get Pinocchio's ±1.01). MuJoCo has no velocity
  limit: ``velocityLimit`` is ``inf``.
* **Inertia**: ``body_mass``, ``body_ipos`` and the principal moments ``body_inertia`` rotated by
  ``body_iquat`` into the body frame, ``Ī = R diag(I) Rᵀ``; every body's goes to
  :attr:`RobotFile.links` for ctkit's physical-consistency check (those MuJoCo inferred from
  geoms are named in a message). The compiled masses are the ones MuJoCo simulates, so the old
  cross-check of Pinocchio's masses against the XML's is gone; the total must be finite and
  positive.
* **Sites** become ``OP_FRAME`` frames named as in the file (an unnamed one is ``site{id}``).
* **Joint physics**: ``model.armature`` = ``dof_armature`` (in M), ``model.damping`` =
  ``dof_damping`` (viscous [N·m·s/rad]), ``model.friction`` = ``dof_frictionloss`` (Coulomb
  [N·m]), ``model.gravity`` = the file's ``<option gravity>``.
* **Actuators** (:class:`~ctkit.formats.base.ActuatorInfo` on :attr:`RobotFile.actuators`): on a
  joint transmission the joint torque is ``τ = gear · f``. ``f`` is clamped to ``forcerange``
  where ``forcelimited``; a motor (``f = gain · ctrl``, no bias, no dynamics) is bounded by
  ``gain · ctrlrange`` too. A position or velocity servo's (or any biased ``<general>``'s)
  ``ctrlrange`` is a set point, not a force: it gives no limit (only ``forcerange`` does, and a
  message says so). The joint's own ``actuatorfrcrange`` clamps the sum. The tightest bound
  applies; several actuators on one joint add. ctkit's effort limits are symmetric, so an
  asymmetric range ``[lo, hi]`` with ``lo < 0 < hi`` gives ``min(−lo, hi)`` (a message names
  it), and a range that does not contain 0 inside it gives none. Joints without a limit get
  ``inf``.
* **Mimic**: a joint equality ``<equality><joint joint1="a" joint2="b" polycoef="c0 c1 ...">``
  (compiled ``eq_*``; MuJoCo's ``q_a − ref_a = c0 + c1 (q_b − ref_b) + …``) is the mimic
  relation ``q_a = c1 q_b + (c0 + ref_a − c1 ref_b)``; higher terms are dropped with a message.
* **Gravity compensation** (``body_gravcomp``): :attr:`RobotFile.gravcomp_model` is a second
  model of the same joints whose bodies carry ``gravcomp`` × their mass and rotational inertia
  (same centre of mass), so that ``pin.computeGeneralizedGravity(gravcomp_model, data, q)`` is
  MuJoCo's ``qfrc_gravcomp``.

Not modelled (each named in a message when the file uses it): tendons and actuators on tendons,
sites or bodies, equality constraints other than joint–joint, joint stiffness (springs,
``springref``), the ball joint's cone limit, polynomial damping and stiffness, actuator armature
and damping, contacts.

Errors: MuJoCo's compile errors become a :class:`~ctkit.exceptions.RobotLoadError` naming the
file, the element and MuJoCo's reason (a missing included file, a bad number with its body, a
reversed range with its joint, a non-physical inertia with its body: MuJoCo refuses to simulate
those, so ``strict=False`` cannot load them either).
"""

from __future__ import annotations

import math
import os
import re
import xml.parsers.expat
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin

from ctkit.exceptions import RobotLoadError
from ctkit.formats.base import ActuatorInfo, MimicRelation, RobotFile
from ctkit.formats.inertia import LinkInertia, inertia_problems
from ctkit.formats.messages import captured_stderr

__all__ = ["MjcfNames", "compile_mjcf", "import_mujoco", "mjcf_names", "read_mjcf"]

_FREE, _BALL, _SLIDE, _HINGE = 0, 1, 2, 3  # mjtJoint
_EQ_JOINT = 2  # mjtEq.mjEQ_JOINT
_TRN_JOINT, _TRN_JOINT_IN_PARENT = 0, 1  # mjtTrn
_GAIN_FIXED = 0  # mjtGain
_BIAS_NONE, _BIAS_AFFINE = 0, 1  # mjtBias
_DYN_NONE = 0  # mjtDyn
_INERTIA_FROM_GEOM_TRUE = 1  # mjtInertiaFromGeom
_EQ_NAMES = {0: "connect", 1: "weld", 2: "joint", 3: "tendon", 4: "flex"}
_TRN_NAMES = {2: "slider-crank", 3: "tendon", 4: "site", 5: "body"}
_QUATERNION_BOUND = 1.01  # Pinocchio's bounds of a spherical joint's quaternion coordinates
_AXIS_TOLERANCE = 1e-12


def import_mujoco(source: str) -> ModuleType:
    """The ``mujoco`` module, or a :class:`RobotLoadError` for ``source`` that says how to get it.

    Raises:
        RobotLoadError: ``mujoco`` cannot be imported.
    """
    try:
        import mujoco  # type: ignore[import-untyped]
    except ImportError as exc:
        raise RobotLoadError(
            source,
            f"MJCF files are read by MuJoCo, which is not installed ({exc}): pip install mujoco",
        ) from None
    module: ModuleType = mujoco
    return module


@dataclass(frozen=True)
class MjcfNames:
    """The names ctkit gives a compiled model's bodies, joints and sites (ids as MuJoCo's).

    Attributes:
        bodies: by body id (``"world"`` for body 0; an unnamed body is ``body{id}``).
        joints: by joint id (an unnamed joint is ``{body}_joint`` or ``{body}_joint{k}``).
        sites: by site id (an unnamed site is ``site{id}``).
    """

    bodies: tuple[str, ...]
    joints: tuple[str, ...]
    sites: tuple[str, ...]


def mjcf_names(m: Any) -> MjcfNames:
    """The names ctkit gives a compiled ``mujoco.MjModel``'s bodies, joints and sites."""
    bodies = [m.body(b).name or f"body{b}" for b in range(m.nbody)]
    bodies[0] = "world"
    taken = {m.joint(j).name for j in range(m.njnt)}
    joints: list[str] = []
    for j in range(m.njnt):
        name = m.joint(j).name
        if not name:
            body = int(m.jnt_bodyid[j])
            several = int(m.body_jntnum[body]) > 1
            name = f"{bodies[body]}_joint{j - int(m.body_jntadr[body]) if several else ''}"
            if name in taken:
                name = f"{name}_{j}"
        taken.add(name)
        joints.append(name)
    sites = [m.site(s).name or f"site{s}" for s in range(m.nsite)]
    return MjcfNames(tuple(bodies), tuple(joints), tuple(sites))


def compile_mjcf(source: str) -> tuple[Any, Any, tuple[str, ...]]:
    """Compile an MJCF file with MuJoCo: its spec, its ``MjModel`` and what MuJoCo printed.

    Raises:
        RobotLoadError: ``mujoco`` is not installed, or MuJoCo cannot read or compile the file
            (the message names the element and MuJoCo's reason).
    """
    mujoco = import_mujoco(source)
    failure: Exception | None = None
    spec: Any = None
    warned: list[str] = []  # MuJoCo's warnings (else it prints them and writes MUJOCO_LOG.TXT)
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(warned.append)
    try:
        with captured_stderr() as printed:
            try:
                spec = mujoco.MjSpec.from_file(source)
                m = spec.compile()
            except ValueError as exc:
                failure = exc
    finally:
        mujoco.set_mju_user_warning(previous)
    if failure is not None:
        raise _compile_error(source, str(failure), spec) from None
    said = [*warned, *printed.lines]
    return spec, m, tuple(f"MuJoCo: {line.strip()}" for line in said if line.strip())


def read_mjcf(path: str | os.PathLike[str]) -> RobotFile:
    """Compile an MJCF file with MuJoCo and build its :class:`~ctkit.formats.base.RobotFile`.

    See the module's description for how the compiled model maps onto Pinocchio's.

    Raises:
        RobotLoadError: ``mujoco`` is not installed; MuJoCo cannot compile the file (a missing
            included file, a bad number, a reversed range, a non-physical inertia); a joint is
            free (a floating base); a range is reversed; the total mass is not positive.
    """
    source = os.fspath(path)
    spec, m, printed = compile_mjcf(source)
    names = mjcf_names(m)
    _check_joints(m, names, source)
    # The model is built from the masses MuJoCo compiled (explicit or inferred from geoms), so the
    # old cross-check of the built masses against the file's <inertial> elements has nothing
    # left to catch; what remains to check is that the total is a mass at all.
    total = float(np.sum(m.body_mass))
    if not math.isfinite(total) or total <= 0.0:
        raise RobotLoadError(
            source, f"MuJoCo compiled a total mass of {total:g} kg: give the bodies mass"
        )
    model = _build(m, names, np.ones(m.nbody))
    gravcomp = np.asarray(m.body_gravcomp, dtype=float)
    gravcomp_model = _build(m, names, gravcomp) if np.any(gravcomp != 0.0) else None
    effort, actuators, actuator_notes = _actuator_limits(m, names)
    for j in range(m.njnt):
        if int(m.jnt_type[j]) in (_HINGE, _SLIDE):
            joint = model.joints[model.getJointId(names.joints[j])]
            model.effortLimit[joint.idx_v] = effort[j]
    if hasattr(model, "lowerEffortLimit"):  # Pinocchio ≥ 4 keeps a lower limit too
        model.lowerEffortLimit = -np.asarray(model.effortLimit)
    links = tuple(
        LinkInertia(names.bodies[b], float(m.body_mass[b]), *_body_inertia(m, b))
        for b in range(1, m.nbody)
    )
    messages = [
        *printed,
        *_inferred_inertia_notes(spec, m, names),
        *actuator_notes,
        *_ignored_notes(m, names),
    ]
    mimic = _mimic(m, names, messages)
    if gravcomp_model is not None:
        compensated = [f"{names.bodies[b]} ({gravcomp[b]:g})" for b in np.flatnonzero(gravcomp)]
        messages.append(
            f"gravity compensation (gravcomp) on bodies {', '.join(compensated)}: the file "
            "cancels that fraction of their weight (RobotFile.gravcomp_model)"
        )
    gravity = np.asarray(m.opt.gravity, dtype=float)
    if not np.array_equal(gravity, [0.0, 0.0, -9.81]):
        messages.append(f"the file's gravity is {gravity.tolist()} m/s² (<option gravity>)")
    return RobotFile(
        source,
        "mjcf",
        model,
        links,
        mimic,
        None,
        tuple(messages),
        tuple(actuators),
        gravcomp_model,
    )


# ------------------------------------------------------------------------- the kinematic tree


def _se3(quat: np.ndarray, pos: np.ndarray) -> pin.SE3:
    """The placement of a MuJoCo ``(pos, quat)`` pair (quaternion ``w, x, y, z``)."""
    w, x, y, z = (float(v) for v in quat)
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().matrix(), np.array(pos, dtype=float))


def _body_inertia(m: Any, b: int) -> tuple[np.ndarray, np.ndarray]:
    """Body ``b``'s centre of mass [m] and rotational inertia about it [kg·m²], in its frame.

    ``Ī = R diag(body_inertia) Rᵀ`` with ``R`` the rotation of ``body_iquat``.
    """
    rotation = _se3(m.body_iquat[b], np.zeros(3)).rotation
    inertia = rotation @ np.diag(np.asarray(m.body_inertia[b], dtype=float)) @ rotation.T
    return np.array(m.body_ipos[b], dtype=float), 0.5 * (inertia + inertia.T)


def _unit_axis(axis: np.ndarray) -> int | None:
    """The index of the positive unit axis ``axis`` is (to round-off), else ``None``."""
    for index in range(3):
        unit = np.zeros(3)
        unit[index] = 1.0
        if np.allclose(axis, unit, rtol=0.0, atol=_AXIS_TOLERANCE):
            return index
    return None


def _joint_model(kind: int, axis: np.ndarray) -> Any:
    """The Pinocchio joint of a MuJoCo hinge, slide or ball about (along) the unit ``axis``."""
    if kind == _BALL:
        return pin.JointModelSpherical()
    index = _unit_axis(axis)
    if kind == _HINGE:
        aligned = (pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ)
        return aligned[index]() if index is not None else pin.JointModelRevoluteUnaligned(axis)
    prismatic = (pin.JointModelPX, pin.JointModelPY, pin.JointModelPZ)
    return prismatic[index]() if index is not None else pin.JointModelPrismaticUnaligned(axis)


def _build(m: Any, names: MjcfNames, scale: np.ndarray) -> pin.Model:
    """The Pinocchio model of a compiled MjModel, body ``b``'s inertia scaled by ``scale[b]``.

    Every body is placed relative to its parent body; each of its joints at
    ``T(p) · R(a, −ref)`` (hinge) or ``T(p − a · ref)`` (slide) after the previous one, the body
    frame following the last joint at ``T(−p)``: MuJoCo's ``X_parent · B · Π T(p) R(a, q − ref)
    T(−p)``. Joint limits, armature, damping and friction loss are the compiled ones.
    """
    model = pin.Model()
    model.name = m.names[: m.names.index(b"\0")].decode() if m.names else "mjcf"
    model.gravity = pin.Motion(np.asarray(m.opt.gravity, dtype=float), np.zeros(3))
    body_joint = [0] * m.nbody  # the Pinocchio joint that carries each body
    body_in_joint = [pin.SE3.Identity()] * m.nbody  # its frame in that joint's frame
    body_frame = [0] * m.nbody  # its BODY frame (the universe for the world)
    _add_sites(model, m, names, 0, 0, 0, pin.SE3.Identity())
    for b in range(1, m.nbody):
        parent = int(m.body_parentid[b])
        placement = body_in_joint[parent] * _se3(m.body_quat[b], m.body_pos[b])
        joint_id, frame = body_joint[parent], body_frame[parent]
        for j in range(int(m.body_jntadr[b]), int(m.body_jntadr[b]) + int(m.body_jntnum[b])):
            kind = int(m.jnt_type[j])
            axis = np.array(m.jnt_axis[j], dtype=float)
            anchor = np.array(m.jnt_pos[j], dtype=float)
            ref = float(m.qpos0[m.jnt_qposadr[j]])
            if kind == _HINGE:
                before = pin.SE3(pin.AngleAxis(-ref, axis).matrix(), anchor)
            elif kind == _SLIDE:
                before = pin.SE3(np.eye(3), anchor - ref * axis)
            else:
                before = pin.SE3(np.eye(3), anchor)
            joint_model = _joint_model(kind, axis)
            nq, nv = joint_model.nq, joint_model.nv
            if kind == _BALL:
                lower, upper = np.full(nq, -_QUATERNION_BOUND), np.full(nq, _QUATERNION_BOUND)
            elif m.jnt_limited[j]:
                lower, upper = m.jnt_range[j, :1].copy(), m.jnt_range[j, 1:].copy()
            else:
                lower, upper = np.full(nq, -np.inf), np.full(nq, np.inf)
            joint_id = model.addJoint(
                joint_id,
                joint_model,
                placement * before,
                names.joints[j],
                np.full(nv, np.inf),
                np.full(nv, np.inf),
                lower,
                upper,
            )
            frame = model.addFrame(
                pin.Frame(names.joints[j], joint_id, frame, pin.SE3.Identity(), pin.JOINT)
            )
            placement = pin.SE3(np.eye(3), -anchor)
            dofs = slice(int(m.jnt_dofadr[j]), int(m.jnt_dofadr[j]) + nv)
            idx_v = model.joints[joint_id].idx_v
            model.armature[idx_v : idx_v + nv] = m.dof_armature[dofs]
            model.damping[idx_v : idx_v + nv] = m.dof_damping[dofs]
            model.friction[idx_v : idx_v + nv] = m.dof_frictionloss[dofs]
        body_joint[b], body_in_joint[b] = joint_id, placement
        com, inertia = _body_inertia(m, b)
        model.appendBodyToJoint(
            joint_id,
            pin.Inertia(float(m.body_mass[b] * scale[b]), com, inertia * scale[b]),
            placement,
        )
        body_frame[b] = model.addFrame(
            pin.Frame(names.bodies[b], joint_id, frame, placement, pin.BODY)
        )
        _add_sites(model, m, names, b, joint_id, body_frame[b], placement)
    if hasattr(model, "lowerVelocityLimit"):  # Pinocchio ≥ 4 keeps a lower limit too
        model.lowerVelocityLimit = np.full(model.nv, -np.inf)
    return model


def _add_sites(
    model: pin.Model,
    m: Any,
    names: MjcfNames,
    body: int,
    joint: int,
    frame: int,
    placement: pin.SE3,
) -> None:
    """Body ``body``'s sites as ``OP_FRAME`` frames (``placement``: the body in ``joint``)."""
    for s in np.flatnonzero(np.asarray(m.site_bodyid) == body):
        where = placement * _se3(m.site_quat[s], m.site_pos[s])
        model.addFrame(pin.Frame(names.sites[s], joint, frame, where, pin.OP_FRAME))


def _check_joints(m: Any, names: MjcfNames, source: str) -> None:
    """Refuse a free joint and a reversed range (MuJoCo accepts one where ``limited`` is off)."""
    for j in range(m.njnt):
        body = names.bodies[int(m.jnt_bodyid[j])]
        if int(m.jnt_type[j]) == _FREE:
            raise RobotLoadError(
                source,
                f"joint {names.joints[j]!r} of body {body!r} is a free (floating-base) joint: "
                "ctkit drives fixed-base arms, whose base cannot move unactuated; weld the base "
                "(remove the MJCF <freejoint/> or <joint type='free'>)",
            )
        lower, upper = (float(v) for v in m.jnt_range[j])
        if int(m.jnt_type[j]) in (_HINGE, _SLIDE) and lower > upper:
            raise RobotLoadError(
                source,
                f"joint {names.joints[j]!r}: its range is reversed: {lower:g} > {upper:g} (as "
                "compiled); swap the two numbers",
            )


# ------------------------------------------------------------------------- actuators


def _symmetric(lower: float, upper: float) -> float:
    """The symmetric bound ``|τ| ≤ min(−lower, upper)`` of ``[lower, upper]`` (``inf`` if none)."""
    if lower < 0.0 < upper:
        return min(-lower, upper)
    return math.inf


def _range_text(lower: float, upper: float) -> str:
    return f"[{lower:g}, {upper:g}]"


def _kind(m: Any, a: int) -> str:
    """What an actuator is, read from its compiled gain, bias and dynamics."""
    gain, bias = m.actuator_gainprm[a], m.actuator_biasprm[a]
    if int(m.actuator_gaintype[a]) != _GAIN_FIXED or int(m.actuator_dyntype[a]) != _DYN_NONE:
        return "general"
    if int(m.actuator_biastype[a]) == _BIAS_NONE:
        return "motor"
    if int(m.actuator_biastype[a]) == _BIAS_AFFINE and bias[0] == 0.0:
        if bias[1] == -gain[0] != 0.0 and bias[2] <= 0.0:
            return "position"
        if bias[1] == 0.0 and bias[2] == -gain[0] != 0.0:
            return "velocity"
    return "general"


def _actuator_limits(m: Any, names: MjcfNames) -> tuple[np.ndarray, list[ActuatorInfo], list[str]]:
    """Each joint's symmetric actuator torque limit [N·m or N], the actuators and the notes.

    For one actuator on a joint, the joint torque ``τ = gear · f`` lies in
    ``gear · forcerange`` (if ``forcelimited``) and, for a motor, in ``gear · gain · ctrlrange``
    (if ``ctrllimited``); the actuators on a joint add, and ``actuatorfrcrange`` clamps the sum.
    """
    notes: list[str] = []
    per_joint: dict[int, list[float]] = {}
    actuators: list[ActuatorInfo] = []
    set_points: dict[bool, list[str]] = {True: [], False: []}  # by "has a forcerange"
    for a in range(m.nu):
        name = m.actuator(a).name or f"actuator{a}"
        transmission = int(m.actuator_trntype[a])
        if transmission not in (_TRN_JOINT, _TRN_JOINT_IN_PARENT):
            notes.append(
                f"actuator {name!r} drives a {_TRN_NAMES.get(transmission, 'non-joint')} "
                "transmission: not modelled (no effort limit from it)"
            )
            continue
        j = int(m.actuator_trnid[a, 0])
        joint, gear, kind = names.joints[j], float(m.actuator_gear[a, 0]), _kind(m, a)
        ctrl = tuple(float(v) for v in m.actuator_ctrlrange[a])
        force = tuple(float(v) for v in m.actuator_forcerange[a])
        ctrlrange = (ctrl[0], ctrl[1]) if m.actuator_ctrllimited[a] else None
        forcerange = (force[0], force[1]) if m.actuator_forcelimited[a] else None
        lower, upper = -math.inf, math.inf
        if forcerange is not None:
            ends = sorted((gear * forcerange[0], gear * forcerange[1]))
            lower, upper = max(lower, ends[0]), min(upper, ends[1])
        if ctrlrange is not None and kind == "motor":
            scale = gear * float(m.actuator_gainprm[a, 0])
            ends = sorted((scale * ctrlrange[0], scale * ctrlrange[1]))
            lower, upper = max(lower, ends[0]), min(upper, ends[1])
        elif ctrlrange is not None:
            set_points[forcerange is not None].append(f"{name} ({kind}, on {joint})")
        effort = _symmetric(lower, upper)
        if math.isfinite(lower) and math.isfinite(upper) and not math.isfinite(effort):
            notes.append(
                f"actuator {name!r} on joint {joint!r}: its joint torque range "
                f"{_range_text(lower, upper)} does not contain 0 inside it: ctkit's effort "
                "limits are symmetric, so it gives none"
            )
        elif math.isfinite(effort) and lower != -upper:
            notes.append(
                f"actuator {name!r} on joint {joint!r}: its joint torque range "
                f"{_range_text(lower, upper)} is not symmetric: ctkit uses |τ| ≤ "
                f"min(|lower|, upper) = {effort:g}"
            )
        if int(m.jnt_type[j]) not in (_HINGE, _SLIDE):
            notes.append(f"actuator {name!r} drives the multi-DOF joint {joint!r}: no effort limit")
            effort = math.inf
        actuators.append(ActuatorInfo(name, joint, kind, gear, ctrlrange, forcerange, effort))
        per_joint.setdefault(j, []).append(effort)
    for limited, listed in set_points.items():
        if listed:
            notes.append(
                f"actuators {', '.join(listed)}: their ctrlrange does not bound their force (a "
                "position or velocity set point, or a control with activation dynamics), so "
                + (
                    "their effort limits come from their forcerange only"
                    if limited
                    else "they give no effort limit (give them a forcerange)"
                )
            )
    limits = np.full(m.njnt, np.inf)
    for j, efforts in per_joint.items():
        limits[j] = sum(efforts)
        if len(efforts) > 1:
            notes.append(
                f"joint {names.joints[j]!r} has {len(efforts)} actuators: their limits add "
                f"({limits[j]:g})"
            )
    for j in range(m.njnt):
        if m.jnt_actfrclimited[j] and int(m.jnt_type[j]) in (_HINGE, _SLIDE):
            lower, upper = (float(v) for v in m.jnt_actfrcrange[j])
            bound = _symmetric(lower, upper)
            if lower != -upper:
                notes.append(
                    f"joint {names.joints[j]!r}: its actuatorfrcrange "
                    f"{_range_text(lower, upper)} is not symmetric: ctkit uses "
                    f"{'none' if math.isinf(bound) else f'{bound:g}'}"
                )
            limits[j] = min(limits[j], bound)
    return limits, actuators, notes


# ------------------------------------------------------------------------- what else the file says


def _mimic(m: Any, names: MjcfNames, messages: list[str]) -> dict[str, MimicRelation]:
    """The joint equalities ``q1 − ref1 = c0 + c1 (q2 − ref2)`` (a note for higher terms)."""
    mimic: dict[str, MimicRelation] = {}
    for e in range(m.neq):
        if int(m.eq_type[e]) != _EQ_JOINT or int(m.eq_obj2id[e]) < 0:
            continue
        follower, leader = names.joints[int(m.eq_obj1id[e])], names.joints[int(m.eq_obj2id[e])]
        c = [float(v) for v in m.eq_data[e, :5]]
        if any(v != 0.0 for v in c[2:]):
            messages.append(
                f"the joint equality of {follower!r} on {leader!r} has polycoef {c}: ctkit "
                "keeps its linear part q1 = c0 + c1 q2"
            )
        # MuJoCo: q1 − ref1 = c0 + c1 (q2 − ref2) + ... with the joints' refs (qpos0)
        ref1 = float(m.qpos0[m.jnt_qposadr[int(m.eq_obj1id[e])]])
        ref2 = float(m.qpos0[m.jnt_qposadr[int(m.eq_obj2id[e])]])
        mimic[follower] = MimicRelation(follower, leader, c[1], c[0] + ref1 - c[1] * ref2)
    return mimic


def _inferred_inertia_notes(spec: Any, m: Any, names: MjcfNames) -> list[str]:
    """A note naming the bodies whose inertia MuJoCo computed from their geoms."""
    everywhere = int(spec.compiler.inertiafromgeom) == _INERTIA_FROM_GEOM_TRUE
    inferred = [
        names.bodies[body.id]
        for body in spec.bodies
        if body.id > 0 and (everywhere or not body.explicitinertial) and m.body_mass[body.id] > 0.0
    ]
    if not inferred:
        return []
    return [
        f"bodies {inferred} have no <inertial>: MuJoCo inferred their inertia from their geoms "
        "(inertiafromgeom: each geom's mass, or its density × volume, 1000 kg/m³ by default)"
    ]


def _nonzero(m: Any, field: str) -> bool:
    values = getattr(m, field, None)
    return values is not None and bool(np.any(np.asarray(values) != 0.0))


def _ignored_notes(m: Any, names: MjcfNames) -> list[str]:
    """A note for each feature of the file that ctkit's model does not have."""
    notes: list[str] = []
    if m.ntendon:
        notes.append(f"the file's {m.ntendon} tendon(s) are not modelled")
    others = sorted({_EQ_NAMES.get(int(t), str(int(t))) for t in m.eq_type if int(t) != _EQ_JOINT})
    if others:
        notes.append(f"equality constraints of type {', '.join(others)} are not modelled")
    springs = [names.joints[j] for j in np.flatnonzero(np.asarray(m.jnt_stiffness) != 0.0)]
    if springs:
        notes.append(f"joint stiffness (springs, springref) on {springs} is not modelled")
    through_actuators = [
        names.joints[j] for j in np.flatnonzero(np.asarray(getattr(m, "jnt_actgravcomp", [])))
    ]
    if through_actuators:
        notes.append(
            f"the gravity compensation of joints {through_actuators} goes through their actuators "
            "(actuatorgravcomp): MuJoCo clamps it with the actuator forces; "
            "RobotFile.gravcomp_model does not"
        )
    cones = [
        names.joints[j] for j in range(m.njnt) if int(m.jnt_type[j]) == _BALL and m.jnt_limited[j]
    ]
    if cones:
        notes.append(f"the cone limit of the ball joint(s) {cones} is not modelled")
    for field, what in (
        ("dof_dampingpoly", "polynomial damping"),
        ("jnt_stiffnesspoly", "polynomial stiffness"),
        ("actuator_armature", "actuator armature"),
        ("actuator_damping", "actuator damping"),
    ):
        if _nonzero(m, field):
            notes.append(f"{what} ({field}) is not modelled")
    return notes


# ------------------------------------------------------------------------- MuJoCo's errors

_LINE = re.compile(r"line (\d+)")
_ELEMENT = re.compile(r"Element '([^']*)'")
_NAMED = re.compile(r"Element name '([^']*)'")
_ATTRIBUTE = re.compile(r"attribute '([^']*)'")
_OPENING = re.compile(r"Error opening file '([^']*)'")


@dataclass(frozen=True)
class _Element:
    tag: str
    attributes: dict[str, str]
    body: str | None


def _element_at(source: str, line: int, tag: str) -> _Element | None:
    """The element ``tag`` that starts at ``line`` of ``source``, with its body's name.

    (The body an element belongs to: the innermost enclosing ``<body>``, or the ``<body>`` itself.)
    """
    found: list[_Element] = []
    stack: list[str | None] = []
    parser = xml.parsers.expat.ParserCreate()

    def start(name: str, attributes: dict[str, str]) -> None:
        enclosing = next((b for b in reversed(stack) if b is not None), None)
        if name == "body":  # a <body>'s own attributes are the body's
            enclosing = attributes.get("name", "?")
        if not found and name == tag and parser.CurrentLineNumber == line:
            found.append(_Element(name, attributes, enclosing))
        stack.append(attributes.get("name", "?") if name == "body" else None)

    def end(name: str) -> None:
        stack.pop()

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        with open(source, "rb") as handle:
            parser.ParseFile(handle)
    except (OSError, xml.parsers.expat.ExpatError):
        return None
    return found[0] if found else None


def _bad_number(element: _Element, attribute: str) -> str | None:
    """Why ``attribute`` of ``element`` is not a list of numbers (``None`` if it is one)."""
    text = element.attributes.get(attribute)
    if text is None:
        return None
    for part in text.split():
        try:
            float(part)
        except ValueError:
            hint = f" (use a decimal point: {part.replace(',', '.')})" if "," in part else ""
            return f"<{element.tag} {attribute}={text!r}>: {part!r} is not a number{hint}"
    return None


def _explicit_inertia_problems(spec: Any, body: str) -> list[str]:
    """The inertia problems ctkit finds in ``body``'s ``<inertial>`` (the uncompiled spec)."""
    if spec is None:
        return []
    for candidate in spec.bodies:
        if candidate.name == body and candidate.explicitinertial:
            rotation = _se3(np.asarray(candidate.iquat), np.zeros(3)).rotation
            if math.isfinite(float(candidate.fullinertia[0])):  # NaN: not given
                xx, yy, zz, xy, xz, yz = (float(v) for v in candidate.fullinertia)
                tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
            else:
                tensor = rotation @ np.diag(np.asarray(candidate.inertia, dtype=float)) @ rotation.T
            link = LinkInertia(body, float(candidate.mass), np.asarray(candidate.ipos), tensor)
            return [problem.message() for problem in inertia_problems(link)]
    return []


def _compile_error(source: str, text: str, spec: Any) -> RobotLoadError:
    """MuJoCo's compile or parse error as a :class:`RobotLoadError` naming what it can."""
    lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
    reason = (lines[0] if lines else text).removeprefix("XML Error: ").removeprefix("Error: ")
    line_match = _LINE.search(text)
    line = int(line_match.group(1)) if line_match else 0
    at = f" (line {line})" if line else ""
    opening = _OPENING.search(text)
    if opening:
        missing = opening.group(1)
        resolved = os.path.join(os.path.dirname(os.path.abspath(source)), missing)
        element = _ELEMENT.search(text)
        if element:  # an <include> (relative to the main file's folder)
            return RobotLoadError(
                source,
                f"the file {missing!r} that <{element.group(1)}>{at} refers to cannot be opened "
                f"(looked for {resolved}): fix the path (relative to the file's folder) or add "
                "the file",
            )
        return RobotLoadError(
            source,
            f"MuJoCo cannot open the file {missing!r} (a mesh, texture or height field; relative "
            "to the file's folder and its <compiler meshdir/texturedir/assetdir>): fix the path "
            "or add the file",
        )
    named = _NAMED.search(text)
    if named and ("inertia" in reason or "mass" in reason):
        body = named.group(1)
        problems = _explicit_inertia_problems(spec, body)
        if not problems:
            return RobotLoadError(
                source,
                f"body {body!r}: {reason} (MuJoCo refuses to compile it, so strict=False cannot "
                "load it either): give the body mass and inertia (an <inertial>, or geoms)",
            )
        return RobotLoadError(
            source,
            f"{'; '.join(problems)} — MuJoCo refuses to compile it ({reason}), so strict=False "
            "cannot load it either: fix the body's <inertial>",
        )
    if named and "range[0] should be smaller than range[1]" in reason:
        return RobotLoadError(
            source,
            f"joint {named.group(1)!r}{at}: its range is reversed (MuJoCo: {reason}); swap the "
            "two numbers",
        )
    element_match, attribute = _ELEMENT.search(text), _ATTRIBUTE.search(text)
    if element_match and line:
        found = _element_at(source, line, element_match.group(1))
        if found is not None:
            where = f"body {found.body!r}: " if found.body else ""
            bad = _bad_number(found, attribute.group(1)) if attribute else None
            said = f"{bad}{at} (MuJoCo: {reason})" if bad else f"<{found.tag}>: {reason}{at}"
            return RobotLoadError(source, f"{where}{said}")
    if named:
        return RobotLoadError(
            source, f"MuJoCo cannot compile it: {reason} (element {named.group(1)!r}{at})"
        )
    return RobotLoadError(source, f"MuJoCo cannot read it: {' '.join(lines) or text}")
