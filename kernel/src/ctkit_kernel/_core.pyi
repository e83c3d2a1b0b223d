"""Type stubs of ctkit's compiled closed loop (kernel/src/bindings.cpp)."""

from collections.abc import Callable, Sequence
from typing import TypedDict

import numpy as np
from numpy.typing import NDArray

PINOCCHIO_VERSION: str
INTERFACE: int
RUNNING: int
COMPLETED: int
DIVERGED: int
FAILED: int
NONFINITE: int

class ScenarioFields(TypedDict):
    """A Scenario's plain fields, as kernel/src/kernel.hpp's CTKIT_SCENARIO_FIELDS lists them.

    tests/test_law_contract.py checks this class against that list (names, order and types).
    """

    nq: int
    nv: int
    steps: int
    n_sub: int
    dt: float
    rk4: bool
    max_state_sq: float
    plant_euclidean: bool
    has_limit: bool
    limit: NDArray[np.float64]
    has_friction: bool
    friction: NDArray[np.float64]
    has_coulomb: bool
    coulomb: NDArray[np.float64]
    velocity_scale: NDArray[np.float64]
    has_constant: bool
    constant: NDArray[np.float64]
    control_euclidean: bool
    one_rnea: bool
    inertia: int
    inertia_diag: NDArray[np.float64]
    inertia_matrix: NDArray[np.float64]
    nonlinear: int
    feedforward: bool
    integrating: bool
    anti_windup: bool
    tracking: NDArray[np.float64]
    has_control_limit: bool
    control_limit: NDArray[np.float64]
    sensing: bool
    measurement_delay: int
    quantise: bool
    resolution: NDArray[np.float64]
    has_position_bias: bool
    position_bias: NDArray[np.float64]
    velocity: int
    has_velocity_bias: bool
    velocity_bias: NDArray[np.float64]
    estimator: int
    estimator_gain: NDArray[np.float64]
    estimator_rate: NDArray[np.float64]
    command_delay: int
    has_torque_reading: bool
    torque_bias: NDArray[np.float64]
    q0: NDArray[np.float64]
    v0: NDArray[np.float64]
    law: int
    switching: int
    width: NDArray[np.float64]
    inertia_scale: float
    coriolis_scale: float
    gravity_scale: float
    parameters: int
    basis: NDArray[np.float64]
    has_known: bool
    known: NDArray[np.float64]
    phi0: NDArray[np.float64]
    inertia_rate: float
    project_masses: bool
    mass_mask: NDArray[np.float64]
    has_stops: bool
    stop_lower: NDArray[np.float64]
    stop_upper: NDArray[np.float64]
    stop_stiffness: NDArray[np.float64]
    stop_damping: NDArray[np.float64]
    has_gravcomp: bool
    has_input_gain: bool
    input_gain: NDArray[np.float64]
    has_motor: bool
    motor_torque_constant: NDArray[np.float64]
    motor_back_emf: NDArray[np.float64]
    motor_resistance: NDArray[np.float64]
    motor_inductance: NDArray[np.float64]
    has_elastic: bool
    elastic_inertia: NDArray[np.float64]
    elastic_motor_damping: NDArray[np.float64]
    elastic_stiffness: NDArray[np.float64]
    elastic_damping: NDArray[np.float64]
    elastic_theta0: NDArray[np.float64]
    elastic_omega0: NDArray[np.float64]
    # observers (branch kernel-observers)
    observer: int
    observer_compensate: bool
    observer_gain: NDArray[np.float64]
    observer_inertia_scale: float
    observer_coriolis_scale: float
    observer_gravity_scale: float
    has_table_disturbance: bool
    disturbance_times: NDArray[np.float64]
    disturbance_values: NDArray[np.float64]
    # ----
    # task space (branch kernel-task)
    task_law: int
    task_frame: int
    task_dim: int
    task_rows: NDArray[np.float64]
    task_pose: bool
    task_kp: NDArray[np.float64]
    task_kp_diagonal: bool
    task_kd: NDArray[np.float64]
    task_kd_diagonal: bool
    task_dynamic: bool
    task_operational: bool
    task_threshold: float
    task_max_damping: float
    task_posture: bool
    posture_kp: float
    posture_kd: float
    posture_target: NDArray[np.float64]
    task_has_inertia: bool
    task_inertia_inv: NDArray[np.float64]
    task_normal: NDArray[np.float64]
    task_normal_task: NDArray[np.float64]
    task_selection: NDArray[np.float64]
    task_force: float
    task_force_kp: float
    task_force_ki: float
    task_normal_damping: float
    task_position: NDArray[np.float64]
    task_rotation: NDArray[np.float64]
    task_velocity: NDArray[np.float64]
    task_acceleration: NDArray[np.float64]
    task_log_width: int
    task_log_frame: bool
    # ----
    # contact (branch kernel-contact)
    has_contact: bool
    contact_frame: int
    contact_point: NDArray[np.float64]
    contact_normal: NDArray[np.float64]
    contact_stiffness: float
    contact_damping: float
    contact_friction: float
    contact_slip_velocity: float
    contact_offset: NDArray[np.float64]
    has_force_channel: bool
    force_bias: NDArray[np.float64]
    force_frame: int
    force_target: NDArray[np.float64]
    force_projector: NDArray[np.float64]
    force_free: NDArray[np.float64]
    force_hold: bool
    force_hold_position: NDArray[np.float64]
    has_force_limit: bool
    force_limit: float
    force_gravity: bool
    impedance_inertia: bool
    impedance_inertia_inverse: NDArray[np.float64]
    # ----
    # torque loop (branch kernel-torque-loop)
    has_torque_loop: bool
    torque_gain: NDArray[np.float64]
    torque_derivative: NDArray[np.float64]
    torque_spring: NDArray[np.float64]
    has_torque_feedforward: bool
    torque_sensor_damping: NDArray[np.float64]
    # ----
    # benchmark (branch kernel-bench)
    # ----
    # voltage drive (branch kernel-drive)
    has_drive: bool
    drive_volt_per_torque: NDArray[np.float64]
    drive_back_emf: NDArray[np.float64]
    # Slotine-Li's hold correction (branch kernel-hold)
    hold_correction: bool
    # ----

