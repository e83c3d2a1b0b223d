"""The robot file's physics in the plant: damping, Coulomb friction, armature, limits, gravcomp.

MuJoCo is the oracle for an MJCF file: the same computed-torque controller (on ctkit's model of
the file) closes the loop on ctkit's plant (``friction="file"``, the default) and on MuJoCo's,
both integrated by RK4 at the same step with the torque held over each control period (through
``qfrc_applied``; the motors' ``ctrl`` stay zero and the joints are unlimited). Damping and
armature are the same explicit ODE on both sides, so the runs agree to round-off. MuJoCo's
friction loss is a (soft) constraint and ctkit's Coulomb friction a regularised force
(:mod:`ctkit.sim.friction`): they agree to round-off while no joint's velocity is inside ctkit's
band |q̇| < v_s, and differ by what each does in the stick phase of a velocity reversal otherwise
(measured below). Closed forms on one joint check the law itself: the creep under a load below
F_c, the acceleration above it, the viscous decay.
"""

from __future__ import annotations

import pickle
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from _references import Sliding

import ctkit
from ctkit.controllers import ComputedTorque, Controller
from ctkit.exceptions import InvalidParameterError
from ctkit.sim import compiled
from ctkit.sim.friction import JointFriction, effective_inertia
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import JointSample, SetPoint, Sinusoid
from ctkit.trajectory.joint import JointReference

mujoco = pytest.importorskip("mujoco")

ARM = """
<mujoco model="arm3">
  <compiler angle="radian"/>
  <option timestep="0.001" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="link1">
      <joint name="j1" type="hinge" axis="0 0 1" damping="0.5" armature="0.02"
             frictionloss="{f1}"/>
      <inertial pos="0.1 0 0" mass="1.5" diaginertia="0.01 0.02 0.02"/>
      <body name="link2" pos="0.2 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" damping="0.3" armature="0.01"
               frictionloss="{f2}"/>
        <inertial pos="0.15 0 0.01" mass="1.0" diaginertia="0.005 0.01 0.01"/>
        <body name="link3" pos="0.3 0 0" gravcomp="{gravcomp}">
          <joint name="j3" type="hinge" axis="0 1 0" damping="0.1" armature="0.005"
                 frictionloss="{f3}"/>
          <inertial pos="0.1 0 0" mass="0.5" diaginertia="0.002 0.004 0.004"/>
          <site name="tip" pos="0.2 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="m1" joint="j1" gear="50" ctrlrange="-1 1" ctrllimited="true"/>
    <motor name="m2" joint="j2" gear="30" forcerange="-25 25" forcelimited="true"/>
    <motor name="m3" joint="j3" gear="10" ctrlrange="-1 1" ctrllimited="true"/>
  </actuator>
</mujoco>
"""
FRICTIONLOSS = (0.3, 0.2, 0.1)
Q_HOME = np.array([0.2, -0.4, 0.6])
DT = 1e-3


def arm_xml(frictionloss: tuple[float, float, float] = FRICTIONLOSS, gravcomp: float = 0.0) -> str:
    f1, f2, f3 = frictionloss
    return ARM.format(f1=f1, f2=f2, f3=f3, gravcomp=gravcomp)


def load(tmp_path: Path, xml: str) -> ctkit.RobotModel:
    path = tmp_path / "arm3.xml"
    path.write_text(xml)
    with warnings.catch_warnings():  # (the loader's end-effector notes: not checked here)
        warnings.simplefilter("ignore")
        return ctkit.load_robot(str(path))


def mujoco_run(
    xml: str,
    robot: ctkit.RobotModel,
    controller: Controller,
    reference: JointReference,
    duration: float,
    v0: np.ndarray | None = None,
    n_sub: int = 1,
) -> np.ndarray:
    """The same controller on MuJoCo's plant (RK4, ``n_sub`` steps per DT, the torque held)."""
    m = mujoco.MjModel.from_xml_string(xml)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.timestep = DT / n_sub
    d = mujoco.MjData(m)
    spec = build_spec(robot, controller, reference, duration, RunOptions(dt=DT))
    controller.prepare(spec.context.t, spec.context.reference, spec.context)
    d.qpos[:] = spec.q0
    d.qvel[:] = 0.0 if v0 is None else v0
    controller.reset(0.0, d.qpos.copy(), d.qvel.copy())
    q = np.empty((spec.steps, 3))
    for k, t in enumerate(spec.t):
        q[k] = d.qpos
        ref = JointSample(spec.q_ref[k], spec.v_ref[k], spec.a_ref[k])
        tau = controller.compute(float(t), d.qpos.copy(), d.qvel.copy(), ref)
        controller.advance(DT, tau)
        d.qfrc_applied[:] = tau
        for _ in range(n_sub):
            mujoco.mj_step(m, d)
    return q


