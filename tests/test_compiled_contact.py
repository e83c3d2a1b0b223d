"""The contact plane and the force sensor in the compiled kernel, against the Python loop.

The contact is a plant term (:class:`~ctkit.sim.terms.ContactForce`) that the kernel computes
from the same description (kernel/src/contact.cpp): J_pᵀ F at every plant stage, F, δ and the
logged τ_D at the samples, and the force sensor's reading with its bias and seeded noise. numpy
forms the contact's small matrix and dot products by BLAS, the kernel by plain loops: the paths
agree to round-off (the state within 1e-12 relative, as tests/test_compiled.py holds them).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.controllers import ComputedTorque, DirectForceControl, JointImpedance
from ctkit.controllers.direct_force import direct_force_law_reason
from ctkit.controllers.impedance import joint_impedance_law_reason
from ctkit.exceptions import SimulationDivergedError, SimulationError
from ctkit.sensing import Sensors
from ctkit.sim import compiled
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.sim.terms import ContactForce
from ctkit.taskspace import ContactPlane
from ctkit.trajectory import SetPoint

STATUS = compiled.kernel_status()
needs_kernel = pytest.mark.skipif(
    not STATUS.available and os.environ.get("CTKIT_REQUIRE_KERNEL") != "1",
    reason=f"the compiled kernel is not available: {STATUS.reason}",
)
RTOL = 1e-12
FORCE_RTOL = 1e-10
"""The forces and the laws' signals: F = k δ turns the state's round-off (1e-16 m) into k × that
(2e-12 N on a plane of 2e4 N/m), and a force limit or the contact's switch on and off carries it
on: 1e-10 relative to the largest value."""


@pytest.fixture(scope="module")
def lab() -> ctkit.RobotModel:
    return ctkit.load_robot("planar2dof")


@pytest.fixture(scope="module")
def panda() -> ctkit.RobotModel:
    return ctkit.load_robot("panda")


@pytest.fixture(scope="module")
def kinova() -> ctkit.RobotModel:
    """A 6-DOF arm with three continuous joints: nq = 9 != nv = 6."""
    return ctkit.load_robot("kinova")


def both(plant: ctkit.RobotModel, make: Any, reference: Any, duration: float, **o: Any) -> Any:
    """The run (or its SimulationError) on the Python path and on the compiled one."""
    out: list[Any] = []
    for mode in ("python", "compiled"):
        with compiled.engine(mode):  # type: ignore[arg-type]
            try:
                out.append(ctkit.simulate(plant, make(), reference, duration, **o))
            except SimulationError as exc:
                out.append(exc)
    return out[0], out[1]


def close(x: np.ndarray, y: np.ndarray, name: str, rtol: float = RTOL) -> None:
    scale = max(1.0, float(np.abs(x).max(initial=0.0)))
    assert np.abs(x - y).max(initial=0.0) <= rtol * scale, name


def assert_same(
    a: ctkit.SimulationResult,
    b: ctkit.SimulationResult,
    rtol: float = RTOL,
    force_rtol: float = FORCE_RTOL,
) -> None:
    """The same samples, status and signals; the state and the contact's logs to round-off."""
    assert (a.status, a.message, len(a.t)) == (b.status, b.message, len(b.t))
    assert (a.engine, b.engine) == ("python", "compiled")
    for name in ("q", "v", "tau", "tau_cmd", "error", "disturbance"):
        close(getattr(a, name), getattr(b, name), name, rtol)
    assert a.signals.keys() == b.signals.keys() >= {"contact_force", "penetration"}
    for name in a.signals:
        close(a.signals[name], b.signals[name], name, force_rtol)


def lab_floor(lab: ctkit.RobotModel, friction: float = 0.0, offset: Any = (0, 0, 0)) -> Any:
    """The lab arm's tip pushed into a floor 2 cm above the set-point's tip (k = 1e4 N/m)."""
    q_d = np.array([-0.6, 0.9])
    z = lab.frame_pose(q_d).translation[2] + 0.02
    floor = ContactPlane([0, 0, z], [0, 0, 1], 1e4, 20.0, friction=friction, offset=offset)
    return q_d, floor