class Scenario:
    """One scenario; its plain fields (:class:`ScenarioFields`) are read-write attributes."""

    @property
    def count(self) -> int: ...
    @property
    def status(self) -> int: ...
    @property
    def stop_time(self) -> float: ...
    @property
    def error(self) -> str: ...
    @property
    def integral_state(self) -> NDArray[np.float64]: ...
    @property
    def adaptive_state(self) -> NDArray[np.float64]: ...
    @property
    def observer_state(self) -> tuple[NDArray[np.float64], ...] | None: ...
    @property
    def hold_state(self) -> tuple[NDArray[np.float64], NDArray[np.float64] | None] | None: ...
    @property
    def task_integral(self) -> float: ...
    def set_task_log(self, log: NDArray[np.float64] | None) -> None: ...
    def __init__(self) -> None: ...
    def set_models(self, plant: object, control: object | None) -> None: ...
    def set_gravcomp_model(self, gravcomp: object | None) -> None: ...
    def set_observer_model(self, observer: object | None) -> None: ...
    def set_observer_log(self, log: NDArray[np.float64] | None) -> None: ...
    def set_motor_log(self, current: NDArray[np.float64] | None) -> None: ...
    def set_elastic_logs(
        self, position: NDArray[np.float64] | None, velocity: NDArray[np.float64] | None
    ) -> None: ...
    def set_gains(
        self,
        kp: NDArray[np.float64],
        kd: NDArray[np.float64],
        ki: NDArray[np.float64],
        clamp: Sequence[bool],
    ) -> None: ...
    def set_sliding(self, lam: NDArray[np.float64], k: NDArray[np.float64]) -> None: ...
    def set_adaptive(
        self, lam: NDArray[np.float64], kv: NDArray[np.float64], gamma: NDArray[np.float64]
    ) -> None: ...
    def set_adaptive_log(self, phi_hat: NDArray[np.float64]) -> None: ...
    def set_torque_feedforward(self, table: NDArray[np.float64] | None) -> None: ...
    def set_torque_loop_logs(
        self,
        desired: NDArray[np.float64] | None,
        measured: NDArray[np.float64] | None,
        rate: NDArray[np.float64] | None,
    ) -> None: ...
    def set_drive_log(self, request: NDArray[np.float64] | None) -> None: ...
    def set_reference(
        self, q_ref: NDArray[np.float64], v_ref: NDArray[np.float64], a_ref: NDArray[np.float64]
    ) -> None: ...
    def set_nonlinear_table(self, table: NDArray[np.float64]) -> None: ...
    def set_contact_logs(
        self,
        force: NDArray[np.float64] | None,
        penetration: NDArray[np.float64] | None,
        torque: NDArray[np.float64] | None,
        measured: NDArray[np.float64] | None = None,
    ) -> None: ...
    def set_force_noise(self, noise: NDArray[np.float64] | None) -> None: ...
    def set_direct_force(
        self,
        force_kp: NDArray[np.float64],
        force_ki: NDArray[np.float64],
        hold_stiffness: NDArray[np.float64],
        hold_damping: NDArray[np.float64],
        damping: NDArray[np.float64],
    ) -> None: ...
    def set_impedance(
        self, stiffness: NDArray[np.float64], damping: NDArray[np.float64]
    ) -> None: ...
    def set_force_law_logs(
        self,
        applied: NDArray[np.float64] | None,
        error: NDArray[np.float64] | None = None,
        integral: NDArray[np.float64] | None = None,
        command: NDArray[np.float64] | None = None,
        external: NDArray[np.float64] | None = None,
    ) -> None: ...
    @property
    def force_state(self) -> NDArray[np.float64]: ...
    def set_noise(
        self,
        position: NDArray[np.float64] | None,
        velocity: NDArray[np.float64] | None,
        torque: NDArray[np.float64] | None = None,
    ) -> None: ...
    def set_measured_logs(
        self,
        q_measured: NDArray[np.float64],
        v_measured: NDArray[np.float64],
        torque: NDArray[np.float64] | None = None,
    ) -> None: ...
    def set_logs(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        error: NDArray[np.float64],
        tau_cmd: NDArray[np.float64],
        tau: NDArray[np.float64] | None,
        integral: NDArray[np.float64],
        a_cmd: NDArray[np.float64],
    ) -> None: ...

