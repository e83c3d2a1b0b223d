"""Tests of ctkit.result: the mathematics of the metrics, save/load, and the figure."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

import ctkit
from ctkit.controllers import ComputedTorque
from ctkit.result import Metrics, ResultFileError, SimulationResult
from ctkit.trajectory import Sinusoid

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
ARRAY_FIELDS = ("t", "q", "v", "tau", "tau_cmd", "q_ref", "v_ref", "a_ref", "error", "disturbance")
META_FIELDS = ("dt", "joint_names", "robot", "controller", "integrator", "status", "message")
ROW_LABELS = (
    "RMS error [rad]",
    "max |error| [rad]",
    "steady-state error [rad]",
    "settling time [s]",
    "mean torque [N·m]",
    "RMS torque [N·m]",
    "peak |torque| [N·m]",
    "torque variation [N·m/s]",
    "time in saturation [s]",
    "time at limits [s]",
)


def make_result(
    t: np.ndarray,
    error: np.ndarray,
    *,
    tau: np.ndarray | None = None,
    tau_cmd: np.ndarray | None = None,
    torque_limit: np.ndarray | None = None,
    joint_names: list[str] | None = None,
) -> SimulationResult:
    """A hand-built result with the given error (q = 0, q_ref = error) and torques."""
    error = np.asarray(error, dtype=np.float64)
    steps, n = error.shape
    tau = np.zeros((steps, n)) if tau is None else np.asarray(tau, dtype=np.float64)
    return SimulationResult(
        t=np.asarray(t, dtype=np.float64),
        q=np.zeros((steps, n)),
        v=np.zeros((steps, n)),
        tau=tau,
        tau_cmd=tau.copy() if tau_cmd is None else np.asarray(tau_cmd, dtype=np.float64),
        q_ref=error.copy(),
        v_ref=np.zeros((steps, n)),
        a_ref=np.zeros((steps, n)),
        error=error,
        disturbance=np.zeros((steps, n)),
        signals={},
        dt=float(t[1] - t[0]),
        joint_names=joint_names or [f"j{i}" for i in range(n)],
        robot="synthetic",
        controller="hand-made",
        integrator="none",
        torque_limit=torque_limit,
    )


def assert_results_equal(loaded: SimulationResult, original: SimulationResult) -> None:
    for name in ARRAY_FIELDS:
        a, b = getattr(loaded, name), getattr(original, name)
        assert a.shape == b.shape, name
        assert np.array_equal(a, b), name
    assert loaded.signals.keys() == original.signals.keys()
    for name, value in original.signals.items():
        assert loaded.signals[name].shape == value.shape, name
        assert np.array_equal(loaded.signals[name], value), name
    for name in META_FIELDS:
        assert getattr(loaded, name) == getattr(original, name), name
    if original.torque_limit is None:
        assert loaded.torque_limit is None
    else:
        assert loaded.torque_limit is not None
        assert np.array_equal(loaded.torque_limit, original.torque_limit)


# ---------------------------------------------------------------------- error metrics


def test_sinusoidal_error_over_whole_periods_has_rms_amplitude_over_sqrt2_and_max_amplitude():
    dt, period, periods = 1e-3, 0.5, 4
    t = np.arange(round(periods * period / dt)) * dt  # whole periods, endpoint excluded
    amplitudes = np.array([0.2, 0.05])
    error = amplitudes * np.sin(2 * np.pi / period * t)[:, None]
    m = make_result(t, error).metrics()
    np.testing.assert_allclose(m.rms_error, amplitudes / math.sqrt(2), rtol=1e-10)
    np.testing.assert_allclose(m.max_abs_error, amplitudes, rtol=1e-10)


def test_negative_constant_error_is_its_own_steady_state_and_settles_immediately():
    t = np.arange(501) * 1e-3
    error = np.tile([-0.03, 0.0], (len(t), 1))
    m = make_result(t, error).metrics()
    np.testing.assert_allclose(m.steady_state_error, [-0.03, 0.0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(m.rms_error, [0.03, 0.0], rtol=1e-12)
    np.testing.assert_allclose(m.max_abs_error, [0.03, 0.0], rtol=1e-12)
    np.testing.assert_array_equal(m.settling_time, [0.0, 0.0])


def test_steady_state_error_averages_the_last_ten_percent_of_the_window_by_default():
    t = np.arange(1001) * 1e-3  # 0 .. 1 s
    error = np.where(t >= 0.9 - 1e-12, 0.5, 0.0)[:, None]  # nonzero only in the last 10 %
    assert make_result(t, error).metrics().steady_state_error[0] == pytest.approx(0.5)


def test_steady_window_argument_sets_the_averaging_span():
    t = np.arange(1001) * 1e-3
    error = np.where(t >= 0.8 - 1e-12, 1.0, 0.0)[:, None]
    result = make_result(t, error)
    assert result.metrics(steady_window=0.2).steady_state_error[0] == pytest.approx(1.0)
    # over the last 0.4 s: 0.2 s of zeros (200 samples) then 201 samples of ones
    assert result.metrics(steady_window=0.4).steady_state_error[0] == pytest.approx(201 / 401)


def test_settling_time_of_exponential_decay_into_given_band_is_tau_ln_e0_over_band():
    dt = 1e-3
    t = np.arange(10001) * dt  # 10 s: the tail (steady state) is ~1e-8
    e0 = np.array([1.0, -0.4])
    tau = np.array([0.5, 0.8])
    error = e0 * np.exp(-t[:, None] / tau)
    band = 0.01
    m = make_result(t, error).metrics(band=band)
    expected = tau * np.log(np.abs(e0) / band)
    assert np.all(np.abs(m.settling_time - expected) <= dt)
    np.testing.assert_array_equal(m.band, [band, band])


def test_settling_band_accepts_one_value_per_joint():
    dt = 1e-3
    t = np.arange(10001) * dt
    error = np.exp(-t[:, None] / 0.5) * np.ones(2)
    bands = np.array([0.1, 0.001])
    m = make_result(t, error).metrics(band=bands)
    assert np.all(np.abs(m.settling_time - 0.5 * np.log(1.0 / bands)) <= dt)
    np.testing.assert_array_equal(m.band, bands)


def test_default_band_is_two_percent_of_the_reference_range_including_the_start():
    dt = 1e-3
    t = np.arange(10001) * dt
    e0, tau = 1.0, 0.5
    error = (e0 * np.exp(-t / tau))[:, None]
    result = make_result(t, error)  # q = 0, q_ref = error: the range is [0, e0]
    m = result.metrics()
    assert m.band[0] == pytest.approx(0.02 * e0, rel=1e-12)
    e_ss = m.steady_state_error[0]
    # |e − e_ss| <= band  ⇔  t >= τ ln(e0 / (e_ss + band)) ≈ τ ln 50
    exact = tau * math.log(e0 / (e_ss + m.band[0]))
    assert exact - 1e-12 <= m.settling_time[0] < exact + dt
    assert m.settling_time[0] == pytest.approx(tau * math.log(50.0), abs=dt)
    assert m.settled[0]
    assert m.settling_notes == ("",)
    # a constant reference 0.3 rad away from the start is a step of 0.3 rad: band 6e-3 rad
    step = make_result(t, np.full((len(t), 1), 0.3))
    assert step.metrics().band[0] == pytest.approx(0.006)


def test_default_band_is_floored_at_1e_minus_3_rad():
    t = np.arange(10001) * 1e-3
    small = 5e-3 * np.exp(-t / 0.5)  # 2 % of the 5 mrad range is 1e-4 < 1e-3
    error = np.column_stack([small, np.full_like(t, 0.2)])
    m = make_result(t, error).metrics()
    np.testing.assert_allclose(m.band, [1e-3, 4e-3])
    # 5e-3 · exp(−t/0.5) − e_ss <= 1e-3  ⇔  t >= 0.5 ln 5 (e_ss ~ 1e-11)
    assert m.settling_time[0] == pytest.approx(0.5 * math.log(5.0), abs=1e-3)
    assert m.settling_time[1] == 0.0


def test_error_that_never_leaves_the_band_settles_at_zero_on_twenty_joints():
    # 20 joints tracking 0.1 rad sinusoids with errors of at most 1e-4 rad: all settle at 0 s
    t = np.arange(2001) * 1e-3
    phases = np.linspace(0.0, np.pi, 20)
    error = 1e-4 * np.sin(2 * np.pi * t[:, None] + phases)
    result = make_result(t, error)
    result.q_ref = 0.1 * np.sin(np.pi * t[:, None] + phases)
    result.q = result.q_ref - error
    m = result.metrics()
    np.testing.assert_allclose(m.band, np.full(20, 0.004), rtol=0.01)  # 2 % of the 0.2 rad range
    np.testing.assert_array_equal(m.settling_time, np.zeros(20))
    assert m.settled.all()
    assert "*" not in m.table()


def test_too_short_a_run_is_not_judged_settled_and_says_why():
    # a single sample (``--duration 0``) with 0.1 rad of error left
    one = make_result(np.array([0.0, 1e-3]), np.full((2, 2), 0.1)).metrics(window=(0.0, 0.0))
    assert np.isnan(one.settling_time).all()
    assert not one.settled.any()
    assert all("too short" in note for note in one.settling_notes)
    table = one.table()
    assert "too short" in table
    assert "nan*" in table
    assert one.as_dict()["settling_time"] == [None, None]
    assert one.as_dict()["settled"] == [False, False]


def test_time_at_limits_counts_samples_beyond_the_limits_times_dt():
    dt = 1e-3
    t = np.arange(1001) * dt
    violation = np.zeros((len(t), 3))
    violation[100:130, 0] = 0.02  # 30 samples beyond the upper limit
    violation[500:505, 0] = -0.01  # 5 beyond the lower
    violation[700:800, 2] = 1e-6  # 100 samples
    result = make_result(t, np.zeros((len(t), 3)))
    np.testing.assert_array_equal(result.metrics().time_at_limits, [0.0, 0.0, 0.0])
    result.signals["limit_violation"] = violation
    np.testing.assert_allclose(result.metrics().time_at_limits, [35 * dt, 0.0, 100 * dt])
    np.testing.assert_allclose(
        result.metrics(window=(0.0, 0.5)).time_at_limits,
        [31 * dt, 0.0, 0.0],  # t = 0.5 s in
    )
    assert "time at limits [s]" in result.metrics().table()


def test_settling_time_is_inf_when_the_error_is_outside_the_band_at_the_last_sample():
    t = np.arange(1001) * 1e-3
    ramp = t.copy()  # still moving away from its "steady state" at the end
    last_only = np.zeros_like(t)
    last_only[-1] = 1.0  # settled, then kicked out of the band at the final sample
    m = make_result(t, np.column_stack([ramp, last_only])).metrics(band=1e-3)
    assert np.isposinf(m.settling_time).all()
    assert "inf" in make_result(t, ramp[:, None]).metrics().table()


def test_settling_time_is_the_first_sample_after_the_last_excursion():
    dt = 1e-3
    t = np.arange(1001) * dt
    error = np.zeros_like(t)
    error[[10, 250, 400]] = 0.5  # last excursion at sample 400
    m = make_result(t, error[:, None]).metrics(band=0.1, steady_window=0.5)
    assert m.steady_state_error[0] == 0.0
    assert m.settling_time[0] == pytest.approx(401 * dt)


# ---------------------------------------------------------------------- torque metrics


def test_torque_with_offset_sinusoid_has_known_mean_rms_and_peak():
    dt, period = 1e-3, 0.2
    t = np.arange(round(3 * period / dt)) * dt  # three whole periods, peaks on samples
    offset, amplitude = np.array([2.0, -1.0, 0.0]), np.array([3.0, 0.5, 4.0])
    tau = offset + amplitude * np.sin(2 * np.pi / period * t)[:, None]
    m = make_result(t, np.zeros_like(tau), tau=tau).metrics()
    np.testing.assert_allclose(m.mean_torque, offset, atol=1e-12)
    np.testing.assert_allclose(m.rms_torque, np.sqrt(offset**2 + amplitude**2 / 2), rtol=1e-10)
    np.testing.assert_allclose(m.peak_torque, np.abs(offset) + amplitude, rtol=1e-10)


def test_mean_torque_is_signed():
    t = np.arange(11) * 0.1
    tau = np.tile([-3.0, 1.5], (len(t), 1))
    m = make_result(t, np.zeros_like(tau), tau=tau).metrics()
    np.testing.assert_allclose(m.mean_torque, [-3.0, 1.5])
    np.testing.assert_allclose(m.rms_torque, [3.0, 1.5])
    np.testing.assert_allclose(m.peak_torque, [3.0, 1.5])


def test_time_in_saturation_counts_samples_where_command_exceeds_limit_times_dt():
    dt = 2e-3
    t = np.arange(1000) * dt
    limit = np.array([5.0, 10.0])
    cmd = np.zeros((len(t), 2))
    cmd[100:120, 0] = 12.0  # 20 samples above +limit
    cmd[500:517, 0] = -7.5  # 17 samples below −limit
    cmd[600:650, 0] = 5.0  # exactly at the limit: not saturated
    cmd[700:703, 1] = -10.5  # 3 samples
    tau = np.clip(cmd, -limit, limit)
    result = make_result(t, np.zeros_like(cmd), tau=tau, tau_cmd=cmd, torque_limit=limit)
    m = result.metrics()
    np.testing.assert_allclose(m.time_in_saturation, [37 * dt, 3 * dt], rtol=1e-12)
    # the applied (saturated) torque is what the torque metrics describe
    np.testing.assert_allclose(m.peak_torque, [5.0, 10.0])


def test_time_in_saturation_is_zero_without_a_torque_limit():
    t = np.arange(100) * 1e-3
    cmd = np.full((len(t), 2), 1e6)
    m = make_result(t, np.zeros_like(cmd), tau=cmd, tau_cmd=cmd).metrics()
    np.testing.assert_array_equal(m.time_in_saturation, [0.0, 0.0])


# ---------------------------------------------------------------------- windows


@pytest.fixture
def two_phase_result() -> SimulationResult:
    """0–1 s: e = 0.1 sin(2πt), τ = 4 sin(2πt) (unsaturated); 1–2 s: e = 0.02, τ_cmd = 6
    saturated to the 4.5 N·m limit."""
    dt = 1e-3
    t = np.arange(2001) * dt
    first = t < 1.0 - 1e-12
    error = np.where(first, 0.1 * np.sin(2 * np.pi * t), 0.02)[:, None]
    cmd = np.where(first, 4.0 * np.sin(2 * np.pi * t), 6.0)[:, None]
    tau = np.minimum(cmd, 4.5)
    return make_result(t, error, tau=tau, tau_cmd=cmd, torque_limit=np.array([4.5]))


def test_window_selects_the_oscillating_part_of_the_run(two_phase_result):
    m = two_phase_result.metrics(window=(0.0, 0.999))  # exactly 1 period, 1000 samples
    assert m.window == pytest.approx((0.0, 0.999))
    assert m.rms_error[0] == pytest.approx(0.1 / math.sqrt(2), rel=1e-9)
    assert m.max_abs_error[0] == pytest.approx(0.1, rel=1e-9)
    assert m.mean_torque[0] == pytest.approx(0.0, abs=1e-12)
    assert m.rms_torque[0] == pytest.approx(4.0 / math.sqrt(2), rel=1e-9)
    assert m.time_in_saturation[0] == 0.0


def test_window_selects_the_constant_part_of_the_run(two_phase_result):
    m = two_phase_result.metrics(window=(1.0, 2.0))
    assert m.window == pytest.approx((1.0, 2.0))
    assert m.rms_error[0] == pytest.approx(0.02)
    assert m.steady_state_error[0] == pytest.approx(0.02)
    assert m.settling_time[0] == 0.0
    assert m.mean_torque[0] == pytest.approx(4.5)
    assert m.peak_torque[0] == pytest.approx(4.5)
    assert m.time_in_saturation[0] == pytest.approx(1001 * 1e-3)


def test_window_bounds_are_inclusive_and_settling_time_is_measured_from_window_start():
    dt = 1e-3
    t = np.arange(10001) * dt
    error = np.exp(-t / 0.5)[:, None]
    m = make_result(t, error).metrics(window=(1.0, 10.0), band=0.01)
    assert m.window == pytest.approx((1.0, 10.0))
    assert m.max_abs_error[0] == pytest.approx(math.exp(-2.0))
    assert m.settling_time[0] == pytest.approx(0.5 * math.log(100.0) - 1.0, abs=dt)


@pytest.mark.parametrize("window", [(20.0, 30.0), (-2.0, -1.0), (0.5004, 0.5006), (1.0, 0.5)])
def test_window_without_samples_raises_invalid_parameter_error(window):
    t = np.arange(1001) * 1e-3
    result = make_result(t, np.zeros((len(t), 2)))
    with pytest.raises(ctkit.InvalidParameterError):
        result.metrics(window=window)


def test_torque_variation_is_the_total_variation_per_second():
    # joint 0 toggles ±1 every 1 ms sample (|Δτ| = 2 a step), joint 1 is 3 sin(2πt) over 2 periods
    # (total variation 4·3 per period): 2000 and 12 N·m/s over the 2 s run
    t = np.arange(2001) * 1e-3
    tau = np.column_stack([(-1.0) ** np.arange(t.size), 3.0 * np.sin(2 * np.pi * t)])
    m = make_result(t, np.zeros((t.size, 2)), tau=tau).metrics()
    assert m.torque_variation == pytest.approx([2000.0, 12.0], rel=1e-4)
    assert make_result(t, np.zeros((t.size, 2))).metrics().torque_variation == pytest.approx(0.0)
    half = make_result(t, np.zeros((t.size, 2)), tau=tau).metrics(window=(1.0, 2.0))
    assert half.torque_variation == pytest.approx([2000.0, 12.0], rel=1e-3)


# ---------------------------------------------------------------------- Metrics presentation


@pytest.fixture
def synthetic_metrics() -> Metrics:
    t = np.arange(1001) * 1e-3
    error = np.column_stack([np.exp(-t / 0.1), t])  # the second never settles (inf)
    tau = np.column_stack([np.ones_like(t), -2.0 * np.ones_like(t)])
    result = make_result(
        t, error, tau=tau, torque_limit=np.array([0.5, 0.5]), joint_names=["shoulder", "elbow"]
    )
    return result.metrics()


def test_metrics_table_has_one_row_per_joint_and_every_label(synthetic_metrics):
    table = synthetic_metrics.table()
    for label in ROW_LABELS:
        assert table.count(label) == 1, label
    lines = table.splitlines()
    # three blocks, each a header and one row per joint
    for block in ("tracking", "torque", "limits"):
        (index,) = [i for i, line in enumerate(lines) if line.startswith(block)]
        assert lines[index + 1].startswith("shoulder")
        assert lines[index + 2].startswith("elbow")
    # the elbow's error ramps away: its settling time is inf, marked and explained
    assert "inf*" in table
    assert any(line.startswith("* elbow: not settled") for line in lines)


def test_metrics_table_of_twenty_joints_stays_readable():
    t = np.arange(101) * 1e-2
    names = [f"arm_joint_{i}" for i in range(20)]
    result = make_result(t, 0.01 * np.ones((len(t), 20)), joint_names=names)
    table = result.metrics().table()
    lines = table.splitlines()
    assert max(len(line) for line in lines) <= 110
    for name in names:
        assert sum(line.startswith(name + " ") for line in lines) == 3  # one row per block


def test_metrics_as_dict_is_json_serialisable_and_round_trips(synthetic_metrics):
    data = synthetic_metrics.as_dict()
    decoded = json.loads(json.dumps(data, allow_nan=False))  # strict JSON: no Infinity
    assert decoded["joint_names"] == ["shoulder", "elbow"]
    assert decoded["window"] == pytest.approx([0.0, 1.0])
    for attribute in (
        "rms_error",
        "max_abs_error",
        "steady_state_error",
        "settling_time",
        "mean_torque",
        "rms_torque",
        "peak_torque",
        "time_in_saturation",
        "torque_variation",
        "band",
    ):
        expected = [x if math.isfinite(x) else None for x in getattr(synthetic_metrics, attribute)]
        assert decoded[attribute] == expected, attribute
    assert math.isinf(synthetic_metrics.settling_time[1])
    assert decoded["settling_time"][1] is None  # a joint that never settled


# ---------------------------------------------------------------------- save / load


def random_result(torque_limit: np.ndarray | None) -> SimulationResult:
    rng = np.random.default_rng(20240611)
    steps, n = 37, 3
    dt = 0.01

    def block(*shape: int) -> np.ndarray:
        return rng.normal(scale=10.0, size=(steps, *shape)) * 10.0 ** rng.integers(-8, 8)

    return SimulationResult(
        t=np.arange(steps) * dt,
        q=block(n),
        v=block(n),
        tau=block(n),
        tau_cmd=block(n),
        q_ref=block(n),
        v_ref=block(n),
        a_ref=block(n),
        error=block(n),
        disturbance=block(n),
        signals={"integral_error": block(n), "jacobian": block(n, 4), "scalar": block()},
        dt=dt,
        joint_names=["a", "b", "c"],
        robot="planar2dof",
        controller="ComputedTorque(kp=100, kd=20, ζ = 1)",
        integrator="rk4",
        torque_limit=torque_limit,
        status="diverged",
        message='diverged at t = 0.36 s, "quoted", comma, new\nline',
    )


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
@pytest.mark.parametrize(
    "torque_limit", [None, np.array([1.5, 2.0 / 3.0, 87.0])], ids=["no-limit", "limit"]
)
def test_save_then_load_restores_every_field_exactly(tmp_path, suffix, torque_limit):
    original = random_result(torque_limit)
    written = original.save(tmp_path / "sub" / f"run{suffix}")
    assert written == tmp_path / "sub" / f"run{suffix}"
    assert written.is_file()
    loaded = SimulationResult.load(written)
    assert_results_equal(loaded, original)
    assert loaded.plant is None


@pytest.mark.parametrize("name", ["run.txt", "run.json", "run", "run.npz.gz"])
def test_save_with_wrong_suffix_raises_invalid_parameter_error(tmp_path, name):
    with pytest.raises(ctkit.InvalidParameterError):
        random_result(None).save(tmp_path / name)
    assert not (tmp_path / name).exists()


def test_result_file_error_is_a_ctkit_error():
    assert issubclass(ResultFileError, ctkit.CtkitError)


def _write_plain_npz(path: Path) -> None:
    np.savez(path, t=np.arange(3.0))


def _write_png_as_npz(path: Path) -> None:
    path.write_bytes(PNG_MAGIC + b"\x00" * 64)


def _write_text_csv(path: Path) -> None:
    path.write_text("t,q\n0,1\n1,2\n")


def _write_csv_with_foreign_json_header(path: Path) -> None:
    path.write_text('# {"format": "something-else/3"}\n# t\n0\n1\n')


def _write_npz_with_wrong_format(path: Path) -> None:
    np.savez(path, __meta__=np.array(json.dumps({"format": "ctkit-result/999"})))


def _write_binary_csv(path: Path) -> None:
    path.write_bytes(bytes(range(256)) * 4)


@pytest.mark.parametrize(
    ("name", "writer"),
    [
        ("plain.npz", _write_plain_npz),
        ("image.npz", _write_png_as_npz),
        ("table.csv", _write_text_csv),
        ("foreign.csv", _write_csv_with_foreign_json_header),
        ("future.npz", _write_npz_with_wrong_format),
        ("binary.csv", _write_binary_csv),
    ],
)
def test_loading_a_file_that_is_not_a_result_raises_result_file_error(tmp_path, name, writer):
    path = tmp_path / name
    writer(path)
    with pytest.raises(ResultFileError):
        SimulationResult.load(path)


def test_loading_a_missing_file_raises_result_file_error(tmp_path):
    with pytest.raises(ResultFileError):
        SimulationResult.load(tmp_path / "missing.npz")


def _write_npy_as_npz(path: Path) -> None:
    with path.open("wb") as handle:
        np.save(handle, np.zeros(3))


def _write_npz_with_incomplete_meta(path: Path) -> None:
    np.savez(path, __meta__=np.array(json.dumps({"format": "ctkit-result/1"})))


def _write_csv_with_json_list_header(path: Path) -> None:
    path.write_text("# [1, 2]\n1,2\n")


@pytest.mark.parametrize(
    ("name", "writer"),
    [
        ("array.npz", _write_npy_as_npz),
        ("incomplete.npz", _write_npz_with_incomplete_meta),
        ("list.csv", _write_csv_with_json_list_header),
    ],
)
def test_loading_malformed_results_raises_result_file_error(tmp_path, name, writer):
    path = tmp_path / name
    writer(path)
    with pytest.raises(ResultFileError):
        SimulationResult.load(path)


# ---------------------------------------------------------------------- a real simulation


@pytest.fixture(scope="module")
def simulated() -> SimulationResult:
    arm = ctkit.load_robot("planar2dof")
    controller = ComputedTorque(arm, 100.0, 20.0)
    reference = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])
    return ctkit.simulate(arm, controller, reference, 0.5, q0=np.zeros(2))


def test_short_simulation_has_the_documented_shape(simulated):
    assert simulated.status == "completed"
    assert len(simulated.t) == 501
    assert simulated.duration == pytest.approx(0.5)
    assert simulated.joint_names == ["joint1", "joint2"]
    assert simulated.error[0] == pytest.approx([0.0, 0.1])
    assert set(simulated.signals) == {"integral_error", "a_cmd"}
    for value in simulated.signals.values():
        assert value.shape == (501, 2)


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_simulation_result_round_trips_exactly_and_keeps_its_metrics(tmp_path, simulated, suffix):
    loaded = SimulationResult.load(simulated.save(tmp_path / f"sim{suffix}"))
    assert_results_equal(loaded, simulated)
    assert loaded.metrics().as_dict() == simulated.metrics().as_dict()


def test_simulation_with_torque_limit_round_trips_and_reports_saturation(tmp_path):
    arm = ctkit.load_robot("planar2dof")
    controller = ComputedTorque(arm, 100.0, 20.0)
    reference = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])
    result = ctkit.simulate(arm, controller, reference, 0.5, q0=np.zeros(2), torque_limit=15.0)
    assert result.torque_limit is not None
    assert np.all(np.abs(result.tau) <= 15.0)
    over = np.abs(result.tau_cmd) > 15.0
    assert over.any()
    np.testing.assert_allclose(result.metrics().time_in_saturation, over.sum(axis=0) * result.dt)
    for suffix in (".npz", ".csv"):
        assert_results_equal(SimulationResult.load(result.save(tmp_path / f"lim{suffix}")), result)


def test_plot_writes_a_png_and_returns_a_figure_with_four_axes(tmp_path, simulated):
    path = tmp_path / "f.png"
    figure = simulated.plot(path)
    assert isinstance(figure, Figure)
    assert len(figure.axes) == 4
    data = path.read_bytes()
    assert len(data) > len(PNG_MAGIC)
    assert data.startswith(PNG_MAGIC)


def test_plot_without_a_path_writes_nothing(tmp_path, simulated, monkeypatch):
    monkeypatch.chdir(tmp_path)
    figure = simulated.plot(title="custom title")
    assert isinstance(figure, Figure)
    assert figure.get_suptitle() == "custom title"
    assert list(tmp_path.iterdir()) == []


def task_space_result(t: np.ndarray, pose: bool = True) -> SimulationResult:
    """A hand-built task-space run: a known task error, a large joint (null-space) error."""
    error = np.column_stack([0.3 * np.ones_like(t), -0.2 * t])  # the joints drift [rad]
    result = make_result(t, error)
    x_ref = np.column_stack([0.4 + 0 * t, 0.1 * t, 0.5 + 0 * t])
    offset = np.column_stack([0.003 * np.sin(2 * np.pi * t), 0 * t, 0.004 + 0 * t])
    result.signals = {"x": x_ref - offset, "x_ref": x_ref}  # x_ref − x = offset
    if pose:
        result.signals["orientation_error"] = np.column_stack([0 * t, 0.02 * t, 0 * t])
    result.signals["contact_force"] = np.column_stack([0 * t, -30.0 * t, 40.0 * t])
    return result


def test_task_metrics_of_a_task_space_run_match_their_closed_forms():
    t = np.linspace(0.0, 1.0, 1001)
    task = task_space_result(t).metrics(steady_window=0.1).task
    assert task is not None
    figures = zip(task.rms, task.peak, task.steady_state, strict=True)
    rows = dict(zip(task.labels, figures, strict=True))
    tail = t >= 0.9 - 1e-12
    x = rows["position x [m]"]  # 3 mm · sin(2πt): RMS 3/√2 mm, peak 3 mm, mean over the tail
    assert x[0] == pytest.approx(0.003 / np.sqrt(2), rel=1e-3)
    assert x[1] == pytest.approx(0.003, rel=1e-5)
    assert x[2] == pytest.approx(np.mean(0.003 * np.sin(2 * np.pi * t[tail])))
    assert rows["position y [m]"] == (0.0, 0.0, 0.0)
    assert rows["position z [m]"] == pytest.approx((0.004, 0.004, 0.004))
    norm = rows["position ‖x_ref − x‖ [m]"]
    assert norm[1] == pytest.approx(np.hypot(0.003, 0.004), rel=1e-5)
    assert norm[2] == pytest.approx(np.hypot(x[2], 0.004))  # ‖mean of the vector‖
    angle = rows["orientation ‖log(R_d Rᵀ)‖ [rad]"]  # 0.02 t: RMS 0.02/√3, peak 0.02
    assert angle[:2] == pytest.approx((0.02 / np.sqrt(3), 0.02), rel=1e-3)
    force = rows["contact force ‖F‖ [N]"]  # ‖(0, −30, 40) t‖ = 50 t
    assert force == pytest.approx((50 / np.sqrt(3), 50.0, 50 * np.mean(t[tail])), rel=1e-3)
    assert json.dumps(task_space_result(t).metrics().as_dict(), allow_nan=False)


def test_a_task_space_run_s_table_leads_with_the_task_and_says_what_the_joint_error_is():
    t = np.linspace(0.0, 1.0, 101)
    table = task_space_result(t, pose=False).metrics().table()
    first, *_ = table.splitlines()
    assert first.split()[:4] == ["task", "RMS", "max", "|·|"]
    task_block, _, joints = table.partition("\n\n")
    assert "position ‖x_ref − x‖ [m]" in task_block
    assert "orientation" not in task_block  # a position task has none
    assert joints.startswith(Metrics.JOINT_ERROR_NOTE + ":\ntracking")
    assert "null space" in Metrics.JOINT_ERROR_NOTE
    assert all(len(line) <= 100 for line in table.splitlines())
    # a joint-space run's table is as before: the joint blocks alone
    plain = make_result(t, np.zeros((len(t), 2))).metrics()
    assert plain.task is None
    assert plain.table().startswith("tracking")
    assert "null space" not in plain.table()


@pytest.mark.parametrize(("window", "peak"), [((0.5, 1.0), 50.0), ((0.0, 0.5), 25.0)])
def test_the_task_metrics_follow_the_window(window, peak):
    t = np.linspace(0.0, 1.0, 101)
    task = task_space_result(t).metrics(window=window).task
    assert task is not None
    force = dict(zip(task.labels, task.peak, strict=True))["contact force ‖F‖ [N]"]
    assert force == pytest.approx(peak)  # ‖F‖ = 50 t [N] peaks at the window's end
