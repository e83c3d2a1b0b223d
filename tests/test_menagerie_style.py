"""A Menagerie-style MJCF loads and simulates like MuJoCo, end to end.

The files are laid out as MuJoCo Menagerie lays them out: a ``scene.xml`` with a floor that
``<include>``s the robot file; the robot file has default classes (damping, armature,
frictionloss, actuator gear and force range), a root body with its own ``pos`` and ``quat`` (a
tilted mount), two top-level arms, sites, and ``<general>`` motor actuators with ``gear`` and
``forcerange``. ctkit loads the scene with :func:`ctkit.load_robot` (MuJoCo compiles it), and
one computed-torque controller on ctkit's model closes the loop twice:

* on ctkit's plant with the file's physics (``friction="file"``, the default;
  ``torque_limit="file"``: the actuators' limits), RK4 at 1 ms;
* on MuJoCo's plant of the same scene, RK4 at 1 ms, the command going in **through MuJoCo's own
  actuators** (``ctrl = τ / gear``, MuJoCo clamps the force to ``forcerange``) and held over the
  period, contacts off (free space: the arms never reach the floor), joint ranges as MuJoCo
  enforces them (the reference stays inside).

The reference slides every joint forward all along (never at rest), so MuJoCo's friction-loss
constraint force sits at its bound F_c as ctkit's regularised Coulomb force does outside its band
|q̇| < v_s: both plants integrate the same ODE, and the runs agree to round-off (accumulated over
1000 RK4 steps). The amplitude is chosen so that one joint saturates at its force range for a
while: the saturation is the file's on both sides.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _references import Sliding

import ctkit
from ctkit.controllers import ComputedTorque

mujoco = pytest.importorskip("mujoco")

ROBOT = """
<mujoco model="twin">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="twin">
      <joint axis="0 1 0" damping="0.4" armature="0.02" frictionloss="0.15" range="-3 3"/>
      <general gaintype="fixed" biastype="none" gear="40" ctrlrange="-1 1" forcerange="-0.5 0.5"/>
      <default class="wrist">
        <joint damping="0.1" armature="0.005" frictionloss="0.05"/>
        <general gear="10"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="left_mount" pos="0 0.4 0.8" quat="0.9238795 0 0.3826834 0" childclass="twin">
      <body name="left_upper">
        <joint name="left_shoulder" axis="0 0 1"/>
        <inertial pos="0.1 0 0" mass="1.2" diaginertia="0.004 0.01 0.01"/>
        <body name="left_fore" pos="0.3 0 0">
          <joint name="left_elbow"/>
          <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.03"/>
          <body name="left_hand" pos="0.25 0 0">
            <joint name="left_wrist" class="wrist"/>
            <inertial pos="0.05 0 0.01" mass="0.3" diaginertia="0.0005 0.001 0.001"/>
            <site name="left_attachment_site" pos="0.1 0 0"/>
          </body>
        </body>
      </body>
    </body>
    <body name="right_mount" pos="0 -0.4 0.8" quat="0.7071068 0.7071068 0 0" childclass="twin">
      <body name="right_upper">
        <joint name="right_shoulder" axis="0 0 1"/>
        <inertial pos="0.1 0 0" mass="1.0" diaginertia="0.004 0.01 0.01"/>
        <body name="right_fore" pos="0.3 0 0">
          <joint name="right_elbow"/>
          <inertial pos="0.12 0 0" mass="0.8" diaginertia="0.002 0.006 0.006"/>
          <body name="right_hand" pos="0.25 0 0">
            <joint name="right_wrist" class="wrist"/>
            <inertial pos="0.05 0 0" mass="0.25" diaginertia="0.0004 0.001 0.001"/>
            <site name="right_attachment_site" pos="0.1 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general class="twin" name="a_left_shoulder" joint="left_shoulder"/>
    <general class="twin" name="a_left_elbow" joint="left_elbow"/>
    <general class="wrist" name="a_left_wrist" joint="left_wrist"/>
    <general class="twin" name="a_right_shoulder" joint="right_shoulder"/>
    <general class="twin" name="a_right_elbow" joint="right_elbow" forcerange="-0.0175 0.0175"/>
    <general class="wrist" name="a_right_wrist" joint="right_wrist"/>
  </actuator>
</mujoco>
"""
SCENE = """
<mujoco model="twin scene">
  <include file="twin.xml"/>
  <option timestep="0.001"/>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="2 2 0.05"/>
  </worldbody>
</mujoco>
"""
DT = 1e-3
DURATION = 1.0


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("menagerie_style")
    (folder / "twin.xml").write_text(ROBOT)
    (folder / "scene.xml").write_text(SCENE)
    return folder / "scene.xml"


@pytest.fixture(scope="module")
def twin(scene: Path) -> ctkit.RobotModel:
    with warnings.catch_warnings():  # (the loader's notes on geom-inferred inertia)
        warnings.simplefilter("ignore")
        return ctkit.load_robot(str(scene), locked_joints=())


def mujoco_model(scene: Path) -> Any:
    m = mujoco.MjModel.from_xml_path(str(scene))
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.timestep = DT
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return m


def by_name(m: Any, names: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MuJoCo's qpos/dof addresses and the actuator of each of ctkit's joints, by name."""
    qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in names])
    dadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in names])
    act = np.array([m.actuator(f"a_{n}").id for n in names])
    return qadr, dadr, act