def test_the_file_numbers_reach_the_model(tmp_path: Path) -> None:
    """Damping, friction loss and armature as the MJCF states them; M (with armature) as MuJoCo."""
    robot = load(tmp_path, arm_xml())
    model = robot.model
    assert np.allclose(model.damping, [0.5, 0.3, 0.1])
    assert np.allclose(model.friction, FRICTIONLOSS)
    assert np.allclose(model.armature, [0.02, 0.01, 0.005])
    m = mujoco.MjModel.from_xml_string(arm_xml())
    d = mujoco.MjData(m)
    d.qpos[:] = Q_HOME
    mujoco.mj_forward(m, d)
    full = np.zeros((3, 3))
    mujoco.mj_fullM(m, d, full)
    assert np.abs(full - robot.mass_matrix(Q_HOME)).max() < 1e-12


def ct(robot: ctkit.RobotModel) -> ComputedTorque:
    return ComputedTorque(robot, 100.0, 20.0)


def test_damping_and_armature_agree_with_mujoco_to_round_off(tmp_path: Path) -> None:
    """No friction loss: the file's damping is the same explicit term in both RK4 integrations."""
    xml = arm_xml((0.0, 0.0, 0.0))
    robot = load(tmp_path, xml)
    reference = Sinusoid(0.2, np.pi, offset=Q_HOME, dof=3)
    ours = ctkit.simulate(robot, ct(robot), reference, 1.0, dt=DT)
    theirs = mujoco_run(xml, robot, ct(robot), reference, 1.0)
    assert np.abs(ours.q - theirs).max() < 1e-12  # (measured: 0, bit for bit)
    # the damping matters: the rigid plant is centiradians away from both
    rigid = ctkit.simulate(robot, ct(robot), reference, 1.0, dt=DT, friction=None)
    assert np.abs(rigid.q - theirs).max() > 1e-4


def test_friction_loss_on_a_trajectory_that_never_rests_agrees_with_mujoco(
    tmp_path: Path,
) -> None:
    """Every joint slides forward all along (q̇ >= 0.29 rad/s > v_s): Coulomb is ±F_c on both."""
    xml = arm_xml()
    robot = load(tmp_path, xml)
    reference = Sliding(Q_HOME, 0.6, 0.1, np.pi)
    v0 = reference.sample(0.0).v
    ours = ctkit.simulate(robot, ct(robot), reference, 1.0, dt=DT, v0=v0)
    theirs = mujoco_run(xml, robot, ct(robot), reference, 1.0, v0=v0)
    assert ours.v.min() > 0.2  # (never inside the band: v_s < 0.01 rad/s here)
    # sliding, MuJoCo's friction-loss constraint force sits at its bound F_c: the same ODE
    assert np.abs(ours.q - theirs).max() < 1e-12  # (measured: 1.1e-16)
    frictionless = mujoco_run(arm_xml((0.0, 0.0, 0.0)), robot, ct(robot), reference, 1.0, v0=v0)
    assert np.abs(frictionless - theirs).max() > 1e-4  # (the friction loss matters)


def test_friction_loss_through_velocity_reversals_is_bounded(tmp_path: Path) -> None:
    """A sinusoid reverses every joint once a second: there the two friction laws differ.

    Inside ctkit's band (|q̇| < v_s, 0.8–11 mrad/s here) the Coulomb force is F_c q̇/v_s; MuJoCo's
    friction loss is a soft constraint (its ``solref`` time constant, 20 ms by default) that also
    lets a joint creep while it sticks. The two differ by at most F_c over the stick phase of each
    reversal, a few milliseconds: F_c t² / (2 m) ~ 0.1 · (0.01 s)² / (2 · 0.014 kg·m²) ≈ 4e-4 rad
    on the lightest joint. Measured: 2.5e-4 rad at a 1 ms step, 2.5–4.8e-4 rad with 2–8 substeps
    (the gap does not shrink with v_s: both laws have their own stick-phase dynamics), against
    5.3e-2 rad when the friction loss is left out.
    """
    xml = arm_xml()
    robot = load(tmp_path, xml)
    reference = Sinusoid(0.2, np.pi, offset=Q_HOME, dof=3)
    ours = ctkit.simulate(robot, ct(robot), reference, 1.0, dt=DT)
    theirs = mujoco_run(xml, robot, ct(robot), reference, 1.0)
    gap = np.abs(ours.q - theirs).max()
    viscous_only = JointFriction(np.array(robot.model.damping))
    no_coulomb = ctkit.simulate(robot, ct(robot), reference, 1.0, dt=DT, friction=viscous_only)
    assert gap < 1e-3
    assert np.abs(no_coulomb.q - theirs).max() > 50 * gap