@needs_kernel
@pytest.mark.parametrize("integrator", ["rk4", "euler"])
def test_the_lab_arm_pressing_a_plane_runs_alike(lab: ctkit.RobotModel, integrator: str) -> None:
    q_d, floor = lab_floor(lab)
    a, b = both(
        lab,
        lambda: ComputedTorque(lab, 100, 20),
        SetPoint(q_d),
        0.3,
        q0=q_d + 0.01,
        contact=floor,
        integrator=integrator,
    )
    assert_same(a, b)
    force = b.signals["contact_force"]
    assert force[-1, 2] > 1.0  # (it presses: the plane pushes up)
    # δ and F as the plane computes them at the logged state
    reading = floor.attach(lab).read(b.q[-1], b.v[-1])[0]
    close(reading.force, force[-1], "F at the last sample")
    assert b.signals["penetration"][-1] == pytest.approx(reading.penetration, rel=1e-12)
    # the logged disturbance is −J_pᵀ F
    torque = floor.attach(lab).joint_torque(b.q[-1], b.v[-1])
    close(-torque, b.disturbance[-1], "τ_D")


@needs_kernel
def test_the_panda_pressing_a_table_with_friction_and_an_offset_point(
    panda: ctkit.RobotModel,
) -> None:
    home = panda.home()
    tip = panda.frame_pose(home).translation
    offset = (0.0, 0.02, 0.05)
    point = panda.frame_pose(home).act(np.array(offset))
    table = ContactPlane([0, 0, point[2] + 0.01], [0, 0, 1], 1e4, 30.0, friction=0.3, offset=offset)
    assert tip[2] != point[2]
    target = SetPoint(home + np.array([0.1, 0, 0, 0, 0, 0, 0]))  # (slides while it presses)
    for integrator in ("rk4", "euler"):
        a, b = both(
            panda,
            lambda: ComputedTorque(panda, 100, 20),
            target,
            0.2,
            q0=home,
            contact=table,
            integrator=integrator,
            torque_limit="file",
        )
        assert_same(a, b)
        assert np.abs(b.signals["contact_force"][:, :2]).max() > 0.1  # friction acts


@needs_kernel
def test_a_constant_disturbance_and_the_contact(lab: ctkit.RobotModel) -> None:
    q_d, floor = lab_floor(lab, friction=0.2, offset=(0.01, 0.0, 0.0))
    a, b = both(
        lab,
        lambda: ComputedTorque(lab, 100, 20),
        SetPoint(q_d),
        0.2,
        contact=floor,
        disturbance=[0.5, -0.3],
    )
    assert_same(a, b)
    torque = floor.attach(lab).joint_torque(b.q[3], b.v[3])
    close(np.array([0.5, -0.3]) - torque, b.disturbance[3], "τ_D = τ_D,const − J_pᵀ F")


@needs_kernel
def test_continuous_joints_press_alike(kinova: ctkit.RobotModel) -> None:
    q0 = kinova.integrate(kinova.home(), np.full(kinova.nv, 0.05))
    z = kinova.frame_pose(q0).translation[2]
    plane = ContactPlane([0, 0, z + 0.005], [0, 0, 1], 5e3, 20.0, friction=0.1)
    a, b = both(
        kinova,
        lambda: ComputedTorque(kinova, 100, 20),
        SetPoint(kinova.difference(kinova.neutral(), q0)),
        0.15,
        q0=q0,
        contact=plane,
    )
    assert_same(a, b)