def test_the_scene_loads_whole_with_its_physics(scene: Path, twin: ctkit.RobotModel) -> None:
    """Both arms through the include, in the file's order, with the class defaults' numbers."""
    m = mujoco_model(scene)
    assert twin.joint_names == [m.joint(j).name for j in range(m.njnt)]
    _, dadr, act = by_name(m, twin.joint_names)
    assert np.array_equal(twin.model.damping, m.dof_damping[dadr])
    assert np.array_equal(twin.model.armature, m.dof_armature[dadr])
    assert np.array_equal(twin.model.friction, m.dof_frictionloss[dadr])
    gear = m.actuator_gear[act, 0]
    assert np.allclose(twin.model.effortLimit, gear * m.actuator_forcerange[act, 1])
    assert np.allclose(twin.model.effortLimit, [20.0, 20.0, 5.0, 20.0, 0.7, 5.0])
    chains = twin.describe().chains
    assert [chain.name for chain in chains] == ["left_shoulder", "right_shoulder"]


def test_the_tilted_mounts_pose_and_gravity_agree_with_mujoco(
    scene: Path, twin: ctkit.RobotModel
) -> None:
    """Root poses kept: site positions, M(q) and g(q) as MuJoCo's at random configurations."""
    m = mujoco_model(scene)
    d = mujoco.MjData(m)
    qadr, dadr, _ = by_name(m, twin.joint_names)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = rng.uniform(-2.5, 2.5, twin.nq)
        d.qpos[qadr] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        assert np.abs(twin.mass_matrix(q) - full[np.ix_(dadr, dadr)]).max() < 1e-12
        assert np.abs(twin.gravity(q) - d.qfrc_bias[dadr]).max() < 1e-12
        for side in ("left", "right"):
            site = f"{side}_attachment_site"
            assert np.abs(twin.frame_pose(q, site).translation - d.site(site).xpos).max() < 1e-12


def test_the_scene_simulates_like_mujoco(scene: Path, twin: ctkit.RobotModel) -> None:
    """One CT controller, ctkit's plant with the file's physics vs MuJoCo's through its motors."""
    q0 = np.array([0.3, -0.5, 0.4, -0.2, 0.6, -0.3])
    reference = Sliding(q0, np.full(6, 0.8), 0.15, np.pi)
    v0 = reference.sample(0.0).v

    def controller() -> ComputedTorque:
        return ComputedTorque(twin, 400.0, 40.0)

    ours = ctkit.simulate(
        twin, controller(), reference, DURATION, dt=DT, v0=v0, q0=q0, torque_limit="file"
    )
    assert ours.status == "completed"
    assert ours.v.min() > 0.1  # every joint slides all along: outside the Coulomb band
    saturated = np.abs(np.abs(ours.tau) - twin.model.effortLimit) < 1e-12
    assert saturated.any()  # (the file's force range bites: the same clamp on both sides)

    m = mujoco_model(scene)
    d = mujoco.MjData(m)
    qadr, dadr, act = by_name(m, twin.joint_names)
    gear = m.actuator_gear[act, 0]
    law = controller()
    spec_t = ours.t
    sample = reference.sample(spec_t)
    from ctkit.sim.spec import RunOptions, build_spec  # the controller prepared as simulate does

    spec = build_spec(twin, law, reference, DURATION, RunOptions(dt=DT))
    law.prepare(spec.context.t, spec.context.reference, spec.context)
    d.qpos[qadr] = q0
    d.qvel[dadr] = v0
    law.reset(0.0, q0.copy(), v0.copy())
    theirs = np.empty_like(ours.q)
    for k, t in enumerate(spec_t):
        q, v = d.qpos[qadr].copy(), d.qvel[dadr].copy()
        theirs[k] = q
        ref = type(spec.context.reference)(sample.q[k], sample.v[k], sample.a[k])
        tau = law.compute(float(t), q, v, ref)
        law.advance(DT, tau)
        d.ctrl[act] = tau / gear  # MuJoCo clamps the force (gain · ctrl) to forcerange
        mujoco.mj_step(m, d)
    # the same ODE on both sides, RK4 at the same step: round-off over 1000 steps
    assert np.abs(ours.q - theirs).max() < 1e-9
    rigid = ctkit.simulate(
        twin,
        controller(),
        reference,
        DURATION,
        dt=DT,
        v0=v0,
        q0=q0,
        torque_limit="file",
        friction=None,
    )
    assert np.abs(rigid.q - theirs).max() > 1e-3  # the file's damping and friction matter