# ---------------------------------------------------------------------- one joint, closed forms

INERTIA = 0.5  # [kg·m²] about the vertical axis: no gravity torque


def rotor(damping: float, coulomb: float) -> ctkit.RobotModel:
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    body = pin.Inertia(1.0, np.zeros(3), np.diag([0.1, 0.1, INERTIA]))
    model.appendBodyToJoint(joint, body, pin.SE3.Identity())
    model.addBodyFrame("link1", joint, pin.SE3.Identity(), 0)
    model.damping[:] = damping
    model.friction[:] = coulomb
    return ctkit.RobotModel(model, name="rotor")


class Hold(Controller):
    """τ = 0 (the load comes in as the disturbance, τ_net = −τ_D)."""

    nv = 1

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        return np.zeros(1)


@pytest.mark.parametrize("integrator", ["euler", "rk4", "adaptive"])
def test_a_load_below_coulomb_creeps_at_the_predicted_velocity(integrator: str) -> None:
    """τ = 0.4 N·m < F_c = 1 N·m, B = 0.2: q̇ → τ / (B + F_c/v_s), the creep of the band."""
    plant = rotor(0.2, 1.0)
    friction, _ = JointFriction(0.2, 1.0).bind(plant, DT)
    creep = float(friction.creep_velocity(0.4)[0])
    assert creep == pytest.approx(0.4 / (0.2 + 1.0 / float(friction.velocity_scale[0])))
    assert float(friction.velocity_scale[0]) == pytest.approx(DT * 1.0 / INERTIA)  # h F_c / m
    result = ctkit.simulate(
        plant, Hold(), SetPoint([0.0]), 0.05, disturbance=-0.4, integrator=integrator
    )
    assert result.v[-1, 0] == pytest.approx(creep, rel=1e-9)
    assert 0 < creep < float(friction.velocity_scale[0])  # (a creep, inside the band)


def test_the_creep_is_the_size_of_mujocos_own_under_its_default_solref() -> None:
    """Neither law holds a joint under a load below F_c: MuJoCo's soft friction-loss constraint
    creeps too. One joint, τ = 0.5 and 0.9 N·m against F_c = 1 N·m, 1 s at 1 ms steps: measured
    1.00/1.06 and 1.80/1.90 mrad/s (ctkit/MuJoCo), within 10 %."""
    xml = """<mujoco><option timestep="0.001" gravity="0 0 0" integrator="RK4"/><worldbody>
      <body name="b"><joint name="j" type="hinge" axis="0 0 1" frictionloss="1" damping="0.2"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.3 0.3 0.5"/></body></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    for tau in (0.5, 0.9):
        mujoco.mj_resetData(m, d)
        d.qfrc_applied[:] = tau
        for _ in range(1000):
            mujoco.mj_step(m, d)
        ours = ctkit.simulate(rotor(0.2, 1.0), Hold(), SetPoint([0.0]), 1.0, disturbance=-tau)
        assert 0.0 < ours.q[-1, 0] < 2e-3  # (a creep of millirads, not a slide)
        assert ours.v[-1, 0] == pytest.approx(float(d.qvel[0]), rel=0.1)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_a_load_above_coulomb_accelerates_as_exact_coulomb(integrator: str) -> None:
    """τ = 3 N·m > F_c = 1 N·m from q̇0 = 0.5 > v_s: I q̈ = τ − F_c − B q̇, an exponential."""
    tau, coulomb, damping = 3.0, 1.0, 0.4
    plant = rotor(damping, coulomb)
    result = ctkit.simulate(
        plant, Hold(), SetPoint([0.0]), 1.0, disturbance=-tau, v0=[0.5], integrator=integrator
    )
    final = (tau - coulomb) / damping
    if integrator == "euler":  # its exact recursion: v ← v + h (τ − F_c − B v) / I
        steps = np.arange(len(result.t))
        exact = final + (0.5 - final) * (1.0 - DT * damping / INERTIA) ** steps
    else:
        exact = final + (0.5 - final) * np.exp(-damping * result.t / INERTIA)
    assert np.abs(result.v[:, 0] - exact).max() < 1e-12 * final


def test_viscous_friction_decays_at_b_over_i() -> None:
    """No Coulomb part: q̇(t) = q̇0 e^(−B t / I), to RK4's accuracy."""
    plant = rotor(0.3, 0.0)
    result = ctkit.simulate(plant, Hold(), SetPoint([0.0]), 1.0, v0=[1.0])
    assert np.abs(result.v[:, 0] - np.exp(-0.3 * result.t / INERTIA)).max() < 1e-12


