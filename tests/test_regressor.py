"""The Slotine–Li regressor: Y π = M q̈_r + C(q, q̇) q̇_r + g to round-off, on every bundled arm."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import ctkit
from ctkit.identification.regressor import (
    check_christoffel_coriolis,
    mass_matrix_of,
    slotine_li_regressor,
)


def _state(arm: ctkit.RobotModel, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    v, v_ref, a_ref = 2.0 * rng.standard_normal((3, arm.nv))
    return arm.random_configuration(rng), v, v_ref, a_ref


@pytest.fixture(scope="module", params=ctkit.list_robots())
def arm(request: pytest.FixtureRequest) -> ctkit.RobotModel:
    return ctkit.load_robot(request.param)


def test_mass_matrix_of_parameters_is_crba_of_the_model_that_has_them(
    arm: ctkit.RobotModel,
) -> None:
    perturbed = arm.perturbed(0.3, seed=5)  # other parameters than arm's own: M(q; π) of those
    for seed in range(2):
        q = arm.random_configuration(np.random.default_rng(seed))
        expected = perturbed.mass_matrix(q)
        np.testing.assert_allclose(
            mass_matrix_of(arm, q, perturbed.inertial_parameters()),
            expected,
            rtol=0,
            atol=1e-12 * (1.0 + np.abs(expected).max()),
        )


def test_regressor_times_parameters_is_the_slotine_li_reference_torque(
    arm: ctkit.RobotModel,
) -> None:
    check_christoffel_coriolis(arm)
    pi = arm.inertial_parameters()
    for seed in range(4):
        q, v, v_ref, a_ref = _state(arm, seed)
        Y = slotine_li_regressor(arm, q, v, v_ref, a_ref)
        assert Y.shape == (arm.nv, 10 * (arm.model.njoints - 1))
        expected = arm.mass_matrix(q) @ a_ref + arm.coriolis_matrix(q, v) @ v_ref + arm.gravity(q)
        scale = 1.0 + np.abs(expected).max()
        np.testing.assert_allclose(Y @ pi, expected, rtol=0, atol=1e-12 * scale * arm.nv)
        # the C it uses is Pinocchio's: Ṁ − 2C is skew-symmetric (Ṁ by central differences)
        h = 1e-6
        m_dot = (
            arm.mass_matrix(arm.integrate(q, v, h)) - arm.mass_matrix(arm.integrate(q, v, -h))
        ) / (2 * h)
        skew = m_dot - 2.0 * arm.coriolis_matrix(q, v)
        np.testing.assert_allclose(skew, -skew.T, atol=1e-6 * (1.0 + np.abs(m_dot).max()))


def test_regressor_is_not_the_inverse_dynamics_regressor_when_velocities_differ() -> None:
    arm = ctkit.load_robot("planar2dof")
    q, v, v_ref, a_ref = _state(arm, 3)
    Y = slotine_li_regressor(arm, q, v, v_ref, a_ref)
    assert np.abs(Y - arm.torque_regressor(q, v, a_ref)).max() > 1e-3
    np.testing.assert_allclose(
        slotine_li_regressor(arm, q, v, v, a_ref), arm.torque_regressor(q, v, a_ref), atol=1e-12
    )


@pytest.mark.parametrize("name", ["planar2dof", "panda", "kinova"])
def test_each_column_is_the_torque_of_a_model_whose_body_is_that_parameter_direction(
    name: str,
) -> None:
    # M, C and g are linear in each body's ten parameters, also for non-physical inertias: the
    # column of parameter k is f(e_0 + e_k) − f(e_0), with f(p) = M_p q̈_r + C_p q̇_r + g_p computed
    # on a model whose only inertia is Inertia.FromDynamicParameters(p) (unit mass, so that the
    # centre of mass m·c / m is defined; the rotational part is generally not physical).
    arm = ctkit.load_robot(name)
    q, v, v_ref, a_ref = _state(arm, 11)
    Y = slotine_li_regressor(arm, q, v, v_ref, a_ref)
    direction_model = arm.model.copy()
    data = direction_model.createData()

    def torque_of_body_with(joint: int, parameters: np.ndarray) -> np.ndarray:
        for j in range(1, direction_model.njoints):
            direction_model.inertias[j] = pin.Inertia.Zero()
        direction_model.inertias[joint] = pin.Inertia.FromDynamicParameters(parameters)
        mass = pin.crba(direction_model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        coriolis = pin.computeCoriolisMatrix(direction_model, data, q, v)
        gravity = pin.computeGeneralizedGravity(direction_model, data, q)
        return np.asarray(mass @ a_ref + coriolis @ v_ref + gravity)

    unit = np.eye(10)
    for column in range(Y.shape[1]):
        joint, k = divmod(column, 10)
        base = torque_of_body_with(joint + 1, unit[0])
        expected = base if k == 0 else torque_of_body_with(joint + 1, unit[0] + unit[k]) - base
        np.testing.assert_allclose(Y[:, column], expected, atol=1e-11, err_msg=str(column))


@pytest.mark.parametrize("joint_model", [pin.JointModelSpherical(), pin.JointModelFreeFlyer()])
def test_a_multi_dof_joint_whose_coriolis_matrix_is_not_christoffel_is_refused(
    joint_model: pin.JointModel,
) -> None:
    model = pin.Model()
    joint = model.addJoint(0, joint_model, pin.SE3.Identity(), "ball")
    inertia = pin.Inertia(1.0, np.array([0.1, 0.2, 0.3]), np.diag([0.1, 0.2, 0.3]))
    model.appendBodyToJoint(joint, inertia, pin.SE3.Identity())
    model.addFrame(pin.Frame("body", joint, 0, pin.SE3.Identity(), pin.FrameType.BODY))
    with pytest.raises(ctkit.InvalidParameterError, match="not symmetric"):
        check_christoffel_coriolis(ctkit.RobotModel(model, name="ball"))


def test_benchmark_runs_quick_and_both_routes_agree(capsys: pytest.CaptureFixture[str]) -> None:
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_regressor.py"
    spec = importlib.util.spec_from_file_location("bench_regressor", script)
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--quick", "--robot", "planar2dof"]) == 0
    row = capsys.readouterr().out.splitlines()[1].split()
    assert row[0] == "planar2dof"
    assert float(row[-1]) < 1e-12


def test_wrong_shapes_raise_a_shape_error_naming_the_argument() -> None:
    arm = ctkit.load_robot("planar2dof")
    q, v, v_ref, a_ref = _state(arm, 0)
    with pytest.raises(ctkit.ShapeError, match="v_ref"):
        slotine_li_regressor(arm, q, v, v_ref[:1], a_ref)
    with pytest.raises(ctkit.ShapeError, match="q"):
        slotine_li_regressor(arm, q[:1], v, v_ref, a_ref)
    np.testing.assert_array_equal(
        slotine_li_regressor(arm, q, v.tolist(), v_ref, a_ref),
        slotine_li_regressor(arm, q, v, v_ref, a_ref),
    )
