"""MuJoCo as the plant of ctkit's loops (ctkit.mujoco.MujocoPlant), against ctkit's own plant.

Cross-engine tolerance. With RK4 at the same step h on both sides, the torque held over each
period, the same M(q) (armature included), g(q) and damping, both engines integrate the same ODE
with the same scheme: the only difference is round-off in the dynamics (ABA against MuJoCo's
CRB and LDLᵀ), a relative ε ≈ 1e-15 per evaluation. Under the stable closed CT loop these do not
grow faster than linearly, so over N = T/h steps they stay below N ε max|x| ≈ 1e3 · 1e-15 · 1 =
1e-12; the tests hold 1e-10 rad (100× that), far below any modelling effect (a missing damping
is 1e-3 rad). MuJoCo's Euler is semi-implicit like ctkit's but its damping is implicit,
v⁺ = v + h (M + h D)⁻¹ f: the two differ by h² M⁻¹ D M⁻¹ f per step, so by O(h) over a fixed
time — the tests hold that order (halving h halves the difference).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from _references import Sliding

import ctkit
from ctkit.controllers import ComputedTorque
from ctkit.exceptions import InvalidParameterError, RobotLoadError, SimulationDivergedError
from ctkit.sim import compiled
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import SetPoint, Sinusoid

mujoco = pytest.importorskip("mujoco")
from ctkit.mujoco import MujocoPlant, robot_mjcf  # noqa: E402

TOL_RK4 = 1e-10  # [rad], derived in the module docstring

LINKS = """
    <body name="link1" pos="0 0 0.5">
      <joint name="j1" type="hinge" axis="0 0 1" damping="0.5" armature="0.02"/>
      <inertial pos="0.1 0 0" mass="1.5" diaginertia="0.01 0.02 0.02"/>
      <body name="link2" pos="0.2 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" damping="0.3" armature="0.01"/>
        <inertial pos="0.15 0 0.01" mass="1.0" diaginertia="0.005 0.01 0.01"/>
        <body name="link3" pos="0.3 0 0">
          <joint name="j3" type="hinge" axis="0 1 0" damping="0.1" armature="0.005"/>
          <inertial pos="0.1 0 0" mass="0.5" diaginertia="0.002 0.004 0.004"/>
          <site name="tip" pos="0.2 0 0"/>
        </body>
      </body>
    </body>
