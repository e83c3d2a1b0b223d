"""MuJoCo as the plant of ctkit's loops: :class:`MujocoPlant`.

``simulate(MujocoPlant(...), controller, reference, T)`` runs ctkit's own loop — sampling,
saturation, the controller contract, the logs, the errors, partial results, Ctrl-C — with
MuJoCo's step between samples (:mod:`ctkit.sim.engine`): at sample t_k the loop hands the step
the true state (q_k, q̇_k) and the held command τ_k; the step writes q_k, q̇_k into ``qpos``,
``qvel`` (mapped by joint name), τ_k into ``qfrc_applied`` at the joints' dofs, takes ``n``
``mj_step`` of the model's ``timestep`` h (``dt = n h``) with the model's integrator, and reads
``qpos``, ``qvel`` back in the controller's model's order.

The command is a joint torque through ``qfrc_applied``, not through the file's actuators, which
are disabled (``mjDSBL_ACTUATION``): the controllers' output is the joint torque of the Pinocchio
model, which ``qfrc_applied`` applies exactly, while a file's actuators may be position servos
(Menagerie's Panda) or tendon drives whose ``ctrl`` is not a torque. The file's torque limits
are ctkit's ``torque_limit="file"`` (its actuators' ``forcerange``, ``ctrlrange`` × ``gear``),
applied by the loop's saturation and logged as ``tau``. Everything else is MuJoCo's: the joints'
``armature``, ``damping`` (implicit in the Euler and implicit integrators, explicit in RK4),
``frictionloss`` and ``range`` (constraints), the contacts, the scene's other bodies.

Signals (``result.signals``, ``(steps, ...)``): ``contact_force`` ``(steps, P, 3)`` [N], for each
of the ``contacts=`` pairs (body A, body B) the world-frame force on A from B summed over their
contacts, F = Σ_i F_i; ``contact_point`` ``(steps, P, 3)`` [m], where that force acts, world frame:
the mean of MuJoCo's contact positions p_i (``contact.pos``, midway between the two surfaces)
weighted by the contacts' normal forces f_n,i ≥ 0, p = Σ_i f_n,i p_i / Σ_i f_n,i — for contacts on
one plane the centre of pressure, the point about which the normal forces have no moment — and NaN
where the pair has no contact or its normal forces sum to 0 (the force is then 0: nothing acts,
and the viewer draws no arrow); ``pose:<body>`` ``(steps, 7)`` for each free body of the model (a
free joint on a child of the world: a scene's boxes, a free peg), its world position [m] and
orientation quaternion (w, x, y, z), MuJoCo's ``xpos`` and ``xquat`` (the viewer's
:data:`ctkit.viewer.objects.POSE_SIGNAL`, which moves it in the replay); ``site_force`` and
``site_torque`` ``(steps, 3)`` [N, N·m], MuJoCo's force and torque sensors at ``force_site=`` (the
interaction between the site's body and its parent, in the site frame: at rest the force
balances the weight of the body and what it carries). Each is recorded
at the sample: MuJoCo's values at (q_k, q̇_k) under τ_k, from the first engine step of the period
(RK4 takes one ``mj_forward`` more for them), and from one ``mj_forward`` at the last sample.
With ``contacts=``, the controller's ``context.force_sensor`` is the run
(:meth:`MujocoRun.measure_force`): the pairs' force on their first bodies, summed.

Refused, naming the joint, file or option and the fix: a joint of the controller's model that the
MuJoCo model does not have (by name) or has of another kind; a free joint, or a joint the
controller's model does not have, moving the robot's base; a timestep longer than the control
period, or a period that is not a whole number of timesteps; the options of ctkit's plant
(``friction``, ``joint_limits``, ``actuator``, ``contact``, ``terms``, ``integrator``,
``plant_dt``) and a state-dependent disturbance, which the MuJoCo model states instead.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError, RobotLoadError
from ctkit.formats.mjcf import import_mujoco
from ctkit.model import RobotModel
from ctkit.mujoco.export import robot_mjcf
from ctkit.mujoco.scenes import Scene
from ctkit.sim.engine import EnginePlant, EngineTerm
from ctkit.sim.spec import DisturbanceFunction, RunOptions
from ctkit.sim.steppers import StateBoundError, Stepper
from ctkit.sim.terms import Batch, Samples, Term

__all__ = ["MujocoPlant", "MujocoRun"]

_INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
_DYNAMICS_RTOL = 1e-9


class MujocoPlant(EnginePlant):
    """A MuJoCo model as the plant of :func:`ctkit.simulate` and :func:`ctkit.simulate_batch`.

    Attributes:
        robot: the controller-side model; its joints are found in MuJoCo's by name.
        mj_model: the compiled ``mujoco.MjModel`` (actuation disabled).
        origin: ``"file"`` (the robot file or scene), ``"scene"`` (a :class:`Scene`'s text) or
            ``"generated"`` (:func:`robot_mjcf`).
        source: the file MuJoCo compiled (a scene's file when it was written), or ``None``.
        qpos_index: MuJoCo's ``qpos`` address of each configuration coordinate ``(nq,)``.
        dof_index: MuJoCo's dof address of each velocity coordinate ``(nv,)``.
        contacts: the body pairs whose contact force is logged, by name.
        force_site: the site of the force/torque sensor, or ``None``.
        free_bodies: the bodies on a free joint of their own (children of the world), whose
            ``pose:<body>`` signals are logged.
    """

    def __init__(
        self,
        source: RobotModel | Scene | str | os.PathLike[str],
        robot: RobotModel | None = None,
        *,
        timestep: float | None = None,
        integrator: str | None = None,
        contacts: Sequence[tuple[str, str]] = (),
        force_site: str | None = None,
        min_inertia: float = 0.0,
    ) -> None:
        """Compile the MuJoCo model and map its joints to the controller's model's.

        Args:
            source: a :class:`~ctkit.RobotModel` (its MJCF file when the file's M(q) and g(q)
                are the model's — same joints, no locked joint, no payload added —, else MJCF
                generated from the model by :func:`robot_mjcf`, without geometry), a
                :class:`~ctkit.mujoco.scenes.Scene` (:func:`~ctkit.mujoco.scenes.build_scene`'s:
                its MJCF text), or the path of an MJCF or URDF file or of a scene that includes
                the robot.
            robot: the controller's model of a file or scene ``source``;
                ``ctkit.load_robot(source)`` for a file by default (a scene with other bodies,
                and a :class:`Scene`, need it given).
            timestep: MuJoCo's step h [s]; the file's ``<option timestep>`` by default.
            integrator: ``"Euler"``, ``"RK4"``, ``"implicit"`` or ``"implicitfast"``; the
                file's by default (RK4 for generated MJCF).
            contacts: body pairs ``(A, B)`` whose contact force on A is logged.
            force_site: a site whose force/torque sensor is logged.
            min_inertia: for generated MJCF, the smallest principal moment of inertia of a
                body [kg·m²] (:func:`robot_mjcf`; MuJoCo refuses a point mass).

        Raises:
            RobotLoadError: MuJoCo cannot compile the file, or a joint cannot be mapped (the
                message names it and the fix).
            InvalidParameterError: an unknown integrator, a timestep that is not positive, an
                unknown body or site name.
        """
        mujoco = import_mujoco(str(source) if isinstance(source, (str, os.PathLike)) else "MJCF")
        self._mujoco = mujoco
        if integrator is not None and integrator not in _INTEGRATORS:
            raise InvalidParameterError("integrator", integrator, f"expected one of {_INTEGRATORS}")
        if timestep is not None and not (math.isfinite(timestep) and timestep > 0):
            raise InvalidParameterError("timestep", timestep, "MuJoCo's step must be > 0 [s]")
        if isinstance(source, RobotModel):
            if robot is not None and robot is not source:
                raise InvalidParameterError(
                    "robot",
                    robot.name,
                    "a RobotModel source is the controller's model itself: give robot= only "
                    "with a file source",
                )
            robot = source
            spec, path = self._robot_spec(source, min_inertia)
            origin = "generated" if path is None else "file"
        elif isinstance(source, Scene):
            if robot is None:
                raise InvalidParameterError(
                    "robot",
                    None,
                    "a Scene holds more than the robot: give the controller's model, "
                    "MujocoPlant(scene, robot)",
                )
            path = None if source.path is None else os.fspath(source.path)
            spec = mujoco.MjSpec.from_string(source.xml)
            origin = "scene"
        else:
            path = os.fspath(source)
            spec = self._file_spec(path)
            origin = "file"
            if robot is None:
                from ctkit.robots import load_robot

                robot = load_robot(path)
        self.robot = robot
        self.source = path
        self.origin = origin
        self.force_site = force_site
        if force_site is not None:
            self._add_sensors(spec, force_site)
        if timestep is not None:
            spec.option.timestep = timestep
        if integrator is not None:
            spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
        try:
            m = spec.compile()
        except ValueError as exc:
            raise RobotLoadError(path or robot.name, f"MuJoCo cannot compile it: {exc}") from None
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
        self.mj_model = m
        self.qpos_index, self.dof_index = self._map_joints(m, robot, path or robot.name)
        self.contacts = [(str(a), str(b)) for a, b in contacts]
        self._pairs = [
            (self._body(a, "contacts"), self._body(b, "contacts")) for a, b in self.contacts
        ]
        free = int(mujoco.mjtJoint.mjJNT_FREE)
        self._free = [
            int(m.jnt_bodyid[j])
            for j in range(m.njnt)
            if int(m.jnt_type[j]) == free and int(m.body_parentid[m.jnt_bodyid[j]]) == 0
        ]
        self.free_bodies = [m.body(b).name for b in self._free]
        self._spares: list[tuple[Any, Any]] = []  # a finished run's (model, MjData): new_data

    # ------------------------------------------------------------------ building
    def _file_spec(self, path: str) -> Any:
        mujoco = self._mujoco
        try:
            return mujoco.MjSpec.from_file(path)
        except ValueError as exc:
            raise RobotLoadError(path, f"MuJoCo cannot read it: {exc}") from None

    def _robot_spec(self, robot: RobotModel, min_inertia: float) -> tuple[Any, str | None]:
        """The robot's MJCF file when MuJoCo's dynamics of it are the model's, else generated."""
        path = robot.source.mjcf_path
        if path is not None and not robot.source.locked_joints:
            m = self._file_spec(path).compile()
            try:
                qpos, dofs = self._map_joints(m, robot, path)
            except RobotLoadError:  # (the file is not the model's: generate it)
                pass
            else:
                if self._same_dynamics(m, robot, qpos, dofs):
                    return self._file_spec(path), path
        text = robot_mjcf(robot, min_inertia=min_inertia)
        return self._mujoco.MjSpec.from_string(text), None

    def _same_dynamics(
        self, m: Any, robot: RobotModel, qpos: NDArray[np.intp], dofs: NDArray[np.intp]
    ) -> bool:
        """Whether MuJoCo's M(q) and g(q) on the robot's dofs are the model's at its home."""
        mujoco = self._mujoco
        d = mujoco.MjData(m)
        q = robot.home()
        d.qpos[qpos] = q
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        mass = full[np.ix_(dofs, dofs)]
        gravity = d.qfrc_bias[dofs]
        want_m, want_g = robot.mass_matrix(q), robot.gravity(q)
        scale = max(1.0, float(np.abs(want_m).max()), float(np.abs(want_g).max()))
        return bool(
            np.abs(mass - want_m).max() <= _DYNAMICS_RTOL * scale
            and np.abs(gravity - want_g).max() <= _DYNAMICS_RTOL * scale
        )

    def _add_sensors(self, spec: Any, site: str) -> None:
        mujoco = self._mujoco
        names = [s.name for s in spec.sites]
        if site not in names:
            raise InvalidParameterError(
                "force_site", site, f"no such site in the MuJoCo model (its sites: {names})"
            )
        for kind, name in (("FORCE", "ctkit_site_force"), ("TORQUE", "ctkit_site_torque")):
            spec.add_sensor(
                type=getattr(mujoco.mjtSensor, f"mjSENS_{kind}"),
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                objname=site,
                name=name,
            )

    def _body(self, name: str, option: str) -> int:
        body = int(self._mujoco.mj_name2id(self.mj_model, self._mujoco.mjtObj.mjOBJ_BODY, name))
        if body < 0:
            names = [self.mj_model.body(b).name for b in range(self.mj_model.nbody)]
            raise InvalidParameterError(option, name, f"no such body (the bodies: {names})")
        return body

    def _map_joints(
        self, m: Any, robot: RobotModel, where: str
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """The qpos and dof addresses of the controller's joints, by name (see the module).

        Raises:
            RobotLoadError: a joint is missing or of another kind, or the base can move.
        """
        mujoco = self._mujoco
        model = robot.model
        hinge, slide, free = (
            int(mujoco.mjtJoint.mjJNT_HINGE),
            int(mujoco.mjtJoint.mjJNT_SLIDE),
            int(mujoco.mjtJoint.mjJNT_FREE),
        )
        names = [m.joint(j).name for j in range(m.njnt)]
        qpos = np.empty(robot.nq, dtype=np.intp)
        dofs = np.empty(robot.nv, dtype=np.intp)
        mapped: set[int] = set()
        for i in range(1, model.njoints):
            name = model.names[i]
            j = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name))
            if j < 0:
                raise RobotLoadError(
                    where,
                    f"joint {name!r} of the controller's model {robot.name!r} is not in the "
                    f"MuJoCo model (its joints: {names}); name the joints alike, or give the "
                    "controller's model of this file",
                )
            short = model.joints[i].shortname()
            kind = int(m.jnt_type[j])
            expected = (
                hinge
                if short.startswith("JointModelR") and model.joints[i].nq == 1
                else slide
                if short.startswith("JointModelP")
                else -1
            )
            if kind != expected:
                raise RobotLoadError(
                    where,
                    f"joint {name!r} is a {short} in the controller's model (nq = "
                    f"{model.joints[i].nq}) and a {mujoco.mjtJoint(kind).name} in MuJoCo's: the "
                    "MuJoCo plant maps revolute joints to hinges and prismatic ones to slides",
                )
            qpos[int(model.idx_qs[i])] = int(m.jnt_qposadr[j])
            dofs[int(model.idx_vs[i])] = int(m.jnt_dofadr[j])
            mapped.add(j)
        # the robot's base: the joints above its joints' bodies must all be the controller's
        bodies = {int(m.jnt_bodyid[j]) for j in mapped}
        above: set[int] = set()
        for body in bodies:
            parent = body
            while parent > 0:
                above.add(parent)
                parent = int(m.body_parentid[parent])
        for j in range(m.njnt):
            if j in mapped or int(m.jnt_bodyid[j]) not in above:
                continue
            body = m.body(int(m.jnt_bodyid[j])).name
            if int(m.jnt_type[j]) == free:
                raise RobotLoadError(
                    where,
                    f"joint {names[j]!r} of body {body!r} is a free joint moving the robot's base, "
                    f"and the controller's model {robot.name!r} has a fixed base: weld the base "
                    "(remove the <freejoint/>)",
                )
            raise RobotLoadError(
                where,
                f"joint {names[j]!r} of body {body!r} moves the robot's joints, and the "
                f"controller's model {robot.name!r} has no such joint: give a model with it, or "
                "remove it from the file",
            )
        return qpos, dofs

    # ------------------------------------------------------------------ runs
    @property
    def timestep(self) -> float:
        """MuJoCo's step h [s]."""
        return float(self.mj_model.opt.timestep)

    @property
    def integrator(self) -> str:
        """MuJoCo's integrator (``"Euler"``, ``"RK4"``, ``"implicit"``, ``"implicitfast"``)."""
        value = int(self.mj_model.opt.integrator)
        return next(
            name
            for name in _INTEGRATORS
            if int(getattr(self._mujoco.mjtIntegrator, f"mjINT_{name.upper()}")) == value
        )

    def new_data(self) -> Any:
        """A ``mujoco.MjData`` of :attr:`mj_model` at the model's defaults, for a new run.

        The last finished run's data, reset by ``mj_resetData`` (the state a new ``MjData``
        has), when it is of this model; else a new one. A new one allocates MuJoCo's arena
        (13 MB and ~0.8 ms for the Panda: 1.6 µs a step of a 0.5 s run), which a run of ctkit's
        loop pays before its first step. At most one is kept; a run gives its data back when
        its signals are taken (:meth:`MujocoRun.signals`, the end of its result).
        """
        m = self.mj_model
        try:
            model, data = self._spares.pop()  # (atomic: two runs never share one)
        except IndexError:
            return self._mujoco.MjData(m)
        if model is not m:
            return self._mujoco.MjData(m)
        self._mujoco.mj_resetData(m, data)
        return data

    def substeps(self, dt: float) -> int:
        """The MuJoCo steps n in a control period ``dt`` [s], dt = n h.

        Raises:
            InvalidParameterError: h > dt, or dt is not a whole number of steps (to 1e-9).
        """
        h = self.timestep
        if h > dt * (1.0 + 1e-12):
            raise InvalidParameterError(
                "timestep",
                h,
                f"MuJoCo's step is longer than the control period dt = {dt:g} s: the command "
                "would not be held over whole steps; give MujocoPlant(..., timestep=dt) or less",
            )
        n = round(dt / h)
        if abs(n * h - dt) > 1e-9 * dt:
            raise InvalidParameterError(
                "timestep",
                h,
                f"the control period dt = {dt:g} s is not a whole number of MuJoCo steps "
                f"(dt / h = {dt / h:.6g}): give a timestep of dt / n, such as {dt / max(n, 1):g} s",
            )
        return n

    def bind(
        self,
        options: RunOptions,
        dt: float,
        steps: int,
        load: DisturbanceFunction | None,
        q0: FloatArray,
        v0: FloatArray,
    ) -> tuple[EngineTerm, int]:
        """One run's MuJoCo state and its steps per period (see :meth:`EnginePlant.bind`).

        Raises:
            InvalidParameterError: an option of ctkit's plant (named, with MuJoCo's way), a
                state-dependent disturbance, or a period that is not whole steps.
        """
        default = RunOptions()
        refused = {
            "friction": "the MuJoCo model's damping and frictionloss are the friction",
            "joint_limits": "MuJoCo enforces the model's joint ranges",
            "actuator": "model drives in the MuJoCo file (armature, damping)",
            "contact": "contact is MuJoCo's: put the surface in the scene file",
            "terms": "ctkit's plant terms do not act on MuJoCo's plant",
            "integrator": "give MujocoPlant(..., integrator=...) (MuJoCo's own)",
            "plant_dt": "give MujocoPlant(..., timestep=...) (MuJoCo's step)",
        }
        for name, fix in refused.items():
            value = getattr(options, name)
            if value is not getattr(default, name) and value != getattr(default, name):
                raise InvalidParameterError(
                    name, value, f"does not apply to the MuJoCo plant: {fix}"
                )
        if load is not None:
            raise InvalidParameterError(
                "disturbance",
                load,
                "a state-dependent disturbance does not act on the MuJoCo plant (a constant one "
                "does): model it in the scene (a body, a contact) instead",
            )
        n = self.substeps(dt)
        return MujocoRun(self, steps, q0, v0), n

    def __repr__(self) -> str:
        where = self.source if self.source is not None else "generated MJCF"
        return f"MujocoPlant({self.robot.name!r}, {where}, {self.integrator}, h={self.timestep:g})"


class MujocoRun(EngineTerm):
    """One scenario's MuJoCo state (its ``MjData``), its stepper and its signal logs.

    Attributes:
        plant: the MuJoCo plant.
        data: the scenario's ``mujoco.MjData``.
        integrator: ``"mujoco:<integrator>"``.
        recorded: the samples whose signals are logged.
        force_sensor: the run itself (:meth:`measure_force`) when the plant has ``contacts=``
            pairs, else ``None``: the controller's ``context.force_sensor``.
    """

    def __init__(self, plant: MujocoPlant, steps: int, q0: FloatArray, v0: FloatArray) -> None:
        """A fresh ``MjData`` of ``plant`` at (q0, q̇0) and logs of ``steps`` samples."""
        mujoco = plant._mujoco
        self.plant = plant
        self._mujoco = mujoco
        self.data = plant.new_data()
        self._given_back = False
        self.data.qpos[plant.qpos_index] = q0
        self.data.qvel[plant.dof_index] = v0
        self.integrator = f"mujoco:{plant.integrator}"
        self.recorded = 0
        pairs = len(plant._pairs)
        self._forces: FloatArray | None = np.zeros((steps, pairs, 3)) if pairs else None
        self._points: FloatArray | None = np.zeros((steps, pairs, 3)) if pairs else None
        bodies = len(plant._free)
        self._poses: FloatArray | None = np.zeros((steps, bodies, 7)) if bodies else None
        self._site: FloatArray | None = np.zeros((steps, 6)) if plant.force_site else None
        self._rk4 = plant.integrator == "RK4"
        self.force_sensor = self if pairs else None
        self._dt = 0.0
        warning = mujoco.mjtWarning
        bad = sorted(
            int(w) for w in (warning.mjWARN_BADQPOS, warning.mjWARN_BADQVEL, warning.mjWARN_BADQACC)
        )
        if bad != list(range(bad[0], bad[0] + 3)):  # (MuJoCo's enum: three in a row)
            raise RuntimeError(f"MuJoCo's instability warnings are not contiguous: {bad}")
        self._bad = slice(bad[0], bad[0] + 3)

    @property
    def records(self) -> bool:
        """Whether the run logs signals."""
        return self._forces is not None or self._site is not None or self._poses is not None

    def _pair_contacts(self) -> tuple[FloatArray, FloatArray]:
        """Each contact pair (A, B)'s world-frame force on A from B and where it acts.

        From the data's last forward pass: F = Σ over the contacts i between the two bodies of
        ±frameᵢᵀ fᵢ (``mj_contactForce``'s fᵢ is on geom2 from geom1, in the contact frame, its
        first component the normal force f_n,i ≥ 0), and p = Σ f_n,i pᵢ / Σ f_n,i, NaN when
        Σ f_n,i = 0 (see the module).

        Returns:
            The forces ``(P, 3)`` [N] and the points ``(P, 3)`` [m].
        """
        mujoco, m, d = self._mujoco, self.plant.mj_model, self.data
        pairs = self.plant._pairs
        out = np.zeros((len(pairs), 3))
        moment = np.zeros((len(pairs), 3))
        weight = np.zeros(len(pairs))
        force = np.zeros(6)
        bodies = m.geom_bodyid
        for i in range(d.ncon):
            contact = d.contact[i]
            b1, b2 = int(bodies[contact.geom1]), int(bodies[contact.geom2])
            for p, (a, b) in enumerate(pairs):
                sign = 1.0 if (b2, b1) == (a, b) else -1.0 if (b1, b2) == (a, b) else 0.0
                if sign:
                    mujoco.mj_contactForce(m, d, i, force)
                    out[p] += sign * (contact.frame.reshape(3, 3).T @ force[:3])
                    normal = max(float(force[0]), 0.0)
                    weight[p] += normal
                    moment[p] += normal * contact.pos
        points = np.full((len(pairs), 3), np.nan)
        touching = weight > 0.0
        points[touching] = moment[touching] / weight[touching, None]
        return out, points

    def _record(self, k: int) -> None:
        """Log sample ``k``'s signals from the data's last forward pass."""
        if self._forces is not None and self._points is not None:
            self._forces[k], self._points[k] = self._pair_contacts()
        if self._poses is not None:
            free = self.plant._free
            self._poses[k, :, :3] = self.data.xpos[free]
            self._poses[k, :, 3:] = self.data.xquat[free]
        if self._site is not None:
            self._site[k] = self.data.sensordata[-6:]
        self.recorded = max(self.recorded, k + 1)

    def measure_force(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """The contact force on the robot at the current sample ``(3,)`` [N], world axes.

        The force sensor of :attr:`force_sensor` (the ``contacts=`` pairs' forces on their
        first bodies, summed): MuJoCo's ``mj_forward`` on the plant's true state at the sample
        (the data's: ``q`` and ``q̇``, the controller's view of the state, which a sensor model
        may have made noisy, do not change the physics), under the torque still held from the
        last period (at a sample the new command is not yet known). The forward pass changes no
        state MuJoCo integrates.
        """
        self._mujoco.mj_forward(self.plant.mj_model, self.data)
        return np.asarray(self._pair_contacts()[0].sum(axis=0))

    def stepper(self, dt: float, n_sub: int) -> Stepper:
        """MuJoCo's step over one period: write (q, q̇, τ), ``mj_step`` n times, read (q, q̇).

        The loops hand each period the state the last one returned: those arrays, unchanged,
        are what ``qpos`` and ``qvel`` already hold, so they are written only when they are other
        arrays (the first period, a batch's rows).
        """
        mujoco, m, d = self._mujoco, self.plant.mj_model, self.data
        qi: NDArray[np.intp] | slice = _as_slice(self.plant.qpos_index)
        di: NDArray[np.intp] | slice = _as_slice(self.plant.dof_index)
        qpos, qvel, applied = d.qpos, d.qvel, d.qfrc_applied
        # the instability warnings' counts (a view): only mj_step's checks raise them, and a
        # step that does ends the run, so each step compares them with their value now
        warnings = d.warning.number[self._bad]
        seen = warnings.tobytes()
        mj_step, mj_forward = mujoco.mj_step, mujoco.mj_forward
        self._dt = dt
        records, rk4 = self.records, self._rk4
        last_q: FloatArray | None = None  # the (q, q̇) the last period returned
        last_v: FloatArray | None = None
        read_q, read_v = _reader(qpos, qi), _reader(qvel, di)

        def step(
            t: float,
            q: FloatArray,
            v: FloatArray,
            x: FloatArray,
            tau: FloatArray,
            u: FloatArray | None = None,
        ) -> tuple[FloatArray, FloatArray, FloatArray]:
            nonlocal last_q, last_v
            if q is not last_q:
                qpos[qi] = q
            if v is not last_v:
                qvel[di] = v
            applied[di] = tau
            d.time = t
            if records:
                k = round(t / dt)
                if rk4:
                    mj_forward(m, d)
                    self._record(k)
                    mj_step(m, d, n_sub)
                else:  # Euler/implicit: the first step's forward pass is the sample's
                    mj_step(m, d)
                    self._record(k)
                    if n_sub > 1:
                        mj_step(m, d, n_sub - 1)
            else:
                mj_step(m, d, n_sub)
            if warnings.tobytes() != seen:
                last_q = last_v = None
                raise StateBoundError(
                    t + dt,
                    "MuJoCo found the state unstable (qpos, qvel or qacc not finite or beyond "
                    "1e10) and reset it; the run before is kept",
                )
            last_q, last_v = read_q(), read_v()
            return last_q, last_v, x

        return step

    def finish(self, count: int, u: FloatArray) -> None:
        """Log the signals of sample ``count − 1`` if no step did (the last sample's)."""
        if not self.records or count == 0 or self.recorded >= count:
            return
        mujoco, d = self._mujoco, self.data
        d.qfrc_applied[self.plant.dof_index] = u[count - 1]
        mujoco.mj_forward(self.plant.mj_model, d)
        self._record(count - 1)

    def signals(self, samples: Samples) -> dict[str, FloatArray]:
        """The run's signals (see the module).

        ``contact_force``/``contact_point`` ``(n, P, 3)`` [N, m], ``pose:<body>`` ``(n, 7)``,
        ``site_force``/``site_torque`` ``(n, 3)`` [N, N·m]. The end of the run: its ``MjData``
        goes back to the plant for the next run (:meth:`MujocoPlant.new_data`), once.
        """
        n = samples.t.size
        self.finish(n, samples.u)
        out: dict[str, FloatArray] = {}
        if self._forces is not None and self._points is not None:
            out["contact_force"] = self._forces[:n].copy()
            out["contact_point"] = self._points[:n].copy()
        if self._poses is not None:
            from ctkit.viewer.objects import POSE_SIGNAL  # (the viewer's name; loaded on use)

            for b, name in enumerate(self.plant.free_bodies):
                out[POSE_SIGNAL.format(body=name)] = self._poses[:n, b].copy()
        if self._site is not None:
            out["site_force"] = self._site[:n, :3].copy()
            out["site_torque"] = self._site[:n, 3:].copy()
        if not self._given_back and not self.plant._spares:  # (the run is over)
            self._given_back = True
            self.plant._spares.append((self.plant.mj_model, self.data))
        return out

    def kernel_support(self) -> str | None:
        """The compiled kernel has no MuJoCo."""
        return "the MuJoCo plant (ctkit.mujoco.MujocoPlant)"

    @classmethod
    def stack(cls, terms: Sequence[Term | None], batch: Batch) -> Term | None:
        """The batch's runs, one ``MjData`` per scenario, stepped row by row."""
        runs = [term for term in terms if isinstance(term, MujocoRun)]
        if len(runs) != len(terms):
            raise InvalidParameterError(
                "plants", batch.names, "every scenario of a batch needs a MuJoCo plant, or none"
            )
        return MujocoBatch(runs, batch.active)


def _as_slice(index: NDArray[np.intp]) -> NDArray[np.intp] | slice:
    """``index`` as a slice when it is a contiguous ascending run (faster to read and write)."""
    start = int(index[0]) if index.size else 0
    if np.array_equal(index, np.arange(start, start + index.size)):
        return slice(start, start + index.size)
    return index


def _reader(values: FloatArray, index: NDArray[np.intp] | slice) -> Callable[[], FloatArray]:
    """A function returning a copy of ``values[index]`` (of a view held, for a slice)."""
    if isinstance(index, slice):
        return values[index].copy
    return functools.partial(values.__getitem__, index)  # (an index array's read copies)


class MujocoBatch(EngineTerm):
    """A batch's MuJoCo runs: each active row stepped by its own run (``(B, nv)`` arrays)."""

    def __init__(self, runs: list[MujocoRun], active: NDArray[np.bool_]) -> None:
        """The scenarios' ``runs``; ``active`` is the batch's running rows (updated in place)."""
        self.runs = runs
        self.active = active
        self.integrator = runs[0].integrator
        self._pending: tuple[float, FloatArray, FloatArray] | None = None

    def stepper(self, dt: float, n_sub: int) -> Stepper:
        """Every running row's MuJoCo step; rows that MuJoCo finds unstable raise together."""
        steps = [run.stepper(dt, n_sub) for run in self.runs]
        active = self.active

        def step(
            t: float,
            q: FloatArray,
            v: FloatArray,
            x: FloatArray,
            tau: FloatArray,
            u: FloatArray | None = None,
        ) -> tuple[FloatArray, FloatArray, FloatArray]:
            pending = self._pending
            if pending is not None and pending[0] == t:  # the period again, without the failed
                self._pending = None
                return pending[1], pending[2], x
            q_next, v_next = q.copy(), v.copy()
            failed = np.zeros(active.shape, dtype=bool)
            reason = ""
            for b in np.flatnonzero(active):
                try:
                    q_next[b], v_next[b], _ = steps[b](t, q[b], v[b], x[b], tau[b])
                except StateBoundError as exc:
                    failed[b], reason = True, exc.reason
            if failed.any():
                self._pending = (t, q_next, v_next)
                raise StateBoundError(t + dt, reason, failed)
            return q_next, v_next, x

        return step

    def kernel_support(self) -> str | None:
        """The compiled kernel has no MuJoCo."""
        return "the MuJoCo plant (ctkit.mujoco.MujocoPlant)"
