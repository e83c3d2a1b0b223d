"""RobotModel: Pinocchio's dynamics against closed forms, finite differences and invariants."""

from __future__ import annotations

import pickle

import numpy as np
import pinocchio as pin
import pytest

import ctkit
from ctkit import FrameNotFoundError, RobotModel, ShapeError

G = 9.81
ROBOTS = ctkit.list_robots()


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> RobotModel:
    return ctkit.load_robot(request.param)


def lab_closed_form(q, v, m1=1.0, m2=1.0, a1=1.0, a2=1.0):
    """M, v(q, q̇) and g of the lab report, section 1.1."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M = np.array(
        [
            [a1**2 * (m1 + m2) + a2**2 * m2 + 2 * a1 * a2 * m2 * c2, a2 * m2 * (a2 + a1 * c2)],
            [a2 * m2 * (a2 + a1 * c2), a2**2 * m2],
        ]
    )
    coriolis = np.array(
        [-a1 * a2 * m2 * v[1] * s2 * (2 * v[0] + v[1]), a1 * a2 * m2 * v[0] ** 2 * s2]
    )
    g = np.array(
        [
            G * m2 * (a2 * np.cos(q[0] + q[1]) + a1 * np.cos(q[0])) + a1 * G * m1 * np.cos(q[0]),
            a2 * G * m2 * np.cos(q[0] + q[1]),
        ]
    )
    return M, coriolis, g


def random_state(robot: RobotModel, seed: int):
    rng = np.random.default_rng(seed)
    return (
        robot.random_configuration(rng),
        rng.standard_normal(robot.nv),
        rng.standard_normal(robot.nv),
    )


@pytest.mark.parametrize("seed", range(10))
def test_lab_arm_matches_the_lab_reports_closed_form(lab: RobotModel, seed: int) -> None:
    q, v, a = random_state(lab, seed)
    M, coriolis, g = lab_closed_form(q, v)
    np.testing.assert_allclose(lab.mass_matrix(q), M, atol=1e-12)
    np.testing.assert_allclose(lab.gravity(q), g, atol=1e-12)
    np.testing.assert_allclose(lab.nonlinear_effects(q, v), coriolis + g, atol=1e-12)
    np.testing.assert_allclose(lab.coriolis_matrix(q, v) @ v, coriolis, atol=1e-12)
    np.testing.assert_allclose(lab.inverse_dynamics(q, v, a), M @ a + coriolis + g, atol=1e-12)
    np.testing.assert_allclose(lab.forward_dynamics(q, v, M @ a + coriolis + g), a, atol=1e-10)


def test_lab_arm_kinematics_and_jacobian_match_the_closed_form(lab: RobotModel) -> None:
    q = np.array([0.4, -1.1])
    pose = lab.frame_pose(q)
    x = np.cos(q[0]) + np.cos(q.sum())
    z = np.sin(q[0]) + np.sin(q.sum())
    np.testing.assert_allclose(pose.translation, [x, 0.0, z], atol=1e-12)
    J = lab.frame_jacobian(q)
    J_planar = np.array(
        [
            [-np.sin(q.sum()) - np.sin(q[0]), -np.sin(q.sum())],
            [np.cos(q.sum()) + np.cos(q[0]), np.cos(q.sum())],
        ]
    )
    np.testing.assert_allclose(J[[0, 2]], J_planar, atol=1e-12)
    np.testing.assert_allclose(J[4], [-1.0, -1.0], atol=1e-12)  # rotation about -y


def test_lab_arm_is_the_lab_arm(lab: RobotModel) -> None:
    assert lab.nq == lab.nv == 2
    assert lab.joint_names == ["joint1", "joint2"]
    assert lab.ee_frame == "tip"
    assert lab.total_mass == pytest.approx(2.0)
    np.testing.assert_allclose(lab.gravity_world, [0, 0, -G])
    np.testing.assert_allclose(lab.visual_model().ngeoms, 5)


@pytest.mark.parametrize("seed", range(3))
def test_mass_matrix_is_symmetric_positive_definite(robot: RobotModel, seed: int) -> None:
    q, _, _ = random_state(robot, seed)
    M = robot.mass_matrix(q)
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0


@pytest.mark.parametrize("seed", range(3))
def test_mdot_minus_2c_is_skew_symmetric(robot: RobotModel, seed: int) -> None:
    q, v, _ = random_state(robot, seed)
    h = 1e-6
    M_dot = (
        robot.mass_matrix(robot.integrate(q, v, h)) - robot.mass_matrix(robot.integrate(q, v, -h))
    ) / (2 * h)
    S = M_dot - 2 * robot.coriolis_matrix(q, v)
    np.testing.assert_allclose(S, -S.T, atol=1e-6 * max(1.0, np.abs(M_dot).max()))


@pytest.mark.parametrize("seed", range(3))
def test_nonlinear_effects_split_into_coriolis_and_gravity(robot: RobotModel, seed: int) -> None:
    q, v, a = random_state(robot, seed)
    C = robot.coriolis_matrix(q, v)
    np.testing.assert_allclose(robot.nonlinear_effects(q, v), C @ v + robot.gravity(q), atol=1e-9)
    np.testing.assert_allclose(
        robot.inverse_dynamics(q, v, a),
        robot.mass_matrix(q) @ a + robot.nonlinear_effects(q, v),
        atol=1e-9,
    )
    np.testing.assert_allclose(
        robot.forward_dynamics(q, v, robot.inverse_dynamics(q, v, a)), a, atol=1e-7
    )


@pytest.mark.parametrize("seed", range(3))
def test_torque_regressor_times_parameters_is_inverse_dynamics(
    robot: RobotModel, seed: int
) -> None:
    q, v, a = random_state(robot, seed)
    Y = robot.torque_regressor(q, v, a)
    assert Y.shape == (robot.nv, 10 * len(robot.joint_names))
    np.testing.assert_allclose(
        Y @ robot.inertial_parameters(), robot.inverse_dynamics(q, v, a), atol=1e-9
    )


@pytest.mark.parametrize("seed", range(3))
def test_jacobian_is_the_derivative_of_the_frame_position(robot: RobotModel, seed: int) -> None:
    q, v, _ = random_state(robot, seed)
    h = 1e-6
    p_plus = robot.frame_pose(robot.integrate(q, v, h)).translation
    p_minus = robot.frame_pose(robot.integrate(q, v, -h)).translation
    np.testing.assert_allclose(
        robot.frame_jacobian(q)[:3] @ v, (p_plus - p_minus) / (2 * h), atol=1e-6
    )


@pytest.mark.parametrize("seed", range(3))
def test_jacobian_dot_is_the_time_derivative_of_the_world_aligned_jacobian(
    robot: RobotModel, seed: int
) -> None:
    q, v, a = random_state(robot, seed)
    h = 1e-6
    J_dot_fd = (
        robot.frame_jacobian(robot.integrate(q, v, h))
        - robot.frame_jacobian(robot.integrate(q, v, -h))
    ) / (2 * h)
    J_dot = robot.frame_jacobian_dot(q, v)
    np.testing.assert_allclose(J_dot, J_dot_fd, atol=1e-5)
    # classical acceleration of the frame origin: J a + J̇ v (Pinocchio's classical, not spatial)
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, q, v, a)
    classical = pin.getFrameClassicalAcceleration(
        model, data, robot.frame_id(), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )
    expected = robot.frame_jacobian(q) @ a + J_dot @ v
    np.testing.assert_allclose(expected[:3], classical.linear, atol=1e-9)
    np.testing.assert_allclose(expected[3:], classical.angular, atol=1e-9)


@pytest.mark.parametrize("name", ["panda", "kinova"])  # kinova: continuous joints, nq 9, nv 6
@pytest.mark.parametrize("seed", range(3))
def test_jacobian_dot_is_the_three_call_sequence_bit_for_bit(name: str, seed: int) -> None:
    robot = ctkit.load_robot(name)
    q, v, _ = random_state(robot, seed)
    model, data = robot.model, robot.model.createData()
    world_aligned = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for frame in (None, robot.frame_names[len(robot.frame_names) // 2]):
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacements(model, data)
        expected = pin.getFrameJacobianTimeVariation(
            model, data, robot.frame_id(frame), world_aligned
        )
        J_dot = robot.frame_jacobian_dot(q, v, frame)
        assert J_dot.shape == (6, robot.nv)
        assert np.array_equal(J_dot, expected)
        # lists take the checked path to the same numbers
        assert np.array_equal(robot.frame_jacobian_dot(list(q), list(v), frame), expected)
        # the side effects too: every frame placement updated, as the three calls did
        placements = robot._data.oMf
        assert all(
            np.array_equal(a.homogeneous, b.homogeneous)
            for a, b in zip(placements, data.oMf, strict=True)
        )


def test_energy_derivative_is_power(robot: RobotModel) -> None:
    """dE/dt = vᵀ τ for the frictionless arm (E = T + V): the plant is conservative."""
    q, v, _ = random_state(robot, 7)
    tau = np.zeros(robot.nv)
    a = robot.forward_dynamics(q, v, tau)
    h = 1e-6

    def energy(s: float) -> float:
        qs = robot.integrate(q, v * s + 0.5 * a * s * s)
        vs = v + a * s
        return robot.kinetic_energy(qs, vs) + robot.potential_energy(qs)

    assert (energy(h) - energy(-h)) / (2 * h) == pytest.approx(0.0, abs=1e-5)


def test_limits_come_from_the_urdf() -> None:
    panda = ctkit.load_robot("panda")
    limits = panda.limits
    assert panda.nv == 7  # fingers locked by default
    np.testing.assert_allclose(limits.effort, [87, 87, 87, 87, 12, 12, 12])
    assert limits.lower.shape == limits.upper.shape == (7,)
    assert np.all(limits.lower < limits.upper)
    np.testing.assert_allclose(limits.velocity[:4], 2.175)
    assert ctkit.load_robot("panda", locked_joints=()).nv == 9


def test_payload_adds_a_point_mass_at_the_frame(lab: RobotModel) -> None:
    heavy = lab.with_payload(0.5)
    q, v, _ = random_state(lab, 3)
    M, coriolis, g = lab_closed_form(q, v, m2=1.5)
    np.testing.assert_allclose(heavy.mass_matrix(q), M, atol=1e-12)
    np.testing.assert_allclose(heavy.nonlinear_effects(q, v), coriolis + g, atol=1e-12)
    assert lab.total_mass == pytest.approx(2.0)  # the original is unchanged
    assert heavy.total_mass == pytest.approx(2.5)


def test_payload_with_offset_and_inertia(lab: RobotModel) -> None:
    """A payload 0.2 m beyond the tip with inertia I_yy: link 2's effective length and inertia."""
    heavy = lab.with_payload(0.5, com=[0.2, 0.0, 0.0], inertia=np.diag([0.0, 0.01, 0.0]))
    q = np.array([0.3, 0.0])
    M = heavy.mass_matrix(q)
    assert M[1, 1] == pytest.approx(1.0 + 0.5 * 1.2**2 + 0.01)