"""
HEAD = '<mujoco model="lab3"><compiler angle="radian"/><option timestep="0.001"/><worldbody>'
ACTUATORS = """<actuator><position name="servo1" joint="j1" kp="500"/>
<motor name="m2" joint="j2" gear="30"/></actuator>"""
BOX = """<geom name="floor" type="plane" size="2 2 0.1" pos="0 0 0"/>
    <body name="box" pos="1 1 0.1"><freejoint name="box_free"/>
      <geom type="box" size="0.1 0.1 0.1" mass="2"/></body>"""
Q0 = np.array([0.2, -0.4, 0.6])


def arm_file(
    tmp_path: Path, name: str = "lab3.xml", extra: str = "", links: str = LINKS, actuators=ACTUATORS
) -> Path:
    path = tmp_path / name
    path.write_text(f"{HEAD}{extra}{links}</worldbody>{actuators}</mujoco>")
    return path


def quiet_load(path: Path | str) -> ctkit.RobotModel:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return ctkit.load_robot(str(path))


@pytest.fixture(scope="module")
def lab(tmp_path_factory: pytest.TempPathFactory) -> tuple[ctkit.RobotModel, Path]:
    path = arm_file(tmp_path_factory.mktemp("lab"))
    return quiet_load(path), path


@pytest.fixture(scope="module")
def panda() -> ctkit.RobotModel:
    return ctkit.load_robot("panda")


def track(plant: ctkit.RobotModel | MujocoPlant, robot: ctkit.RobotModel, **options: object):
    reference = Sinusoid(0.3, 2.0, offset=robot.home() if robot.nv == 7 else Q0)
    start = (robot.home() if robot.nv == 7 else Q0) + 0.05
    return ctkit.simulate(
        plant, ComputedTorque(robot, 100.0, 20.0), reference, 0.5, q0=start, **options
    )


def test_the_lab_arm_file_on_both_engines_agrees_to_round_off(lab) -> None:
    robot, path = lab
    plant = MujocoPlant(robot, integrator="RK4")
    assert plant.origin == "file"
    assert plant.source == str(path)
    ours, theirs = track(robot, robot), track(plant, robot)
    assert theirs.integrator == "mujoco:RK4"
    assert theirs.engine == "python"
    assert np.abs(ours.q - theirs.q).max() < TOL_RK4
    assert np.abs(ours.v - theirs.v).max() < 100 * TOL_RK4
    # the file's damping matters at this size: without it on ctkit's side they differ
    frictionless = track(robot, robot, friction=None)
    assert np.abs(frictionless.q - theirs.q).max() > 1e4 * TOL_RK4


def test_the_panda_as_generated_mjcf_agrees_to_round_off(panda) -> None:
    plant = MujocoPlant(panda)  # loaded from URDF: MJCF generated from the Pinocchio model
    assert plant.origin == "generated"
    assert plant.integrator == "RK4"
    ours, theirs = track(panda, panda), track(plant, panda)
    assert np.abs(ours.q - theirs.q).max() < TOL_RK4
    assert np.abs(ours.tau - theirs.tau).max() < 1e6 * TOL_RK4


def test_mujocos_implicit_damping_differs_at_first_order_in_the_step(lab) -> None:
    robot, _ = lab
    gaps = []
    for h in (1e-3, 5e-4):
        theirs = track(MujocoPlant(robot, integrator="Euler", timestep=h), robot, dt=h)
        ours = track(robot, robot, dt=h, plant_dt=h, integrator="euler")
        gaps.append(np.abs(ours.q - theirs.q).max())
    assert 1e-9 < gaps[1] < gaps[0]
    assert 1.7 < gaps[0] / gaps[1] < 2.3  # O(h)


def test_the_files_actuators_do_not_act_the_command_is_the_joint_torque(lab) -> None:
    robot, path = lab
    plant = MujocoPlant(path, robot, integrator="RK4")  # (the file's own is Euler, the default)
    assert plant.mj_model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
    # the position servo on j1 (kp = 500) would pull it towards 0: ctkit's plant has no servo
    assert np.abs(track(plant, robot).q - track(robot, robot).q).max() < TOL_RK4


def test_a_batch_is_its_serial_runs_bit_for_bit(lab) -> None:
    robot, _ = lab
    plant = MujocoPlant(robot)
    reference = Sinusoid(0.3, 2.0, offset=Q0)
    starts = [Q0, Q0 + 0.1]
    batch = ctkit.simulate_batch(
        plant,
        [ComputedTorque(robot, 100.0, 20.0), ComputedTorque(robot, 50.0, 14.0)],
        reference,
        0.3,
        q0s=starts,
    )
    for b, (kp, kd) in enumerate([(100.0, 20.0), (50.0, 14.0)]):
        serial = ctkit.simulate(plant, ComputedTorque(robot, kp, kd), reference, 0.3, q0=starts[b])
        assert np.array_equal(batch[b].q, serial.q)
        assert np.array_equal(batch[b].tau, serial.tau)


def test_joints_are_mapped_by_name_in_a_scene_that_reorders_qpos(lab, tmp_path: Path) -> None:
    robot, _ = lab
    scene = arm_file(tmp_path, "scene.xml", extra=BOX)  # the box's free joint comes first
    plant = MujocoPlant(scene, robot, integrator="RK4")
    assert plant.qpos_index.tolist() == [7, 8, 9]
    assert plant.dof_index.tolist() == [6, 7, 8]
    ours, theirs = track(robot, robot), track(plant, robot)
    assert np.abs(ours.q - theirs.q).max() < TOL_RK4 * 10  # the box rests far away


def test_contact_force_and_the_site_sensor_are_logged_per_sample(lab, tmp_path: Path) -> None:
    robot, _ = lab
    scene = arm_file(tmp_path, "scene.xml", extra=BOX)
    plant = MujocoPlant(
        scene, robot, integrator="Euler", contacts=[("box", "world")], force_site="tip"
    )
    result = ctkit.simulate(plant, ComputedTorque(robot, 100.0, 20.0), SetPoint(Q0), 0.3, q0=Q0)
    force = result.signals["contact_force"]
    assert force.shape == (result.t.size, 1, 3)
    # the box at rest on the floor: the floor holds its weight m g (2 kg)
    assert np.allclose(force[-50:, 0], [0.0, 0.0, 2.0 * 9.81], atol=1e-3)
    # the last link held still: the parent carries its weight, 0.5 kg · g
    site = result.signals["site_force"]
    assert site.shape == (result.t.size, 3)
    assert np.allclose(np.linalg.norm(site[-50:], axis=1), 0.5 * 9.81, rtol=1e-6)


def test_a_joint_missing_from_the_mujoco_model_is_refused_naming_it(lab, tmp_path) -> None:
    robot, _ = lab
    renamed = arm_file(
        tmp_path, "renamed.xml", links=LINKS.replace('name="j2"', 'name="elbow"'), actuators=""
    )
    with pytest.raises(RobotLoadError, match=r"joint 'j2'.*not in the MuJoCo model"):
        MujocoPlant(renamed, robot)


def test_a_free_base_is_refused_for_a_fixed_base_controller(lab, tmp_path) -> None:
    robot, _ = lab
    floating = LINKS.replace(
        '<body name="link1" pos="0 0 0.5">',
        '<body name="base"><freejoint/>'
        '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
        '<body name="link1" pos="0 0 0.5">',
    ).replace("    </body>\n", "    </body></body>\n", 1)
    path = tmp_path / "floating.xml"
    path.write_text(f"{HEAD}{floating}</worldbody></mujoco>")
    with pytest.raises(RobotLoadError, match="free joint moving the robot's base"):
        MujocoPlant(path, robot)


def test_a_timestep_longer_than_the_period_or_not_dividing_it_is_refused(lab) -> None:
    robot, _ = lab
    reference = SetPoint(Q0)
    with pytest.raises(InvalidParameterError, match="longer than the control period"):
        ctkit.simulate(
            MujocoPlant(robot, timestep=2e-3), ComputedTorque(robot, 1, 1), reference, 0.1
        )
    with pytest.raises(InvalidParameterError, match="not a whole number"):
        ctkit.simulate(
            MujocoPlant(robot, timestep=3e-4), ComputedTorque(robot, 1, 1), reference, 0.1
        )
    # dt = 4 h: four MuJoCo steps per period
    spec = build_spec(
        MujocoPlant(robot, timestep=2.5e-4),
        ComputedTorque(robot, 1, 1),
        reference,
        0.1,
        RunOptions(),
    )
    assert spec.n_sub == 4
    assert compiled.unsupported_reason(spec) == ("the MuJoCo plant (ctkit.mujoco.MujocoPlant)")


@pytest.mark.parametrize(
    ("option", "value"),
    [("friction", 0.1), ("joint_limits", "urdf"), ("integrator", "euler"), ("plant_dt", 1e-4)],
)
def test_the_options_of_ctkits_plant_are_refused_naming_mujocos_way(lab, option, value) -> None:
    robot, _ = lab
    with pytest.raises(InvalidParameterError, match=f"{option} = .*does not apply"):
        ctkit.simulate(
            MujocoPlant(robot), ComputedTorque(robot, 1, 1), SetPoint(Q0), 0.1, **{option: value}
        )


def test_a_diverging_run_keeps_its_samples_until_mujoco_resets(lab) -> None:
    robot, _ = lab
    # CT at kp = 4e4 sampled every 10 ms: |1 − kp dt²| > 1, the sampled loop is unstable
    plant = MujocoPlant(robot, timestep=1e-2)
    with pytest.raises(SimulationDivergedError) as caught:
        ctkit.simulate(
            plant,
            ComputedTorque(robot, 4e4, 10.0),
            SetPoint(Q0),
            5.0,
            dt=1e-2,
            q0=Q0 + 0.01,
            max_state=1e300,
        )
    result = caught.value.result
    assert result is not None
    assert result.status == "diverged"
    assert 2 < result.t.size < 501
    assert np.all(np.isfinite(result.q))
    assert "MuJoCo found the state unstable" in str(caught.value)


def test_the_mjcf_export_is_the_models_dynamics(panda) -> None:
    m = mujoco.MjModel.from_xml_string(robot_mjcf(panda))
    d = mujoco.MjData(m)
    q = panda.home() + 0.3
    d.qpos[:] = q
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    assert np.allclose(full, panda.mass_matrix(q), atol=1e-12)
    assert np.allclose(d.qfrc_bias, panda.gravity(q), atol=1e-10)


def test_a_diverging_scenario_stops_alone_and_the_others_stay_their_serial_runs(lab) -> None:
    robot, _ = lab
    plant = MujocoPlant(robot, timestep=1e-2)
    options = {"dt": 1e-2, "q0s": [Q0 + 0.01, Q0 + 0.01], "max_state": 1e300}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        stable, unstable = ctkit.simulate_batch(
            plant,
            [ComputedTorque(robot, 100.0, 20.0), ComputedTorque(robot, 4e4, 10.0)],
            SetPoint(Q0),
            2.0,
            **options,
        )
    assert unstable.status == "diverged"
    assert stable.status == "completed"
    alone = ctkit.simulate(
        plant, ComputedTorque(robot, 100.0, 20.0), SetPoint(Q0), 2.0, dt=1e-2, q0=Q0 + 0.01
    )
    assert np.array_equal(stable.q, alone.q)


def test_the_lab_arms_point_masses_need_a_floor_that_keeps_the_dynamics() -> None:
    arm = ctkit.load_robot("planar2dof")  # URDF point masses: no rotational inertia
    with pytest.raises(RobotLoadError, match=r"joint 'joint1'.*min_inertia"):
        MujocoPlant(arm)
    plant = MujocoPlant(arm, min_inertia=1e-12)  # M changes by 1e-12 of its 1 kg·m² entries
    reference = Sinusoid(0.3, 2.0, offset=[0.2, 0.5])
    ours = ctkit.simulate(arm, ComputedTorque(arm, 100.0, 20.0), reference, 0.5)
    theirs = ctkit.simulate(plant, ComputedTorque(arm, 100.0, 20.0), reference, 0.5)
    assert np.abs(ours.q - theirs.q).max() < TOL_RK4


class Sensing(ComputedTorque):
    """Computed torque that reads the run's force sensor at every sample."""

    def prepare(self, t, reference, context) -> None:  # type: ignore[no-untyped-def]
        super().prepare(t, reference, context)
        self.sensor = context.force_sensor
        self.readings: list[np.ndarray] = []

    def compute(self, t, q, v, reference):  # type: ignore[no-untyped-def]
        self.readings.append(self.sensor.measure_force(q, v))
        return super().compute(t, q, v, reference)