# ---------------------------------------------------------------------- the option's forms


def test_a_file_without_friction_runs_exactly_as_before(lab: ctkit.RobotModel) -> None:
    """planar2dof has no damping or friction: "file" is the frictionless plant, bit for bit."""
    reference = Sinusoid(0.3, np.pi, dof=2)
    default = ctkit.simulate(lab, ComputedTorque(lab, 100, 20), reference, 0.5)
    none = ctkit.simulate(lab, ComputedTorque(lab, 100, 20), reference, 0.5, friction=None)
    assert np.array_equal(default.q, none.q)
    assert (
        build_spec(lab, ComputedTorque(lab, 100, 20), reference, 0.5, RunOptions()).friction is None
    )


def test_file_damping_alone_is_the_viscous_option_bit_for_bit(panda: ctkit.RobotModel) -> None:
    """The Panda's damping 0.003: the default equals friction=model.damping given by hand."""
    reference = Sinusoid(0.1, np.pi, offset=panda.home(), dof=7)
    by_hand = np.array(panda.model.damping)
    for integrator in ("euler", "rk4"):
        default = ctkit.simulate(
            panda, ComputedTorque(panda, 100, 20), reference, 0.3, integrator=integrator
        )
        given = ctkit.simulate(
            panda,
            ComputedTorque(panda, 100, 20),
            reference,
            0.3,
            integrator=integrator,
            friction=by_hand,
        )
        assert np.array_equal(default.q, given.q)
        assert default.engine == "compiled" or not compiled.kernel_status().available


def test_the_option_refuses_what_it_cannot_read(lab: ctkit.RobotModel) -> None:
    reference = SetPoint([0.0, 0.0])
    for bad, match in (
        ("urdf", 'expected "file"'),
        (-1.0, ">= 0"),
        (JointFriction(0.0, [1.0, 2.0, 3.0]), r"\(2,\)"),
    ):
        with pytest.raises(ctkit.CtkitError, match=match):
            ctkit.simulate(lab, ComputedTorque(lab, 100, 20), reference, 0.1, friction=bad)
    with pytest.raises(InvalidParameterError, match=">= 0"):
        JointFriction(0.0, -1.0)
    with pytest.raises(InvalidParameterError, match="> 0"):
        JointFriction(0.0, 1.0, velocity_scale=0.0)


def test_stiff_file_damping_takes_substeps_instead_of_diverging() -> None:
    """B/m = 1e4 /s at a 1 ms step would be far outside RK4's region: h is cut to 0.5 m/B."""
    plant = rotor(5000.0 * INERTIA * 2, 0.0)  # B/m = 1e4 /s
    spec = build_spec(plant, Hold(), SetPoint([0.0]), 0.1, RunOptions())
    assert spec.n_sub == 20  # h B / m = 1e-3 / 20 * 1e4 = 0.5
    result = ctkit.simulate(plant, Hold(), SetPoint([0.0]), 0.01, v0=[1.0])
    assert np.abs(result.v[:, 0] - np.exp(-1e4 * result.t)).max() < 1e-3


def test_torque_limit_file_is_the_effort_limit_and_urdf_its_alias(panda: ctkit.RobotModel) -> None:
    reference = Sinusoid(0.5, 4 * np.pi, offset=panda.home(), dof=7)
    runs = [
        ctkit.simulate(panda, ComputedTorque(panda, 900, 60), reference, 0.2, torque_limit=limit)
        for limit in ("file", "urdf", np.array(panda.model.effortLimit))
    ]
    assert np.array_equal(runs[0].torque_limit, np.array(panda.model.effortLimit))
    assert np.array_equal(runs[0].q, runs[1].q)
    assert np.array_equal(runs[0].q, runs[2].q)
    assert np.any(runs[0].tau != runs[0].tau_cmd)  # (really saturated)