@needs_kernel
def test_the_force_sensors_seeded_noise_and_bias(lab: ctkit.RobotModel) -> None:
    """The kernel reads the run's pre-drawn stream: force_measured = F + b_F + w_F, bit for bit."""
    q_d, floor = lab_floor(lab)
    sensors = Sensors(force_noise=[0.5, 0.0, 2.0], force_bias=[0.1, 0.0, -0.2], seed=7)
    a, b = both(
        lab,
        lambda: ComputedTorque(lab, 100, 20),
        SetPoint(q_d),
        0.2,
        contact=floor,
        sensors=sensors,
    )
    assert_same(a, b)
    measured, force = b.signals["force_measured"], b.signals["contact_force"]
    noise = measured - force - np.array([0.1, 0.0, -0.2])
    assert np.abs(noise[:, 0]).max() > 0.1
    assert not np.any(noise[:, 1])
    spec = build_spec(
        lab,
        ComputedTorque(lab, 100, 20),
        SetPoint(q_d),
        0.2,
        RunOptions(contact=floor, sensors=sensors),
    )
    assert spec.bench is not None
    close(spec.bench.channel("force"), noise, "w_F: the run's stream", rtol=1e-12)


@needs_kernel
def test_serial_batch_and_kernel_agree(lab: ctkit.RobotModel) -> None:
    q_d, _ = lab_floor(lab)
    planes = [lab_floor(lab, friction=mu)[1] for mu in (0.0, 0.3)]
    z = lab.frame_pose(q_d).translation[2]
    planes.append(ContactPlane([0, 0, z + 0.01], [0, 0.6, 0.8], 5e3, 10.0, friction=0.1))
    runs = []
    for plane in planes:
        with compiled.engine("python"):
            runs.append(
                ctkit.simulate(lab, ComputedTorque(lab, 100, 20), SetPoint(q_d), 0.2, contact=plane)
            )
    # simulate_batch shares its options: one plane per batch, several scenarios of it
    for plane, serial in zip(planes, runs, strict=True):
        for mode in ("python", "compiled"):
            with compiled.engine(mode):  # type: ignore[arg-type]
                results = ctkit.simulate_batch(
                    [lab, lab],
                    [ComputedTorque(lab, 100, 20), ComputedTorque(lab, 100, 20)],
                    SetPoint(q_d),
                    0.2,
                    contact=plane,
                    threads=2,
                )
            for result in results:
                assert result.engine == mode
                for name in ("q", "v", "tau", "disturbance"):
                    close(getattr(serial, name), getattr(result, name), f"{mode} {name}")
                for name in ("contact_force", "penetration"):
                    close(serial.signals[name], result.signals[name], f"{mode} {name}")


@needs_kernel
def test_divergence_in_contact_stops_alike(lab: ctkit.RobotModel) -> None:
    """A plane far too stiff for the step (k = 1e8 N/m), hit at speed, throws the arm off."""
    q_d, _ = lab_floor(lab)
    z = lab.frame_pose(q_d).translation[2] + 0.02
    stiff = ContactPlane([0, 0, z], [0, 0, 1], 1e8)
    a, b = both(
        lab,
        lambda: ComputedTorque(lab, 100, 20),
        SetPoint(q_d),
        0.3,
        q0=q_d + 0.05,
        v0=[-2.0, -2.0],
        contact=stiff,
        integrator="euler",
        max_state=100.0,
    )
    assert isinstance(a, SimulationDivergedError)
    assert isinstance(b, SimulationDivergedError)
    assert str(a) == str(b)
    assert 1 < len(b.result.t) < 301
    assert_same(a.result, b.result)