def test_scaled_multiplies_masses_by_joint(lab: RobotModel) -> None:
    q, v, _ = random_state(lab, 4)
    scaled = lab.scaled({"joint1": 0.8, "joint2": 2.3})
    M, coriolis, g = lab_closed_form(q, v, m1=0.8, m2=2.3)
    np.testing.assert_allclose(scaled.mass_matrix(q), M, atol=1e-12)
    np.testing.assert_allclose(scaled.nonlinear_effects(q, v), coriolis + g, atol=1e-12)
    np.testing.assert_allclose(lab.scaled([0.8, 2.3]).mass_matrix(q), M, atol=1e-12)
    with pytest.raises(ctkit.JointNotFoundError, match="joint1"):
        lab.scaled({"elbow": 2.0})
    with pytest.raises(ctkit.InvalidParameterError, match="factors"):
        lab.scaled([1.0, -1.0])


def test_perturbed_is_repeatable_and_physical(robot: RobotModel) -> None:
    first = robot.perturbed(0.2, seed=1)
    again = robot.perturbed(0.2, seed=1)
    other = robot.perturbed(0.2, seed=2)
    q = robot.home()
    np.testing.assert_array_equal(first.mass_matrix(q), again.mass_matrix(q))
    assert not np.allclose(first.mass_matrix(q), other.mass_matrix(q))
    assert np.linalg.eigvalsh(first.mass_matrix(q)).min() > 0
    assert first.total_mass != robot.total_mass