def run(
    scenarios: Sequence[Scenario],
    until: int,
    threads: int,
    progress: Callable[[float], object] | None = None,
    poll_every: int = 256,
) -> None: ...
def reference_loop(
    model: object,
    rk4: bool,
    dt: float,
    q_ref: NDArray[np.float64],
    v_ref: NDArray[np.float64],
    a_ref: NDArray[np.float64],
    q0: NDArray[np.float64],
    kp: float,
    kd: float,
    q_log: NDArray[np.float64],
    v_log: NDArray[np.float64],
    tau_log: NDArray[np.float64],
) -> None: ...
def cartesian_reference_loop(
    model: object,
    rk4: bool,
    dt: float,
    frame: int,
    pose: bool,
    position: NDArray[np.float64],
    rotation: NDArray[np.float64],
    velocity: NDArray[np.float64],
    acceleration: NDArray[np.float64],
    q0: NDArray[np.float64],
    kp: float,
    kd: float,
    posture_kp: float,
    posture_kd: float,
    posture: NDArray[np.float64],
    threshold: float,
    max_damping: float,
    q_log: NDArray[np.float64],
    v_log: NDArray[np.float64],
    tau_log: NDArray[np.float64],
) -> None: ...
def sliding_reference_loop(
    model: object,
    rk4: bool,
    dt: float,
    q_ref: NDArray[np.float64],
    v_ref: NDArray[np.float64],
    a_ref: NDArray[np.float64],
    q0: NDArray[np.float64],
    lam: float,
    k: float,
    width: float,
    q_log: NDArray[np.float64],
    v_log: NDArray[np.float64],
    tau_log: NDArray[np.float64],
) -> None: ...
def adaptive_reference_loop(
    model: object,
    rk4: bool,
    dt: float,
    q_ref: NDArray[np.float64],
    v_ref: NDArray[np.float64],
    a_ref: NDArray[np.float64],
    q0: NDArray[np.float64],
    lam: float,
    kv: float,
    gamma: float,
    basis: NDArray[np.float64],
    phi0: NDArray[np.float64],
    q_log: NDArray[np.float64],
    v_log: NDArray[np.float64],
    tau_log: NDArray[np.float64],
) -> None: ...
def model_sizes(model: object) -> tuple[int, int]: ...
def dynamics_floor(model: object, q: NDArray[np.float64], calls: int = 2000, repeats: int = 7) -> float: ...
def law_floor(
    model: object,
    q: NDArray[np.float64],
    calls: Sequence[str],
    frame: int,
    count: int = 2000,
    repeats: int = 7,
    cpu: bool = False,
) -> float: ...