def test_the_contact_is_a_plant_term_the_kernel_takes(lab: ctkit.RobotModel) -> None:
    q_d, floor = lab_floor(lab)
    spec = build_spec(
        lab, ComputedTorque(lab, 100, 20), SetPoint(q_d), 0.1, RunOptions(contact=floor)
    )
    terms = [term for term in spec.terms if isinstance(term, ContactForce)]
    assert len(terms) == 1
    assert terms[0].kernel_support() is None
    assert compiled.unsupported_reason(spec) is None
    # a contact plus a user's disturbance function: the function stays in Python, named
    spec = build_spec(
        lab,
        ComputedTorque(lab, 100, 20),
        SetPoint(q_d),
        0.1,
        RunOptions(contact=floor),
        disturbance=lambda t, q, v: 0.1 * v,
    )
    reason = compiled.unsupported_reason(spec)
    assert reason is not None
    assert "function" in reason


@needs_kernel
def test_the_extension_checks_the_contact_inputs(lab: ctkit.RobotModel) -> None:
    from ctkit_kernel import _core

    q_d, floor = lab_floor(lab)
    spec = build_spec(
        lab, ComputedTorque(lab, 100, 20), SetPoint(q_d), 0.01, RunOptions(contact=floor)
    )
    spec.controller.prepare(spec.t, spec.context.reference, spec.context)
    spec.controller.reset(0.0, spec.q0, spec.v0)
    run = compiled.plan(compiled.select([spec]), [spec])
    assert run is not None
    scenario = run.scenarios[0]
    steps = spec.steps
    with pytest.raises(ValueError, match="contact force"):
        scenario.set_contact_logs(np.zeros((steps, 2)), np.zeros((steps, 1)), np.zeros((steps, 2)))
    with pytest.raises(ValueError, match="penetration"):
        scenario.set_contact_logs(np.zeros((steps, 3)), np.zeros((steps, 2)), np.zeros((steps, 2)))
    with pytest.raises(ValueError, match="contact torque"):
        scenario.set_contact_logs(np.zeros((steps, 3)), np.zeros((steps, 1)), np.zeros((steps, 3)))
    with pytest.raises(ValueError, match="force measured"):
        scenario.set_contact_logs(
            np.zeros((steps, 3)),
            np.zeros((steps, 1)),
            np.zeros((steps, 2)),
            np.zeros((steps + 1, 3)),
        )
    with pytest.raises(ValueError, match="force noise"):
        scenario.set_force_noise(np.zeros((steps, 2)))
    with pytest.raises(TypeError, match="contact force"):
        scenario.set_contact_logs(
            np.zeros((steps, 3), dtype=np.float32), np.zeros((steps, 1)), np.zeros((steps, 2))
        )
    # fields that do not fit: refused at run(), not read out of bounds
    fresh = _core.Scenario()
    compiled.fill_scenario(fresh, spec, spec.controller.law())
    compiled.KernelLogs(spec).bind(fresh)
    fresh.contact_frame = 10_000
    with pytest.raises(ValueError, match="contact_frame"):
        _core.run([fresh], steps, 1, None)
    fresh.contact_frame = 0
    fresh.contact_normal = np.zeros(2)
    with pytest.raises(ValueError, match="3 entries"):
        _core.run([fresh], steps, 1, None)
    fresh.contact_normal = np.array([0.0, 0.0, 1.0])
    fresh.set_contact_logs(None, None, None)
    with pytest.raises(ValueError, match="set_contact_logs"):
        _core.run([fresh], steps, 1, None)
    fresh.has_contact = False
    fresh.has_force_channel = True
    with pytest.raises(ValueError, match="has_contact is false"):
        _core.run([fresh], steps, 1, None)


# ---------------------------------------------------------------- the force-sensing laws


def panda_table(panda: ctkit.RobotModel, friction: float = 0.0) -> tuple[Any, ContactPlane]:
    """The Panda's hand at home on a table through its TCP (k = 2e4 N/m, d = 50 N·s/m)."""
    home = panda.home()
    z = panda.frame_pose(home).translation[2]
    return home, ContactPlane([0.0, 0.0, z], [0.0, 0.0, 1.0], 2e4, 50.0, friction=friction)


