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
    # ----
    # task space (branch kernel-task)
    # ----
    # contact (branch kernel-contact)
    # ----
    # torque loop (branch kernel-torque-loop)
    # ----
    # benchmark (branch kernel-bench)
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
    def __init__(self) -> None: ...
    def set_models(self, plant: object, control: object | None) -> None: ...
    def set_gravcomp_model(self, gravcomp: object | None) -> None: ...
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
    def set_reference(
        self, q_ref: NDArray[np.float64], v_ref: NDArray[np.float64], a_ref: NDArray[np.float64]
    ) -> None: ...
    def set_nonlinear_table(self, table: NDArray[np.float64]) -> None: ...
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