# ---------------------------------------------------------------------- serial and batch


def test_a_batch_of_plants_with_their_own_file_friction_matches_serial_runs() -> None:
    """Each scenario's own damping and Coulomb friction, stacked (B, nv): serial = batch."""
    plants = [rotor(0.2, 1.0), rotor(0.0, 0.0), rotor(0.5, 0.3), rotor(0.1, 0.0)]
    reference = Sinusoid(0.3, np.pi, dof=1)
    options: dict[str, Any] = {"dt": 2e-3, "plant_dt": 1e-3}
    for mode in ("python", "compiled"):
        if mode == "compiled" and not compiled.kernel_status().available:
            continue
        with compiled.engine(mode):  # type: ignore[arg-type]
            batch = ctkit.simulate_batch(
                plants, [ComputedTorque(p, 100, 20) for p in plants], reference, 0.5, **options
            )
        for plant, result in zip(plants, batch, strict=True):
            with compiled.engine("python"):
                alone = ctkit.simulate(
                    plant, ComputedTorque(plant, 100, 20), reference, 0.5, **options
                )
            assert np.abs(alone.q - result.q).max() < 1e-12, mode
    # (the friction really differs between the scenarios)
    assert np.abs(batch[0].q - batch[1].q).max() > 1e-4


# ---------------------------------------------------------------------- gravity compensation


def gravcomp_model(robot: ctkit.RobotModel, fraction: dict[int, float]) -> pin.Model:
    """The model of the compensated fractions γ of each joint's body (others 0)."""
    model = robot.model.copy()
    for joint in range(1, model.njoints):
        body = model.inertias[joint]
        g = fraction.get(joint, 0.0)
        model.inertias[joint] = pin.Inertia(body.mass * g, body.lever, body.inertia * g)
    return model


def test_gravcomp_agrees_with_mujoco(tmp_path: Path) -> None:
    """link3 compensated by half (MJCF gravcomp="0.5"): a free swing as MuJoCo's."""
    xml = arm_xml((0.0, 0.0, 0.0), gravcomp=0.5)
    base = load(tmp_path, xml)
    robot = ctkit.RobotModel(
        base.model,
        name="arm3",
        ee_frame=base.ee_frame,
        gravcomp_model=gravcomp_model(base, {3: 0.5}),
    )
    reference = Sinusoid(0.2, np.pi, offset=Q_HOME, dof=3)
    ours = ctkit.simulate(robot, ct(base), reference, 0.5, dt=DT)
    theirs = mujoco_run(xml, base, ct(base), reference, 0.5)
    assert ours.engine == "compiled"  # (the kernel compensates gravity: MuJoCo's oracle holds it)
    assert np.abs(ours.q - theirs).max() < 1e-10
    # the loader reads the file's gravcomp itself: the loaded robot runs as MuJoCo's too
    assert base.gravcomp_model is not None
    loaded = ctkit.simulate(base, ct(base), reference, 0.5, dt=DT)
    assert np.abs(loaded.q - theirs).max() < 1e-10
    rigid = ctkit.RobotModel(base.model, name="arm3", ee_frame=base.ee_frame)
    without = ctkit.simulate(rigid, ct(base), reference, 0.5, dt=DT)
    assert np.abs(without.q - theirs).max() > 1e-4


@pytest.mark.parametrize("integrator", ["euler", "rk4", "adaptive"])
def test_full_gravcomp_is_weightlessness(lab: ctkit.RobotModel, integrator: str) -> None:
    """Every body compensated whole: the arm released at rest stays where it is, in a batch too."""
    robot = ctkit.RobotModel(
        lab.model, name="floating", gravcomp_model=gravcomp_model(lab, {1: 1.0, 2: 1.0})
    )
    q0 = [0.7, -0.3]
    alone = ctkit.simulate(robot, Hold2(), SetPoint(q0), 0.2, q0=q0, integrator=integrator)
    assert np.abs(alone.q - q0).max() < 1e-12
    batch = ctkit.simulate_batch(
        [robot, lab], [Hold2(), Hold2()], SetPoint(q0), 0.2, q0s=[q0, q0], integrator=integrator
    )
    assert np.abs(batch[0].q - q0).max() < 1e-12
    assert np.abs(batch[1].q - q0).max() > 0.05  # (the other scenario falls)
    runs = []
    for mode in ("python", "compiled"):  # (the kernel compensates gravity too: the same run)
        with compiled.engine(mode):
            runs.append(ctkit.simulate(robot, ComputedTorque(lab, 100, 20), SetPoint(q0), 0.1))
    assert [run.engine for run in runs] == ["python", "compiled"]
    assert np.array_equal(runs[0].q, runs[1].q)