# (friction on the first three: its regularisation at the slip speed, a slope μ f_n / v_s of
# some 1e4 N·s/m, amplifies round-off by orders when the hand slides, held or slumping without
# gravity compensation: those run frictionless)
DIRECT = {
    "proportional": {},
    "integral": {"force_ki": 20.0, "force_kp": [1.0, 1.0, 2.0]},
    "limited": {"force_ki": 20.0, "force_limit": 12.0},
    "held": {
        "directions": (0, 0, 1),
        "hold_stiffness": 300.0,
        "hold_damping": [[30.0, 5.0, 0.0], [5.0, 30.0, 0.0], [0.0, 0.0, 30.0]],
        "force_ki": 10.0,
    },
    "no gravity": {"gravity": False, "damping": np.linspace(1.0, 0.2, 7)},
}


@needs_kernel
@pytest.mark.parametrize("options", list(DIRECT), ids=list(DIRECT))
def test_direct_force_control_on_the_panda_runs_alike(
    panda: ctkit.RobotModel, options: str
) -> None:
    home, table = panda_table(panda, friction=0.2 if options in list(DIRECT)[:3] else 0.0)
    gains: dict[str, Any] = {"damping": 1.0, **DIRECT[options]}
    for integrator in ("rk4", "euler"):
        a, b = both(
            panda,
            lambda: DirectForceControl(panda, [0.0, 0.0, -10.0], **gains),
            SetPoint(home),
            0.2,
            q0=home,
            contact=table,
            integrator=integrator,
        )
        assert_same(a, b)
        assert b.signals.keys() >= set(DirectForceControl.signal_names)
        assert b.signals["applied_force"][-1, 2] < -1.0  # (it presses down)
    if options != "proportional":
        assert np.any(b.signals["force_integral"][-1])


@needs_kernel
def test_direct_force_control_saturated_and_with_force_noise(panda: ctkit.RobotModel) -> None:
    home, table = panda_table(panda)
    sensors = Sensors(force_noise=0.5, force_bias=[0.0, 0.0, 0.3], seed=3)
    a, b = both(
        panda,
        lambda: DirectForceControl(panda, [0.0, 0.0, -10.0], force_ki=20.0, damping=1.0),
        SetPoint(home),
        0.2,
        q0=home,
        contact=table,
        sensors=sensors,
        torque_limit=3.0,
    )
    assert_same(a, b)
    assert np.any(b.tau != b.tau_cmd)  # (the limit acts: the integral freezes meanwhile)


@needs_kernel
def test_the_direct_force_controller_is_left_as_the_python_loop_leaves_it(
    panda: ctkit.RobotModel,
) -> None:
    home, table = panda_table(panda)
    left = []
    for mode in ("python", "compiled"):
        controller = DirectForceControl(panda, [0.0, 0.0, -10.0], force_ki=20.0, damping=1.0)
        with compiled.engine(mode):  # type: ignore[arg-type]
            ctkit.simulate(panda, controller, SetPoint(home), 0.05, q0=home, contact=table)
        left.append(controller)
    python, kernel = left
    close(python.integral, kernel.integral, "ξ")
    for name, value in python.signals().items():
        close(value, kernel.signals()[name], name)


@needs_kernel
@pytest.mark.parametrize("inertia", [None, 0.5, [[0.6, 0.1], [0.1, 0.4]]])
def test_joint_impedance_pressing_a_floor_runs_alike(lab: ctkit.RobotModel, inertia: Any) -> None:
    floor = ContactPlane([0.0, 0.0, -0.2], [0.0, 0.0, 1.0], 1e4, 20.0, friction=0.1)
    q_d = np.array([-0.6, 0.9])  # (the tip's set-point lies below the floor)
    for integrator in ("rk4", "euler"):
        a, b = both(
            lab,
            lambda: JointImpedance(lab, [150.0, 100.0], 30.0, inertia=inertia),
            SetPoint(q_d),
            0.3,
            contact=floor,
            integrator=integrator,
        )
        assert_same(a, b)
    external = b.signals["external_torque"]
    assert np.any(external) == (inertia is not None)