def test_nq_differs_from_nv_for_continuous_joints() -> None:
    kinova = ctkit.load_robot("kinova")
    assert (kinova.nq, kinova.nv) == (9, 6)
    q = kinova.random_configuration(0)
    v = np.linspace(-1, 1, 6)
    np.testing.assert_allclose(kinova.difference(q, kinova.integrate(q, v)), v, atol=1e-12)
    assert kinova.mass_matrix(q).shape == (6, 6)


def test_bad_shapes_raise_shape_errors_naming_the_argument(lab: RobotModel) -> None:
    with pytest.raises(ShapeError, match=r"q: expected shape \(2,\), got \(3,\)"):
        lab.mass_matrix(np.zeros(3))
    with pytest.raises(ShapeError, match="tau"):
        lab.forward_dynamics(np.zeros(2), np.zeros(2), np.zeros(4))
    with pytest.raises(ShapeError, match="q"):
        lab.gravity("not a vector")
    # lists and integer arrays are accepted and converted
    np.testing.assert_allclose(lab.gravity([0, 0]), lab.gravity(np.zeros(2)))


def test_unknown_frame_lists_the_valid_frames(lab: RobotModel) -> None:
    with pytest.raises(FrameNotFoundError, match="'tip'") as info:
        lab.frame_pose(np.zeros(2), "hand")
    assert info.value.name == "hand"
    assert "tip" in info.value.valid
    assert isinstance(info.value, KeyError)
    with pytest.raises(FrameNotFoundError):
        ctkit.load_robot("planar2dof", ee_frame="gripper")