class Hold2(Hold):
    nv = 2

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        return np.zeros(2)


def test_the_gravcomp_model_goes_with_the_model(lab: ctkit.RobotModel) -> None:
    """Variants, actuated models and pickles keep it; a model of other joints is refused."""
    gc = gravcomp_model(lab, {2: 1.0})
    robot = ctkit.RobotModel(lab.model, name="gc", gravcomp_model=gc)
    q = np.array([0.3, 0.4])
    expected = pin.computeGeneralizedGravity(gc, gc.createData(), q)
    for variant in (
        robot.with_payload(0.2),
        robot.scaled(1.1),
        robot.perturbed(0.1, seed=1),
        pickle.loads(pickle.dumps(robot)),
        ctkit.actuators.actuated_model(robot, ctkit.actuators.GearedDrive(1e-4, 0.0, 10.0)),
    ):
        model = variant.gravcomp_model
        assert model is not None
        assert np.array_equal(pin.computeGeneralizedGravity(model, model.createData(), q), expected)
    with pytest.raises(InvalidParameterError, match="gravcomp_model"):
        ctkit.RobotModel(lab.model, name="bad", gravcomp_model=pin.buildSampleModelManipulator())


def test_effective_inertia_is_the_inverse_of_the_inverse_mass_diagonal(
    lab: ctkit.RobotModel,
) -> None:
    inverse = np.linalg.inv(lab.mass_matrix(lab.home()))
    assert np.allclose(effective_inertia(lab) * np.diag(inverse), 1.0)


def test_a_drives_damping_adds_to_the_files(panda: ctkit.RobotModel) -> None:
    """B = the file's damping + N² B_m; the Coulomb part is the file's, v_s on the actuated M."""
    drive = ctkit.actuators.GearedDrive(1e-5, 1e-4, 50.0)  # N² B_m = 0.25 N·m·s/rad
    model = panda.model.copy()
    model.friction[:] = 0.4
    plant = ctkit.RobotModel(model, name="panda")
    options = RunOptions(actuator=drive)
    spec = build_spec(plant, ComputedTorque(panda, 100, 20), SetPoint(panda.home()), 0.1, options)
    assert spec.friction is not None
    assert np.allclose(spec.friction.viscous, np.asarray(panda.model.damping) + 0.25)
    assert np.array_equal(spec.friction.coulomb, np.full(7, 0.4))
    inertia = effective_inertia(spec.plant)  # (with N² J_m = 0.025 kg·m² on the diagonal)
    assert np.allclose(spec.friction.velocity_scale, DT / spec.n_sub * 0.4 / inertia)
    assert np.all(inertia > effective_inertia(plant))


class DoubledFriction(JointFriction):
    """A friction law of the user's: twice JointFriction's (2 (B q̇ + F_c sat) exactly)."""

    def resisting(self, v: np.ndarray) -> np.ndarray:
        return np.asarray(2.0 * super().resisting(v))


def test_a_friction_law_of_ones_own_is_integrated_not_ignored(lab: ctkit.RobotModel) -> None:
    """A subclass keeps its law through binding and stacking (and runs in Python)."""
    reference = Sinusoid(0.3, np.pi, dof=2)
    mine = DoubledFriction(0.1, 0.5, velocity_scale=0.05)
    same = JointFriction(0.2, 1.0, velocity_scale=0.05)
    runs = [
        ctkit.simulate(lab, ComputedTorque(lab, 100, 20), reference, 0.5, friction=f)
        for f in (mine, same)
    ]
    assert runs[0].engine == "python"
    assert np.array_equal(runs[0].q, runs[1].q)
    batch = ctkit.simulate_batch(
        lab, [ComputedTorque(lab, 100, 20) for _ in range(2)], reference, 0.5, friction=mine
    )
    assert np.abs(batch[0].q - runs[0].q).max() < 1e-12