@needs_kernel
def test_joint_impedance_on_continuous_joints(kinova: ctkit.RobotModel) -> None:
    q0 = kinova.integrate(kinova.home(), np.full(kinova.nv, 0.05))
    z = kinova.frame_pose(q0).translation[2]
    plane = ContactPlane([0, 0, z + 0.005], [0, 0, 1], 5e3, 20.0)
    a, b = both(
        kinova,
        lambda: JointImpedance(kinova, 50.0, 10.0, inertia=2.0),
        SetPoint(kinova.difference(kinova.neutral(), q0)),
        0.1,
        q0=q0,
        contact=plane,
    )
    assert_same(a, b)


@needs_kernel
def test_a_batch_of_force_laws_matches_serial_runs(panda: ctkit.RobotModel) -> None:
    home, table = panda_table(panda)

    def controllers() -> list[Any]:
        return [
            DirectForceControl(panda, [0.0, 0.0, -10.0], damping=1.0),
            DirectForceControl(panda, [0.0, 0.0, -5.0], force_ki=20.0, damping=1.0),
            JointImpedance(panda, 100.0, 10.0, inertia=1.0),
        ]

    with compiled.engine("python"):
        serial = [
            ctkit.simulate(panda, c, SetPoint(home), 0.1, q0=home, contact=table)
            for c in controllers()
        ]
    for mode in ("python", "compiled"):
        with compiled.engine(mode):  # type: ignore[arg-type]
            batch = ctkit.simulate_batch(
                [panda] * 3,
                controllers(),
                SetPoint(home),
                0.1,
                q0s=[home] * 3,
                contact=table,
                threads=2,
            )
        for one, row in zip(serial, batch, strict=True):
            assert row.engine == mode
            for name in ("q", "v", "tau", "disturbance"):
                close(getattr(one, name), getattr(row, name), f"{mode} {name}")
            for name in one.signals:
                close(one.signals[name], row.signals[name], f"{mode} {name}")


def test_what_of_the_force_laws_stays_in_python_is_named(panda: ctkit.RobotModel) -> None:
    class Mine(DirectForceControl):
        pass

    plain = DirectForceControl(panda, [0.0, 0.0, -10.0])
    assert direct_force_law_reason(plain) is None
    assert "Mine is not one of the classes" in str(direct_force_law_reason(Mine(panda, [0, 0, -1])))
    replaced = DirectForceControl(panda, [0.0, 0.0, -10.0])
    replaced.compute = lambda t, q, v, ref: np.zeros(7)  # type: ignore[method-assign]
    assert "was replaced" in str(direct_force_law_reason(replaced))
    impedance = JointImpedance(panda, 100.0, 10.0)
    assert joint_impedance_law_reason(impedance) is None
    impedance.inertia = impedance.damping
    assert "changed after it was built" in str(joint_impedance_law_reason(impedance))


@needs_kernel
def test_the_extension_checks_the_force_laws_inputs(panda: ctkit.RobotModel) -> None:
    from ctkit_kernel import _core

    home, table = panda_table(panda)
    controller = DirectForceControl(panda, [0.0, 0.0, -10.0], damping=1.0)
    spec = build_spec(panda, controller, SetPoint(home), 0.01, RunOptions(contact=table), q0=home)
    controller.prepare(spec.t, spec.context.reference, spec.context)
    controller.reset(0.0, spec.q0, spec.v0)
    law = controller.law()
    s = _core.Scenario()
    compiled.fill_scenario(s, spec, law)
    compiled.KernelLogs(spec).bind(s)
    three, seven = np.ones(3), np.ones(7)
    with pytest.raises(ValueError, match="force_kp"):
        s.set_direct_force(np.ones(2), three, three, three, seven)
    with pytest.raises(ValueError, match="damping"):
        s.set_direct_force(three, three, three, three, np.ones((7, 6)))
    with pytest.raises(ValueError, match="applied force"):
        s.set_force_law_logs(np.zeros((spec.steps, 2)))
    with pytest.raises(ValueError, match="external torque"):
        s.set_force_law_logs(None, external=np.zeros((spec.steps, 3)))
    s.set_force_law_logs(None)
    with pytest.raises(ValueError, match="set_force_law_logs"):
        _core.run([s], spec.steps, 1, None)
    s.force_projector = np.eye(2)
    with pytest.raises(ValueError, match="3 x 3"):
        _core.run([s], spec.steps, 1, None)
    s.force_frame = -1
    with pytest.raises(ValueError, match="force_frame"):
        _core.run([s], spec.steps, 1, None)
    s.law = 21  # JointImpedance without its gains
    s.force_frame = 0
    with pytest.raises(ValueError, match="set_impedance"):
        _core.run([s], spec.steps, 1, None)