def test_the_controller_reads_mujocos_contact_force_without_changing_the_run(
    lab, tmp_path: Path
) -> None:
    robot, _ = lab
    scene = arm_file(tmp_path, "scene.xml", extra=BOX)
    plant = MujocoPlant(scene, robot, integrator="Euler", contacts=[("box", "world")])
    law = Sensing(robot, 100.0, 20.0)
    sensed = ctkit.simulate(plant, law, SetPoint(Q0), 0.3, q0=Q0)
    plain = ctkit.simulate(plant, ComputedTorque(robot, 100.0, 20.0), SetPoint(Q0), 0.3, q0=Q0)
    assert np.array_equal(sensed.q, plain.q)  # the sensor's forward passes change nothing
    readings = np.array(law.readings)
    assert readings.shape == (sensed.t.size, 3)
    assert np.allclose(readings[-50:], [0.0, 0.0, 2.0 * 9.81], atol=1e-3)
    assert np.allclose(readings, sensed.signals["contact_force"][:, 0], atol=1e-6)


def test_friction_loss_while_every_joint_slides_agrees_to_round_off(tmp_path: Path) -> None:
    """MuJoCo's friction-loss constraint sits at its bound F_c while joints slide: ±F_c on both."""
    links = LINKS
    for joint, loss in (("j1", 0.3), ("j2", 0.2), ("j3", 0.1)):
        links = links.replace(f'name="{joint}"', f'name="{joint}" frictionloss="{loss}"')
    path = arm_file(tmp_path, "lossy.xml", links=links, actuators="")
    robot = quiet_load(path)
    plant = MujocoPlant(robot, integrator="RK4")
    assert plant.origin == "file"
    reference = Sliding(Q0, 0.6, 0.1, np.pi)  # every joint moves forward all along
    v0 = reference.sample(0.0).v
    ours = ctkit.simulate(robot, ComputedTorque(robot, 100.0, 20.0), reference, 0.5, v0=v0)
    theirs = ctkit.simulate(plant, ComputedTorque(robot, 100.0, 20.0), reference, 0.5, v0=v0)
    assert ours.v.min() > 0.2  # (never inside ctkit's Coulomb band |q̇| < v_s)
    assert np.abs(ours.q - theirs.q).max() < TOL_RK4
    lossless = ctkit.simulate(
        MujocoPlant(quiet_load(arm_file(tmp_path)), integrator="RK4"),
        ComputedTorque(robot, 100.0, 20.0),
        reference,
        0.5,
        v0=v0,
    )
    assert np.abs(lossless.q - theirs.q).max() > 1e4 * TOL_RK4  # (the friction loss matters)
