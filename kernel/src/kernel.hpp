// ctkit's compiled closed loop: one scenario's inputs and logs, and the functions over them.
//
// The loop is ctkit.sim.serial.run specialised to the computed-torque family
// (ctkit.controllers.computed_torque.CTLike), sliding mode (ctkit.controllers.sliding_mode) and
// Slotine–Li (ctkit.controllers.adaptive), and the plant of ctkit's own terms
// (ctkit.sim.plant.Plant: ABA, joint friction, joint stops, gravity compensation, a geared drive,
// DC motors with their currents, series elastic actuators with their motors, a constant
// disturbance; no user function), integrated by
// semi-implicit Euler or RK4 with substeps under a zero-order hold. Every operation is written in
// the order the Python path performs it, so that both round alike (see loop.cpp).
#pragma once

#include <Eigen/Core>
#include <pinocchio/multibody/fwd.hpp>

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace ctkit_kernel {

using Model = pinocchio::ModelTpl<double, 0, pinocchio::JointCollectionDefaultTpl>;
using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;

/// A gain K applied as K x: a diagonal (``diag``) or a full matrix (``matrix``).
struct Gain {
  bool diagonal = true;
  Vec diag;
  Mat matrix;
};

/// How M̂ is formed: M̂(q) by CRBA on the controller's model, a constant diagonal, a matrix.
enum Inertia : int { INERTIA_MODEL = 0, INERTIA_DIAGONAL = 1, INERTIA_MATRIX = 2 };

/// How N̂ is formed: none, N̂(q, q̇) by RNEA, ĝ(q), or a table of one row per sample.
enum Nonlinear : int {
  NONLINEAR_NONE = 0,
  NONLINEAR_MODEL = 1,
  NONLINEAR_GRAVITY = 2,
  NONLINEAR_TABLE = 3
};

/// How a run ended: NONFINITE when the controller's command (before the plant's saturation) was
/// NaN or infinite at the last sample logged.
/// The controller's velocity v~ under sensing: the measured one (with the measurement delay, bias
/// and noise), or an estimator's from the measured angles q~.
enum Velocity : int { VELOCITY_MEASURED = 0, VELOCITY_ESTIMATED = 1 };

/// The velocity estimators of ctkit.sensing, each a recursion over the measured angle q~_k.
enum Estimator : int {
  ESTIMATOR_BACKWARD = 0,   // v^_k = (q~_k − q~_{k−1}) / T
  ESTIMATOR_LOW_PASS = 1,   // v^_k = a v^_{k−1} + (1 − a) (q~_k − q~_{k−1}) / T
  ESTIMATOR_ALPHA_BETA = 2  // p = x^ + T v^; r = q~ − p; x^ ← p + α r; v^ ← v^ + (β/T) r
};

/// The controller's law: the CT-like family (CTLaw), sliding mode (SlidingLaw), or Slotine–Li
/// adaptive control (AdaptiveLaw).
enum Law : int { LAW_CT = 0, LAW_SLIDING = 1, LAW_ADAPTIVE = 2 };

/// Sliding mode's switching function φ(s): sign(s), sat(s/ε) = clip(s/ε, −1, 1), tanh(s/ε).
enum Switching : int { SWITCH_SIGN = 0, SWITCH_SAT = 1, SWITCH_TANH = 2 };

enum Status : int { RUNNING = 0, COMPLETED = 1, DIVERGED = 2, FAILED = 3, NONFINITE = 4 };

/// The plain fields of a Scenario, each once: X(C++ type, name, initial value, doc). The struct
/// declares them, the bindings expose them (read-write), ctkit.sim.compiled fills them by name
/// (its producer is checked by mypy against ScenarioFields in ctkit_kernel/_core.pyi, and
/// tests/test_law_contract.py checks that stub against this list). Adding a field: one line here,
/// one in the stub, its producer in ctkit.sim.compiled, and its use in loop.cpp.
#define CTKIT_SCENARIO_FIELDS(X)                                                                 \
  /* sizes and timing */                                                                         \
  X(int, nq, 0, "configuration size")                                                            \
  X(int, nv, 0, "velocity size")                                                                 \
  X(int, steps, 0, "samples")                                                                    \
  X(int, n_sub, 1, "plant steps per control period")                                             \
  X(double, dt, 1e-3, "control period [s]")                                                      \
  X(bool, rk4, true, "RK4, else semi-implicit Euler")                                            \
  X(double, max_state_sq, 1e12, "the divergence bound on |(q, v)|^2")                            \
  /* the plant (the truth) */                                                                    \
  X(bool, plant_euclidean, true, "q + dq on the plant, else pinocchio's integrate")             \
  X(bool, has_limit, false, "the plant saturates |u| <= limit")                                  \
  X(Vec, limit, Vec(), "the plant's torque limit [N m]")                                         \
  X(bool, has_friction, false, "viscous friction B")                                             \
  X(Vec, friction, Vec(), "B [N m s/rad]")                                                       \
  X(bool, has_coulomb, false, "(with has_friction) the regularised Coulomb part")                \
  X(Vec, coulomb, Vec(), "F_c [N m]")                                                            \
  X(Vec, velocity_scale, Vec(), "v_s [rad/s]")                                                   \
  X(bool, has_constant, false, "a constant disturbance")                                         \
  X(Vec, constant, Vec(), "tau_D,const [N m]")                                                   \
  /* the controller: tau = M (qdd_d - u) + N, clipped (ctkit.controllers.computed_torque.CTLaw) */ \
  X(bool, control_euclidean, true, "e = q_d - q, else q_d (-) q on the controller's model")     \
  X(bool, one_rnea, false, "M = M(q), N = N(q, v): the inner loop is one RNEA")                  \
  X(int, inertia, INERTIA_DIAGONAL, "how M is formed (Inertia)")                                 \
  X(Vec, inertia_diag, Vec(), "a constant diagonal M [kg m^2]")                                  \
  X(Mat, inertia_matrix, Mat(), "a constant M [kg m^2]")                                         \
  X(int, nonlinear, NONLINEAR_NONE, "how N is formed (Nonlinear)")                               \
  X(bool, feedforward, true, "qdd_d is fed forward")                                             \
  X(bool, integrating, false, "Ki != 0")                                                         \
  X(bool, anti_windup, false, "a joint clamps or back-calculates")                               \
  X(Vec, tracking, Vec(), "K_t Ki^-1 per joint (back-calculation)")                              \
  X(bool, has_control_limit, false, "the controller clips its own output")                       \
  X(Vec, control_limit, Vec(), "the controller's own output limit [N m]")                        \
  /* sensing and delay (ctkit.sensing): what the controller sees, and when its command acts */ \
  X(bool, sensing, false, "the controller sees (q~, v~), not the state (q, v)")                 \
  X(int, measurement_delay, 0, "dm: q~_k, v~_k are measured from sample max(k - dm, 0)")       \
  X(bool, quantise, false, "the encoder: q <- r nearbyint(q / r) where r > 0")                  \
  X(Vec, resolution, Vec(), "r per coordinate [rad] (0: that one is not quantised)")           \
  X(bool, has_position_bias, false, "q~ gains the bias b_q")                                    \
  X(Vec, position_bias, Vec(), "b_q [rad]")                                                     \
  X(int, velocity, VELOCITY_MEASURED, "the controller's v~ (Velocity)")                            \
  X(bool, has_velocity_bias, false, "(measured) v~ gains the bias b_v")                         \
  X(Vec, velocity_bias, Vec(), "b_v [rad/s]")                                                   \
  X(int, estimator, ESTIMATOR_BACKWARD, "the velocity estimator (Estimator)")                   \
  X(Vec, estimator_gain, Vec(), "a (low-pass), or alpha (alpha-beta), per joint")              \
  X(Vec, estimator_rate, Vec(), "beta / T per joint (alpha-beta) [1/s]")                        \
  X(int, command_delay, 0, "d: the torque applied over [t_k, t_k+1) is u_{k-d} (0 for k < d)")  \
  X(bool, has_torque_reading, false, "log the joint torque sensors' tau_J + b_tau + w_tau")       \
  X(Vec, torque_bias, Vec(), "b_tau [N m]")                                                      \
  /* the initial state */                                                                        \
  X(Vec, q0, Vec(), "q at t0 [rad]")                                                             \
  X(Vec, v0, Vec(), "v at t0 [rad/s]")                                                          \
  /* sliding mode (ctkit.controllers.sliding_mode.SlidingLaw): tau = M q..s + C q.s + g + K phi */ \
  X(int, law, LAW_CT, "the controller's law (Law)")                                              \
  X(int, switching, SWITCH_SIGN, "phi(s) of sliding mode (Switching)")                          \
  X(Vec, width, Vec(), "the boundary layer eps per joint [rad/s] (sat, tanh)")                  \
  X(double, inertia_scale, 1.0, "alpha_M of the estimate: M = alpha_M M(q)")                    \
  X(double, coriolis_scale, 1.0, "alpha_C: C = alpha_C C(q, v) (0: no Coriolis term)")          \
  X(double, gravity_scale, 1.0, "alpha_g: g = alpha_g g(q) (0: none)")                         \
  /* Slotine-Li (ctkit.controllers.adaptive.AdaptiveLaw): tau = Y P phi + Y pi_known + Kv r */  \
  X(int, parameters, 0, "p: the unknowns phi")                                                   \
  X(Mat, basis, Mat(), "P (10 n, p): pi = pi_known + P phi")                                     \
  X(bool, has_known, false, "pi_known is not zero")                                              \
  X(Vec, known, Vec(), "pi_known (10 n)")                                                        \
  X(Vec, phi0, Vec(), "phi at t0 (p)")                                                           \
  X(double, inertia_rate, 0.0, "k [1/s]: Y at q..r + k r")                                       \
  X(bool, project_masses, false, "phi_i <- max(phi_i, 0) where mass_mask_i after each step")    \
  X(Vec, mass_mask, Vec(), "1 where phi_i is a mass, else 0 (p)") \
  /* the plant's terms (ctkit.sim.plant): joint stops, gravity compensation */                  \
  X(bool, has_stops, false, "the joint stops (JointStops) push back beyond the limits")          \
  X(Vec, stop_lower, Vec(), "the stops' lower limits per v coordinate (-inf: no stop) [rad]")    \
  X(Vec, stop_upper, Vec(), "the stops' upper limits per v coordinate (+inf: no stop) [rad]")    \
  X(Vec, stop_stiffness, Vec(), "k per v coordinate [N m/rad]")                                  \
  X(Vec, stop_damping, Vec(), "d per v coordinate [N m s/rad]")                                  \
  X(bool, has_gravcomp, false, "tau_gc = g_gc(q) on the gravity-compensation model is added")    \
  /* the actuators (ctkit.sim.plant.Actuation, Motor): the input map and the motors' currents */ \
  X(bool, has_input_gain, false, "the held net torque is gain u (- tau_D,const), not u")          \
  X(Vec, input_gain, Vec(), "joint torque per unit input [N m/V] (0: a full DC motor's joint)")   \
  X(bool, has_motor, false, "full DC motors: the armature currents i are state, tau += N K_m i") \
  X(Vec, motor_torque_constant, Vec(), "N K_m [N m/A]")                                           \
  X(Vec, motor_back_emf, Vec(), "N K_b [V s/rad]")                                                \
  X(Vec, motor_resistance, Vec(), "R [Ohm]")                                                      \
  X(Vec, motor_inductance, Vec(), "L [H]")                                                       \
  /* series elastic actuators (ctkit.sim.elastic.ElasticJoints): the motors' state (theta, w) */ \
  X(bool, has_elastic, false, "elastic joints: the motors' (theta, theta') are state")           \
  X(Vec, elastic_inertia, Vec(), "B per v coordinate (> 0: that joint is elastic) [kg m^2]")     \
  X(Vec, elastic_motor_damping, Vec(), "B_m per v coordinate [N m s/rad]")                       \
  X(Vec, elastic_stiffness, Vec(), "K per v coordinate [N m/rad]")                               \
  X(Vec, elastic_damping, Vec(), "D per v coordinate [N m s/rad]")                               \
  X(Vec, elastic_theta0, Vec(), "theta(0) per v coordinate [rad]")                               \
  X(Vec, elastic_omega0, Vec(), "theta'(0) per v coordinate [rad/s]")                              \
  /* observers, tabulated disturbances (ctkit.controllers.observers; branch kernel-observers) */ \
  X(int, observer, 0, "the CT law's observer: 0 none, 1 DisturbanceEstimator, 2 MomentumObserver") \
  X(bool, observer_compensate, true, "tau += the observer's estimate (else it is only logged)")   \
  X(Vec, observer_gain, Vec(), "l [N m s/rad] (estimator) or K_O [1/s] (momentum) per joint")  \
  X(double, observer_inertia_scale, 1.0, "alpha_M of the momentum observer's model")            \
  X(double, observer_coriolis_scale, 1.0, "alpha_C of the momentum observer's model")           \
  X(double, observer_gravity_scale, 1.0, "alpha_g of the momentum observer's model (0: none)")  \
  X(bool, has_table_disturbance, false, "tau_D(t) interpolated in a table (TabulatedDisturbance)") \
  X(Vec, disturbance_times, Vec(), "the table's times, strictly increasing (rows) [s]")         \
  X(Mat, disturbance_values, Mat(), "tau_D at those times (rows, nv) [N m]")                    \
  /* ---- */                                                                                       \
  /* the task-space family (ctkit.controllers.cartesian etc., branch kernel-task) */               \
  X(int, task_law, 0, "the task-space law (TaskLaw in task.hpp: 0 none, 1 Cartesian CT, 2 impedance, 3 hybrid)") \
  X(int, task_frame, 0, "the task frame's index in the controller's model") \
  X(int, task_dim, 0, "m: the task's rows") \
  X(Vec, task_rows, Vec(), "the rows of the twist [v; w] the task keeps (m whole numbers)") \
  X(bool, task_pose, false, "e = (p_d - p, log(R_d R^T)), else (p_d - p)[rows]") \
  X(Mat, task_kp, Mat(), "Kp (m, m) [1/s^2] (the impedance's K_d)") \
  X(bool, task_kp_diagonal, true, "Kp is applied as its diagonal") \
  X(Mat, task_kd, Mat(), "Kd (m, m) [1/s] (the impedance's D_d)") \
  X(bool, task_kd_diagonal, true, "Kd is applied as its diagonal") \
  X(bool, task_dynamic, false, "the dynamically consistent inverse (else damped least squares)") \
  X(bool, task_operational, false, "the operational-space formulation (Cartesian CT)") \
  X(double, task_threshold, 0.05, "eps: damping starts below sigma_min = eps") \
  X(double, task_max_damping, 0.05, "lambda_max") \
  X(bool, task_posture, false, "a null-space posture task (nv > m)") \
  X(double, posture_kp, 0.0, "Kp0 [1/s^2]") \
  X(double, posture_kd, 0.0, "Kd0 [1/s]") \
  X(Vec, posture_target, Vec(), "q_p (nq) [rad]") \
  X(bool, task_has_inertia, false, "the impedance's desired inertia M_d") \
  X(Mat, task_inertia_inv, Mat(), "M_d^-1 (m, m)") \
  X(Vec, task_normal, Vec(), "hybrid: the contact normal n (3, world)") \
  X(Vec, task_normal_task, Vec(), "hybrid: n_t, n in task coordinates (m)") \
  X(Mat, task_selection, Mat(), "hybrid: S = I - n_t n_t^T (m, m)") \
  X(double, task_force, 0.0, "hybrid: f_d [N]") \
  X(double, task_force_kp, 0.0, "hybrid: k_f") \
  X(double, task_force_ki, 0.0, "hybrid: k_i [1/s]") \
  X(double, task_normal_damping, 0.0, "hybrid: k_v [1/s]") \
  X(Mat, task_position, Mat(), "the Cartesian reference's p_d per sample (steps, 3) [m]") \
  X(Mat, task_rotation, Mat(), "R_d per sample, row-major (steps, 9)") \
  X(Mat, task_velocity, Mat(), "[p_d'; w_d] per sample (steps, 6) [m/s, rad/s]") \
  X(Mat, task_acceleration, Mat(), "[p_d''; w_d'] per sample (steps, 6) [m/s^2, rad/s^2]") \
  X(int, task_log_width, 0, "the task signals' log's columns (set_task_log)") \
  X(bool, task_log_frame, false, "the log ends with the frame's p (3) and R (9, row-major)") \
  /* ---- */                                                                                       \
  /* the contact plane and force sensing (ctkit.taskspace.contact, branch kernel-contact) */       \
  X(bool, has_contact, false, "a contact plane pushes on a point of a frame (ContactForce)")     \
  X(int, contact_frame, 0, "the touching frame's index in the plant's model")                    \
  X(Vec, contact_point, Vec(), "a point of the plane (3) [m], world")                            \
  X(Vec, contact_normal, Vec(), "the plane's unit normal (3), towards free space")               \
  X(double, contact_stiffness, 0.0, "k [N/m]")                                                   \
  X(double, contact_damping, 0.0, "d [N s/m]")                                                   \
  X(double, contact_friction, 0.0, "Coulomb's mu (0: frictionless)")                             \
  X(double, contact_slip_velocity, 1e-3, "v_s [m/s], friction's regularisation")                 \
  X(Vec, contact_offset, Vec(), "the contact point in the frame (3) [m]")                        \
  X(bool, has_force_channel, false, "the force sensor reads F + b_F (+ w_F,k), not F")           \
  X(Vec, force_bias, Vec(), "b_F (3) [N]")                                                       \
  /* DirectForceControl and JointImpedance (ctkit.controllers.direct_force, .impedance) */       \
  X(int, force_frame, 0, "the force law's frame index in the controller's model")                \
  X(Vec, force_target, Vec(), "F_d (3) [N]")                                                     \
  X(Mat, force_projector, Mat(), "P (3, 3): the force-controlled directions")                    \
  X(Mat, force_free, Mat(), "I - P (3, 3)")                                                      \
  X(bool, force_hold, false, "the hold K_h (x_h - x) - D_h x' of the free directions acts")      \
  X(Vec, force_hold_position, Vec(), "x_h (3) [m]")                                              \
  X(bool, has_force_limit, false, "|F_c| is cut at force_limit")                                 \
  X(double, force_limit, 0.0, "F_max [N]")                                                       \
  X(bool, force_gravity, true, "g^(q) of the controller's model is added")                       \
  X(bool, impedance_inertia, false, "JointImpedance's M_d: tau_ext = J_s^T F is read")           \
  X(Mat, impedance_inertia_inverse, Mat(), "M_d^-1 (nv, nv)")                                    \
  /* ---- */                                                                                       \
  /* the joint torque loop (ctkit.controllers.torque_loop, branch kernel-torque-loop) */           \
  X(bool, has_torque_loop, false, "tau_m = tau_d + K_t (tau_d - tau_s) - D_t K (w - v~) [+ ff]")  \
  X(Vec, torque_gain, Vec(), "K_tau per v coordinate (0 on rigid joints) [-]")                    \
  X(Vec, torque_derivative, Vec(), "D_tau per v coordinate (0 on rigid joints) [s]")              \
  X(Vec, torque_spring, Vec(), "the loop's K per v coordinate (0 on rigid joints) [N m/rad]")     \
  X(bool, has_torque_feedforward, false, "tau_m gains the table's row (set_torque_feedforward)")  \
  X(Vec, torque_sensor_damping, Vec(), "B_m of the sensor's rigid joints: tau_J = u - B_m v")     \
  /* ---- */                                                                                       \
  /* the benchmark (branch kernel-bench) */                                                        \
  /* ---- */                                                                                       \
  /* the voltage drive (branch kernel-drive) */                                                    \
  X(bool, has_drive, false, "V = a tau_cmd + b v~ after the controller's clip (VoltageDrive)")    \
  X(Vec, drive_volt_per_torque, Vec(), "a = R/(N K_m) per v coordinate [V/(N m)]")                \
  X(Vec, drive_back_emf, Vec(), "b = K_b N per v coordinate [V s/rad]")                           \
  /* Slotine-Li's hold correction (branch kernel-hold) */                                          \
  X(bool, hold_correction, false, "Slotine-Li adapts on r - r_hold (the zero-order hold's part)") \
  /* ---- */                                                                                       \
  /* the end of the fields */

struct LoopState;  // the state a run carries between calls (loop.cpp)

/// One scenario: the plant, the controller, the reference, the logs, and how far it got.
///
/// Arrays are row-major (steps, n) blocks owned by Python (the binding keeps them alive).
struct Scenario {
  Scenario();
  ~Scenario();
  Scenario(const Scenario &) = delete;
  Scenario &operator=(const Scenario &) = delete;

  // the plain fields, each declared once (CTKIT_SCENARIO_FIELDS above)
#define CTKIT_DECLARE_FIELD(type, name, init, doc) type name = init;
  CTKIT_SCENARIO_FIELDS(CTKIT_DECLARE_FIELD)
#undef CTKIT_DECLARE_FIELD

  // the models: the plant (the truth), the controller's or null (model-free)
  const Model *plant = nullptr;
  const Model *control = nullptr;
  // the gravity-compensation model (its bodies the compensated fractions), or null
  // (set_gravcomp_model)
  const Model *gravcomp = nullptr;
  // kernel-observers: the momentum observer's model or null (set_observer_model), and the
  // observer's estimate at the samples (steps, nv) [N·m] or null (set_observer_log)
  const Model *observer_model = nullptr;
  double *observer_log = nullptr;
  // the controller's gains and per-joint conditional integration (set_gains)
  Gain kp, kd, ki;
  Eigen::Array<bool, Eigen::Dynamic, 1> clamp;
  // sliding mode's Λ and K (set_sliding); Slotine–Li's Λ, K_v and Γ (set_adaptive)
  Gain lam, switch_gain, kv, gamma;
  // Slotine–Li's estimate φ̂ at the samples, (steps, parameters), or null (set_adaptive_log)
  double *phi_log = nullptr;
  // N̂ at the samples for NONLINEAR_TABLE (set_nonlinear_table), (steps, nv) [N·m]
  const double *nonlinear_table = nullptr;

  // the full DC motors' currents at the samples (steps, nv) [A], or null (set_motor_log)
  double *motor_current = nullptr;
  // the elastic joints' motor angles and velocities at the samples (steps, nv) each (their
  // coordinates; the rigid ones' entries are left as they were), or null (set_elastic_logs)
  double *motor_position = nullptr, *motor_velocity = nullptr;

  // the measurement noise w_q (steps, nq), w_v and w_tau (steps, nv), drawn up front, or null
  // (set_noise)
  const double *position_noise = nullptr, *velocity_noise = nullptr, *torque_noise = nullptr;

  // kernel-torque-loop: the feedforward τ_ff (steps, nv) or null (set_torque_feedforward), and
  // the loop's logs τ_d, τ_s as read and K (θ̇ − q̇), (steps, nv) each (set_torque_loop_logs)
  const double *torque_feedforward = nullptr;
  double *torque_desired = nullptr, *torque_read = nullptr, *torque_rate = nullptr;

  // kernel-drive: the voltage drive's log of the torque request τ_cmd (steps, nv) (set_drive_log)
  double *drive_request = nullptr;

  // the reference, (steps, nq) and (steps, nv) twice (set_reference)
  const double *q_ref = nullptr, *v_ref = nullptr, *a_ref = nullptr;

  // the logs, each (steps, n) row-major: q (nq), q̇, e = q_d ⊖ q on the plant, τ_cmd, τ (null:
  // not saturating, τ is τ_cmd), ε and q̈_calc (nv)
  double *q_log = nullptr, *v_log = nullptr, *error_log = nullptr, *tau_cmd = nullptr,
         *tau = nullptr, *integral = nullptr, *a_cmd = nullptr;
  // with sensing: what the controller saw, q~ (nq) and v~ (nv), and the joint torque sensors'
  // reading (nv) or null (set_measured_logs)
  double *q_measured = nullptr, *v_measured = nullptr, *torque_measured = nullptr;
  // kernel-task: the task signals e, w, sigma_min, lambda and the law's own (steps,
  // task_log_width), or null (set_task_log)
  double *task_log = nullptr;

  // kernel-contact: the contact's logs F (steps, 3) [N], δ (steps, 1) [m] and J_pᵀ F (steps, nv)
  // [N m] (set_contact_logs), the force sensor's reading (steps, 3) or null, its noise w_F
  // (steps, 3) or null (set_force_noise)
  double *contact_force = nullptr, *contact_penetration = nullptr, *contact_torque_log = nullptr,
         *force_measured = nullptr;
  const double *force_noise = nullptr;
  // kernel-contact: the force laws' gains (set_direct_force: K_F, K_I, K_h, D_h (3), K_v (nv);
  // set_impedance: K_d, D_d (nv)) and signals' logs (set_force_law_logs: F, e, ξ, F_c (steps, 3)
  // each, or τ_ext (steps, nv))
  Gain force_kp, force_ki, hold_stiffness, hold_damping, joint_damping, impedance_stiffness,
      impedance_damping;
  double *applied_force = nullptr, *force_error = nullptr, *force_integral = nullptr,
         *force_command = nullptr, *external_torque = nullptr;

  // progress
  int count = 0;          // samples logged
  int status = RUNNING;
  double stop_time = 0.0;  // when it diverged [s]
  std::string error;       // what failed (status FAILED)
  std::unique_ptr<LoopState> loop;
};

/// Run ``scenario`` until ``until`` samples are logged (or it ends); never throws.
void run_scenario(Scenario &scenario, int until);

/// Asked now and then by the calling thread with the fraction of the samples done; ``false`` stops
/// every worker (at its next piece of ``poll_every`` samples).
using Poll = std::function<bool(double)>;

/// Run every scenario until ``until`` samples, spread over ``threads`` threads (the calling one
/// included), ``poll`` asked every ``poll_every`` samples the calling thread runs.
void run_scenarios(const std::vector<Scenario *> &scenarios, int until, int threads,
                   const Poll &poll = Poll(), int poll_every = 256);

/// The next sample ``scenario`` will log (its samples logged so far, as far as it ran).
int next_sample(const Scenario &scenario);

/// The integrator ε where ``scenario``'s loop stands (after its last advance), or its start.
Vec integral_state(const Scenario &scenario);

/// Slotine–Li's φ̂ where ``scenario``'s loop stands (after its last advance), or φ̂(0).
Vec adaptive_state(const Scenario &scenario);

/// The minimal C++ computed-torque loop the benchmark measures against: τ = RNEA(q, q̇, q̈_calc),
/// q̈_calc = q̈_d + Kd ė + Kp e; the plant one ABA per step (Euler) or four (RK4); q, q̇, τ
/// logged into ``q_log`` (steps, nq), ``v_log`` (steps, nv), ``tau_log`` (steps, nv).
void reference_loop(const Model &model, bool rk4, int steps, double dt, const double *q_ref,
                    const double *v_ref, const double *a_ref, const Vec &q0, double kp, double kd,
                    double *q_log, double *v_log, double *tau_log);

/// The minimal C++ sliding-mode loop (exact model, scalar Λ, K, ε, tanh):
/// τ = M(q) q̈_s + C(q, q̇) q̇_s + g(q) + K tanh(s/ε); the plant and logs as reference_loop's.
void sliding_reference_loop(const Model &model, bool rk4, int steps, double dt,
                            const double *q_ref, const double *v_ref, const double *a_ref,
                            const Vec &q0, double lam, double gain, double width, double *q_log,
                            double *v_log, double *tau_log);

/// The minimal C++ Slotine–Li loop (scalar Λ, K_v, Γ; π = P φ): τ = Y P φ̂ + K_v r,
/// φ̂ ← φ̂ + dt Γ (Y P)ᵀ r, Y by two joint-torque regressors; the plant and logs as
/// reference_loop's.
void adaptive_reference_loop(const Model &model, bool rk4, int steps, double dt,
                             const double *q_ref, const double *v_ref, const double *a_ref,
                             const Vec &q0, double lam, double kv, double gamma, const Mat &basis,
                             const Vec &phi0, double *q_log, double *v_log, double *tau_log);

/// The seconds one ABA plus one RNEA take on ``model`` at ``q`` (q̇ = 0.1, q̈ = 0.2), the median
/// of ``repeats`` rounds of ``calls`` pairs: the dynamics floor of one scenario-step.
double dynamics_floor(const Model &model, const Vec &q, int calls, int repeats);

/// The model wrapped by a ``pinocchio.Model`` Python object, or null if it is not one.
const Model *model_from_python(void *object);

/// The configuration and velocity sizes of ``model``.
int model_nq(const Model &model);
int model_nv(const Model &model);
/// The joints of ``model``, the universe included (π has 10 (njoints − 1) entries).
int model_njoints(const Model &model);

/// The (q index, v index) of each single-coordinate joint of ``model`` (nq = nv = 1: revolute,
/// prismatic), in the model's order: the coordinates that can have a joint stop.
std::vector<std::pair<int, int>> single_coordinates(const Model &model);

}  // namespace ctkit_kernel