@needs_kernel
def test_substeps_and_sensing_under_the_force_laws(lab: ctkit.RobotModel) -> None:
    """The contact at every substep (plant_dt < dt); the laws read q~, v~ and the noisy F~."""
    floor = ContactPlane([0.0, 0.0, -0.2], [0.0, 0.0, 1.0], 1e4, 20.0, friction=0.1)
    q_d = np.array([-0.6, 0.9])
    sensors = Sensors(resolution=1e-4, velocity_noise=0.01, force_noise=0.3, seed=11)
    for make in (
        lambda: JointImpedance(lab, 150.0, 30.0, inertia=0.5),
        lambda: DirectForceControl(lab, [0.0, 0.0, -5.0], force_ki=10.0, damping=0.5),
    ):
        for integrator in ("rk4", "euler"):
            a, b = both(
                lab,
                make,
                SetPoint(q_d),
                0.15,
                q0=q_d,
                contact=floor,
                integrator=integrator,
                plant_dt=2.5e-4,
                sensors=sensors,
            )
            assert_same(a, b)
            assert "force_measured" in b.signals


@needs_kernel
@pytest.mark.parametrize("limit", [None, 12.0])
def test_direct_force_control_inside_a_joint_torque_loop_on_elastic_joints(
    panda: ctkit.RobotModel, limit: float | None
) -> None:
    """The notes' force control on SEA arms (examples/panda_direct_force.py's design): the torque
    loop realises the force law's τ_d, and the integral advances only when the loop realised the
    law's own command (the τ_d it hands back), as in the Python loop."""
    from ctkit.actuators import SeriesElasticActuator
    from ctkit.controllers import JointTorqueLoop
    from ctkit.gains import torque_loop_gains

    home, table = panda_table(panda)
    spring, motor = np.full(7, 1e4), np.array([0.5, 0.5, 0.3, 0.3, 0.2, 0.2, 0.2])
    actuator = SeriesElasticActuator(spring, 0.0, motor, 0.0, start="static")
    loop_gains = torque_loop_gains(spring, motor, np.sqrt(5.0 * spring / motor), 0.7)

    def make() -> Any:
        inner = DirectForceControl(
            panda, [0.0, 0.0, -10.0], force_ki=20.0, damping=10.0, force_limit=limit
        )
        return JointTorqueLoop(inner, actuator, loop_gains.gain, loop_gains.derivative)

    for integrator in ("rk4", "euler"):
        a, b = both(
            panda, make, SetPoint(home), 0.3, q0=home, contact=table, actuator=actuator,
            integrator=integrator,
        )  # fmt: skip
        # the torque loop's gain and the springs amplify the round-off of the springs' matrix
        # product (tests/test_compiled_torque_loop.py): 2e-12 of τ measured
        assert_same(a, b, rtol=1e-10, force_rtol=1e-9)
        assert b.signals["applied_force"][-1, 2] < -1.0  # (it presses down)
        assert np.any(b.signals["force_integral"][-1])