def test_unchecked_path_gives_the_same_numbers(robot: RobotModel) -> None:
    q, v, a = random_state(robot, 9)
    np.testing.assert_array_equal(
        robot.unchecked.inverse_dynamics(q, v, a), robot.inverse_dynamics(q, v, a)
    )
    np.testing.assert_array_equal(robot.unchecked.mass_matrix(q), robot.mass_matrix(q))


CHECKED_CALLS = {
    "mass_matrix": ("q",),
    "nonlinear_effects": ("q", "v"),
    "gravity": ("q",),
    "coriolis_matrix": ("q", "v"),
    "inverse_dynamics": ("q", "v", "a"),
    "forward_dynamics": ("q", "v", "tau"),
    "torque_regressor": ("q", "v", "a"),
    "frame_jacobian": ("q",),
    "frame_jacobian_dot": ("q", "v"),
}


@pytest.mark.parametrize("method", sorted(CHECKED_CALLS))
def test_every_checked_method_names_the_wrong_argument_and_converts_lists(
    lab: RobotModel, method: str
) -> None:
    # Pinocchio refuses these; ctkit's checks then name the argument instead of Pinocchio's text
    names = CHECKED_CALLS[method]
    good = [np.array([0.3, -0.2]) for _ in names]
    call = getattr(lab, method)
    for i, name in enumerate(names):
        for bad in (np.zeros(3), "not a vector"):
            args = [*good[:i], bad, *good[i + 1 :]]
            with pytest.raises(ShapeError, match=rf"^{name}: "):
                call(*args)
    # lists are converted: the same numbers as float arrays
    expected = call(*good)
    np.testing.assert_array_equal(call(*[list(x) for x in good]), expected)


def test_frame_pose_checks_q_and_converts_lists(lab: RobotModel) -> None:
    with pytest.raises(ShapeError, match=r"^q: "):
        lab.frame_pose(np.zeros(3))
    np.testing.assert_array_equal(
        lab.frame_pose([0.3, -0.2]).homogeneous, lab.frame_pose(np.array([0.3, -0.2])).homogeneous
    )


def test_a_model_and_its_variants_pickle_to_the_same_dynamics(panda: RobotModel) -> None:
    rng = np.random.default_rng(7)
    q, v, a = panda.home() + 0.1 * rng.standard_normal((3, panda.nv))
    for model in (panda, panda.with_payload(1.5).perturbed(0.1, seed=3)):
        copy = pickle.loads(pickle.dumps(model))
        assert copy is not model
        assert (copy.name, copy.ee_frame, copy.joint_names) == (
            model.name,
            model.ee_frame,
            model.joint_names,
        )
        np.testing.assert_array_equal(copy.home(), model.home())
        np.testing.assert_array_equal(copy.mass_matrix(q), model.mass_matrix(q))
        np.testing.assert_array_equal(
            copy.inverse_dynamics(q, v, a), model.inverse_dynamics(q, v, a)
        )
        assert copy.source == model.source


ONE_JOINT_URDF = """<robot name="one">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit effort="10" velocity="1" lower="-3" upper="3"/></joint>
  <link name="tip"/>
  <joint name="jt" type="fixed"><parent link="l1"/><child link="tip"/><origin xyz="1 0 0"/></joint>
</robot>
"""


def test_a_one_joint_arm_keeps_its_jacobian_column(tmp_path):
    """One joint: J is (6, 1), not the (6,) vector eigenpy makes of a one-column matrix, and it
    is the tip's velocity per joint rate (a finite difference of the pose); J̇ likewise."""
    path = tmp_path / "one.urdf"
    path.write_text(ONE_JOINT_URDF)
    robot = ctkit.load_robot(str(path), ee_frame="tip")
    q, v, h = np.array([0.3]), np.array([2.0]), 1e-6
    J = robot.frame_jacobian(q)
    assert J.shape == (6, 1)
    moved = robot.frame_pose(q + h).translation - robot.frame_pose(q - h).translation
    np.testing.assert_allclose(J[:3, 0], moved / (2 * h), atol=1e-8)
    np.testing.assert_allclose(J[3:, 0], [0.0, 0.0, 1.0], atol=1e-12)
    dJ = robot.frame_jacobian_dot(q, v)
    assert dJ.shape == (6, 1)
    step = (robot.frame_jacobian(q + h * v) - robot.frame_jacobian(q - h * v)) / (2 * h)
    np.testing.assert_allclose(dJ, step, atol=1e-7)
