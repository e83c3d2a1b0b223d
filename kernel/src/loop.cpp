// The closed loop of one scenario: the CT-like controller sampled every dt, its torque held while
// the plant is integrated (ZOH), every sample logged.
//
// The operations mirror the Python path one for one, in its order, so that they round alike:
//   ctkit.controllers.pid.PIDKernel.acceleration   q̈_calc = [q̈_d] + Kd ė + Kp e + Ki ε
//   ctkit.controllers.computed_torque.CTLike       τ = M̂ q̈_calc + N̂ (one RNEA when exact), clip
//   ctkit.controllers.sliding_mode.SlidingMode     τ = M̂ q̈_s + Ĉ q̇_s + ĝ + K φ(s) (the law SlidingLaw)
//   ctkit.controllers.adaptive.SlotineLiAdaptive   τ = Y P φ̂ + Y π_known + K_v r, φ̂ += dt Γ (Y P)ᵀ r
//                                                  (r − r_hold with the hold correction: hold.cpp)
//   ctkit.sim.checks.saturate                      u = min(max(τ_cmd, −limit), limit)
//   ctkit.controllers.pid.PIDKernel.advance        ε ← ε + dt ε̇ (clamp, back-calculation)
//   ctkit.sim.plant.Plant                          q̈ = ABA(q, q̇, u − τ_D,const − τ_f)
//   ctkit.sim.friction.JointFriction.resisting     τ_f = B q̇ [+ F_c min(max(q̇/v_s, −1), 1)]
//   ctkit.sim.plant.JointStops.torque              τ_stop = −k δ − d q̇, pushing back only
//   ctkit.sim.plant.GravityCompensation.torque     τ_gc = g_gc(q) (computeGeneralizedGravity)
//   ctkit.sim.plant.Plant.input_torque, Motor      gain u − τ_D,const; τ + N K_m i, L di/dt
//   ctkit.sim.elastic.ElasticJoints                τ + K (θ − q) + D (θ̇ − q̇); B θ̈ + B_m θ̇ + τ_s = u
//   ctkit.sim.steppers.euler_period / rk4_period   n_sub steps of h = dt / n_sub
//   ctkit.sensing                                  q~ = r nearbyint(q / r) + b_q + w_q, v~, the
//                                                  estimators, the command's delay line
// Pinocchio's algorithms are called with Eigen::Ref arguments and the LOCAL convention, the
// signatures the pin wheel instantiated (and its Python bindings call).
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include <Eigen/LU>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <functional>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include "contact.hpp"
#include "hold.hpp"
#include "kernel.hpp"
#include "observers.hpp"
#include "torque_loop.hpp"
#include "drive.hpp"
#include "task.hpp"

namespace ctkit_kernel {

using Data = pinocchio::DataTpl<double, 0, pinocchio::JointCollectionDefaultTpl>;
using VecRef = Eigen::Ref<const Vec>;
using RowMap = Eigen::Map<const Vec>;
using OutMap = Eigen::Map<Vec>;

namespace {

/// One model and its workspace: the dynamics the loop calls.
struct Dynamics {
  const Model *model;
  Data data;
  explicit Dynamics(const Model &m) : model(&m), data(m) {}

  const Vec &aba(const Vec &q, const Vec &v, const Vec &tau) {
    return pinocchio::aba(*model, data, VecRef(q), VecRef(v), VecRef(tau),
                          pinocchio::Convention::LOCAL);
  }
  const Vec &rnea(const Vec &q, const Vec &v, const Vec &a) {
    return pinocchio::rnea(*model, data, VecRef(q), VecRef(v), VecRef(a));
  }
  /// M(q), both triangles (as pinocchio.crba returns it).
  const Mat &mass(const Vec &q) {
    pinocchio::crba(*model, data, VecRef(q), pinocchio::Convention::LOCAL);
    data.M.triangularView<Eigen::StrictlyLower>() =
        data.M.transpose().triangularView<Eigen::StrictlyLower>();
    return data.M;
  }
  const Vec &nonlinear(const Vec &q, const Vec &v) {
    return pinocchio::nonLinearEffects(*model, data, VecRef(q), VecRef(v));
  }
  const Vec &gravity(const Vec &q) {
    return pinocchio::computeGeneralizedGravity(*model, data, VecRef(q));
  }
  /// Y_τ(q, q̇, q̈) with Y_τ π = RNEA (pinocchio.computeJointTorqueRegressor).
  const Mat &regressor(const Vec &q, const Vec &v, const Vec &a) {
    return pinocchio::computeJointTorqueRegressor(*model, data, VecRef(q), VecRef(v), VecRef(a));
  }
  /// C(q, q̇) with Ṁ − 2C skew-symmetric (pinocchio.computeCoriolisMatrix).
  const Mat &coriolis(const Vec &q, const Vec &v) {
    return pinocchio::computeCoriolisMatrix(*model, data, VecRef(q), VecRef(v));
  }
};

/// min(max(x, −limit), limit) with NaN kept, as numpy's minimum and maximum keep it.
void clip(const Vec &x, const Vec &limit, Vec &out) {
  out.resize(x.size());
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double value = x[i], l = limit[i];
    out[i] = std::isnan(value) ? value : std::min(std::max(value, -l), l);
  }
}

/// K x for a diagonal or full gain.
void apply(const Gain &gain, const Vec &x, Vec &out) {
  if (gain.diagonal)
    out = gain.diag.cwiseProduct(x);
  else
    out.noalias() = gain.matrix * x;
}

}  // namespace

/// What a run carries between calls of run_scenario: the models' workspaces and the state.
struct LoopState {
  Dynamics plant;
  std::unique_ptr<Dynamics> own_control;
  Dynamics *control = nullptr;  // the controller's dynamics: its own, or the plant's when it
                                // computes with the very plant model (one workspace, warm)
  Vec q, v, integral, error, velocity_error, a, term, tau, tau_cmd, u, excess, rate;
  Vec sliding_v, sliding_a, phi, gravity;  // sliding mode: q̇_s, q̈_s, φ(s), ĝ
  Mat scaled;                               // α M(q) or α C(q, q̇)
  // Slotine–Li: φ̂, the regressor Y(q, q̇, q̇_r, q̈_r) (nv, 10 n), Y P (nv, p), and scratch
  Vec phi_hat, phi_rate, phi_step, arg_v, arg_a, zero;
  Mat full, reduced;
  Vec acc, q_next, step, v2, v3, v4, a1, a2, a3, a4, q_stage, tau_net, band;
  // what the controller reads: the state (q, v), or with sensing the measurement (qm, vm)
  Vec qm, vm;
  const Vec *cq = &q, *cv = &v;
  // the velocity estimator's state: q~_{k-1}, and the tracker's x^_{k-1} and v^_{k-1}
  Vec previous, position, rate_estimate;
  // the command's delay line: the saturated commands u_{k-d} ... u_{k-1}, oldest at ``head``
  std::vector<Vec> line;
  int head = 0;
  Vec applied, held;
  Vec input;  // the input applied over the last period, u_{k−1−d} (0 before the run)
  // the plant's terms: the gravity-compensation model's workspace, the limited coordinates
  // (q index, v index) of the joint stops and their torque τ_stop (zero elsewhere)
  std::unique_ptr<Dynamics> gravcomp;
  std::vector<std::pair<int, int>> stops;
  Vec stop;
  // the plant's term state x (the full DC motors' currents i, or the elastic joints' motors
  // (θ_E, θ̇_E), as ctkit.sim.plant.Plant stacks it), RK4's stages of it and its rates
  Vec current, x2, x3, x4, d1, d2, d3, d4;
  std::vector<std::pair<int, int>> elastic;  // the elastic joints' (q index, v index)
  // the force sensor's reading F [N] (world axes) at the current sample, as the controller reads
  // it (zero without a contact): written by the contact plane's code (branch kernel-contact)
  // before the law is computed, read by the force-sensing laws (kernel-task, kernel-contact)
  Eigen::Vector3d force_reading = Eigen::Vector3d::Zero();
  // kernel-observers: its state (declared here, set up at the end of the constructor)
  std::unique_ptr<ObserverState> observer;  // the CT-like law's observer, or null
  double time = 0.0;                        // t of the plant's next evaluation (period) [s]
  Vec table;                                // τ_D(t) of the tabulated disturbance [N·m]
  // ----
  // kernel-task: its state (declared here, set up at the end of the constructor)
  std::unique_ptr<TaskState> task;  // the task-space law's state (task.hpp), or null
  // ----
  // kernel-contact: its state (declared here, set up at the end of the constructor)
  std::unique_ptr<ContactState> contact;  // the contact plane's workspace (contact.cpp), or null
  std::unique_ptr<ForceLawState> force_law;  // a force law's workspace (force_law.cpp), or null
  // ----
  // kernel-torque-loop: its state (declared here, set up at the end of the constructor)
  TorqueLoopState torque_loop;  // the joint torque sensors' reading and the loop's terms
  // ----
  // kernel-drive: its state (declared here, set up at the end of the constructor)
  DriveState drive;  // the voltage drive's back-EMF and issued voltage (drive.cpp)
  // kernel-hold: its state (declared here, set up at the end of the constructor)
  std::unique_ptr<HoldState> hold;  // Slotine–Li's zero-order hold correction (hold.cpp), or null
  // ----
  int k = 0;
  explicit LoopState(const Scenario &s) : plant(*s.plant) {
    if (s.has_gravcomp) gravcomp = std::make_unique<Dynamics>(*s.gravcomp);
    if (s.has_stops) {  // the single-coordinate joints with a stop (finite limits)
      for (const auto &[iq, iv] : single_coordinates(*s.plant))
        if (std::isfinite(s.stop_lower[iv])) stops.emplace_back(iq, iv);
      stop.setZero(s.nv);
    }
    if (s.has_motor)  // i(0) = 0 (Motor.initial_state)
      for (Vec *x : {&current, &x2, &x3, &x4, &d1, &d2, &d3, &d4}) x->setZero(s.nv);
    if (s.has_elastic) {  // x(0) = (θ(0), θ̇(0)) on the elastic joints (ElasticJoints.x0)
      for (const auto &[iq, iv] : single_coordinates(*s.plant))
        if (s.elastic_inertia[iv] > 0.0) elastic.emplace_back(iq, iv);
      const Eigen::Index n = static_cast<Eigen::Index>(elastic.size());
      for (Vec *x : {&current, &x2, &x3, &x4, &d1, &d2, &d3, &d4}) x->setZero(2 * n);
      for (Eigen::Index e = 0; e < n; ++e) {
        current[e] = s.elastic_theta0[elastic[e].second];
        current[n + e] = s.elastic_omega0[elastic[e].second];
      }
    }
    if (s.control == s.plant) {
      control = &plant;
    } else if (s.control != nullptr) {
      own_control = std::make_unique<Dynamics>(*s.control);
      control = own_control.get();
    }
    q = s.q0;
    v = s.v0;
    integral = Vec::Zero(s.nv);
    // Pinocchio's integrate and difference write into outputs of the right size only
    for (Vec *x : {&error, &velocity_error, &a, &term, &tau, &tau_cmd, &u, &excess, &rate, &acc,
                   &step, &v2, &v3, &v4, &a1, &a2, &a3, &a4, &tau_net, &band, &sliding_v, &sliding_a, &phi, &gravity})
      x->setZero(s.nv);
    q_next.setZero(s.nq);
    q_stage.setZero(s.nq);
    phi_hat = s.phi0;
    for (Vec *x : {&arg_v, &arg_a, &zero}) x->setZero(s.nv);
    if (s.sensing) {
      qm.setZero(s.nq);
      vm.setZero(s.nv);
      cq = &qm;
      cv = &vm;
      previous.setZero(s.nv);
      position.setZero(s.nv);
      rate_estimate.setZero(s.nv);
    }
    // nothing was commanded before the run: u_j = 0 for j < 0
    line.assign(static_cast<size_t>(std::max(s.command_delay, 0)), Vec::Zero(s.nv));
    applied.setZero(s.nv);
    held.setZero(s.nv);
    input.setZero(s.nv);
    // kernel-observers: its set-up
    if (s.observer != OBSERVER_NONE) observer = std::make_unique<ObserverState>(s);
    if (s.has_table_disturbance) table.setZero(s.nv);
    // ----
    // kernel-task: its set-up
    if (s.task_law != TASK_NONE) task = std::make_unique<TaskState>(s);
    // ----
    // kernel-contact: its set-up
    if (s.has_contact) contact = std::make_unique<ContactState>(s);
    if (is_force_law(s.law)) force_law = std::make_unique<ForceLawState>(s);
    // ----
    // kernel-torque-loop: its set-up
    if (s.has_torque_loop || s.has_torque_reading) torque_loop_setup(s, torque_loop);
    // ----
    // kernel-drive: its set-up
    if (s.has_drive) drive_setup(s, drive);
    // kernel-hold: its set-up
    if (s.hold_correction) hold = std::make_unique<HoldState>(s);
    // ----
  }
};

Scenario::Scenario() = default;
Scenario::~Scenario() = default;

namespace {

/// q ⊕ d on the plant.
void plus(const Scenario &s, Dynamics &plant, const Vec &q, const Vec &d, Vec &out) {
  if (s.plant_euclidean)
    out = q + d;
  else
    pinocchio::integrate(*plant.model, q, d, out);
}

/// The joint stops' τ_stop(q, q̇) into st.stop (JointStops.torque, each limited coordinate one
/// scalar expression in numpy's order; exactly zero elsewhere):
///   δ = q − q_upper if > 0, else q − q_lower if < 0, else 0;  p = −k δ − d q̇;
///   τ_stop = min(p, 0) if δ > 0, max(p, 0) if δ < 0, else 0 (push back only).
void stop_torque(const Scenario &s, LoopState &st, const Vec &q, const Vec &v) {
  for (const auto &[iq, iv] : st.stops) {
    const double x = q[iq], above = x - s.stop_upper[iv], below = x - s.stop_lower[iv];
    const double delta = above > 0.0 ? above : (below < 0.0 ? below : 0.0);
    const double push = -s.stop_stiffness[iv] * delta - s.stop_damping[iv] * v[iv];
    // numpy's minimum and maximum: NaN propagates (std::min(NaN, 0) returns its first argument)
    st.stop[iv] = delta > 0.0 ? std::min(push, 0.0) : (delta < 0.0 ? std::max(push, 0.0) : 0.0);
  }
}

/// τ_s = K (θ − q) + D (θ̇ − q̇) of the elastic joint at v coordinate ``iv``
/// (ElasticJoints.spring_torque; its ``apply`` forms the same sum as a matrix product, which
/// rounds in another order: the two agree to round-off).
double spring(const Scenario &s, int iv, double theta, double omega, double q, double v) {
  return s.elastic_stiffness[iv] * (theta - q) + s.elastic_damping[iv] * (omega - v);
}

/// The plant's acceleration ABA(q, q̇, τ + f_x − τ_f + τ_stop + τ_gc) under the held net torque
/// τ and the actuator's state ``x`` (null: none), the terms added in the order of RunSpec.terms
/// (ctkit.sim.plant._chain), each as its ``apply``:
///   motor     τ + N K_m i (Motor.apply), or the springs τ + τ_s (ElasticJoints.apply);
///   friction  τ_f = B q̇ + F_c sat(q̇/v_s), sat(x) = min(max(x, −1), 1) (JointFriction.resisting:
///             elementwise products, a quotient and min/max: the same roundings as numpy's);
///   stops     τ + τ_stop(q, q̇) (JointStops.apply);
///   gravcomp  τ + g_gc(q) on the compensation model (GravityCompensation.apply).
const Vec &acceleration(const Scenario &s, LoopState &st, const Vec &q, const Vec &v,
                        const Vec &tau, const Vec *current = nullptr) {
  const Vec *net = &tau;
  if (current != nullptr && s.has_motor) {
    st.tau_net = *net + s.motor_torque_constant.cwiseProduct(*current);
    net = &st.tau_net;
  } else if (current != nullptr) {  // the springs: τ + τ_s on the elastic joints
    const Vec &x = *current;
    const Eigen::Index n = static_cast<Eigen::Index>(st.elastic.size());
    st.tau_net = *net;
    for (Eigen::Index e = 0; e < n; ++e) {
      const auto [iq, iv] = st.elastic[e];
      st.tau_net[iv] = st.tau_net[iv] + spring(s, iv, x[e], x[n + e], q[iq], v[iv]);
    }
    net = &st.tau_net;
  }
  if (s.has_friction) {
    if (!s.has_coulomb) {
      st.tau_net = *net - s.friction.cwiseProduct(v);
    } else {
      for (Eigen::Index i = 0; i < v.size(); ++i) {
        const double x = v[i] / s.velocity_scale[i];
        // numpy's maximum and minimum: NaN propagates (std::max(NaN, -1) returns its first)
        st.band[i] = std::isnan(x) ? x : std::min(std::max(x, -1.0), 1.0);
      }
      st.tau_net = *net - (s.friction.cwiseProduct(v) + s.coulomb.cwiseProduct(st.band));
    }
    net = &st.tau_net;
  }
  if (s.has_stops) {
    stop_torque(s, st, q, v);
    st.tau_net = *net + st.stop;
    net = &st.tau_net;
  }
  if (s.has_gravcomp) {
    st.tau_net = *net + st.gravcomp->gravity(q);
    net = &st.tau_net;
  }
  if (s.has_table_disturbance) {  // the load τ − τ_D(t) (Load.apply, after the other terms)
    table_disturbance(s, st.time, st.table);
    st.tau_net = *net - st.table;
    net = &st.tau_net;
  }
  if (s.has_contact) {  // τ + J_pᵀ F (ContactForce.apply, after the user's load: contact.cpp)
    st.tau_net = *net + contact_torque(s, *st.contact, q, v);
    net = &st.tau_net;
  }
  return st.plant.aba(q, v, *net);
}

/// ẋ under the held input u, into ``out``: the motors' di/dt = (u − R i − N K_b q̇) / L
/// (Motor.rate), or the elastic joints' (θ̇, (τ_m − B_m θ̇ − τ_s) / B) (ElasticJoints.rate, whose
/// matrix product rounds in another order).
void state_rate(const Scenario &s, const LoopState &st, const Vec &q, const Vec &v, const Vec &x,
                const Vec &u, Vec &out) {
  if (s.has_motor) {
    out = ((u - s.motor_resistance.cwiseProduct(x)) - s.motor_back_emf.cwiseProduct(v))
              .cwiseQuotient(s.motor_inductance);
    return;
  }
  const Eigen::Index n = static_cast<Eigen::Index>(st.elastic.size());
  for (Eigen::Index e = 0; e < n; ++e) {
    const auto [iq, iv] = st.elastic[e];
    const double omega = x[n + e];
    out[e] = omega;
    out[n + e] = (u[iv] - s.elastic_motor_damping[iv] * omega -
                  spring(s, iv, x[e], omega, q[iq], v[iv])) /
                 s.elastic_inertia[iv];
  }
}

/// x after one semi-implicit Euler step of h under the held input u, with the step's new q, q̇:
/// the motors' backward Euler i ← (L i + h (u − N K_b q̇)) / (L + h R) (Motor.euler_state), or
/// the elastic joints' symplectic kick at q_n = q − h q̇ and drift (ElasticJoints.euler_state):
///   θ̇ ← (B θ̇ + h (τ_m − K (θ − q_n) + D q̇)) / (B + h (B_m + D)),  θ ← θ + h θ̇.
void euler_state(const Scenario &s, LoopState &st, const Vec &q, const Vec &v, const Vec &u,
                 double h) {
  Vec &x = st.current;
  if (s.has_motor) {
    x = (s.motor_inductance.cwiseProduct(x) + h * (u - s.motor_back_emf.cwiseProduct(v)))
            .cwiseQuotient(s.motor_inductance + h * s.motor_resistance);
    return;
  }
  const Eigen::Index n = static_cast<Eigen::Index>(st.elastic.size());
  for (Eigen::Index e = 0; e < n; ++e) {
    const auto [iq, iv] = st.elastic[e];
    const double B = s.elastic_inertia[iv], K = s.elastic_stiffness[iv];
    const double D = s.elastic_damping[iv], ve = v[iv];
    const double before = q[iq] - h * ve;
    const double omega = (B * x[n + e] + h * (u[iv] - K * (x[e] - before) + D * ve)) /
                         (B + h * (s.elastic_motor_damping[iv] + D));
    x[e] = x[e] + h * omega;
    x[n + e] = omega;
  }
}

/// (q, v) one control period on under the held net torque ``tau`` and the held input ``u`` (a
/// DC motor's voltage): ctkit.sim.steppers.euler_period and rk4_period, with the motors'
/// currents as the state x when the plant has them (Euler: x after (q, v) by backward Euler,
/// i ← (L i + h (u − N K_b q̇)) / (L + h R), Motor.euler_state; RK4: x with the four stages).
void period(const Scenario &s, LoopState &st, const Vec &tau, const Vec &u) {
  const int n = s.n_sub;
  const double h = s.dt / n;
  Vec &q = st.q, &v = st.v;
  const Vec *x = s.has_motor || s.has_elastic ? &st.current : nullptr;
  const double t = static_cast<double>(st.k) * s.dt;  // the period's start t_k = k dt
  if (!s.rk4) {
    for (int i = 0; i < n; ++i) {
      st.time = t + static_cast<double>(i) * h;
      v = v + h * acceleration(s, st, q, v, tau, x);
      st.step = h * v;
      plus(s, st.plant, q, st.step, st.q_next);
      q.swap(st.q_next);
      if (x != nullptr) euler_state(s, st, q, v, u, h);
    }
    return;
  }
  const double half = 0.5 * h, sixth = h / 6.0;
  for (int i = 0; i < n; ++i) {
    const double ts = t + static_cast<double>(i) * h;  // the stages at ts, ts + h/2 twice, ts + h
    st.time = ts;
    st.a1 = acceleration(s, st, q, v, tau, x);
    if (x != nullptr) {
      state_rate(s, st, q, v, st.current, u, st.d1);
      st.x2 = st.current + half * st.d1;
    }
    st.v2 = v + half * st.a1;
    st.step = half * v;
    plus(s, st.plant, q, st.step, st.q_stage);
    st.time = ts + half;
    st.a2 = acceleration(s, st, st.q_stage, st.v2, tau, x ? &st.x2 : nullptr);
    if (x != nullptr) {
      state_rate(s, st, st.q_stage, st.v2, st.x2, u, st.d2);
      st.x3 = st.current + half * st.d2;
    }
    st.v3 = v + half * st.a2;
    st.step = half * st.v2;
    plus(s, st.plant, q, st.step, st.q_stage);
    st.a3 = acceleration(s, st, st.q_stage, st.v3, tau, x ? &st.x3 : nullptr);
    if (x != nullptr) {
      state_rate(s, st, st.q_stage, st.v3, st.x3, u, st.d3);
      st.x4 = st.current + h * st.d3;
    }
    st.v4 = v + h * st.a3;
    st.step = h * st.v3;
    plus(s, st.plant, q, st.step, st.q_stage);
    st.time = ts + h;
    st.a4 = acceleration(s, st, st.q_stage, st.v4, tau, x ? &st.x4 : nullptr);
    if (x != nullptr) state_rate(s, st, st.q_stage, st.v4, st.x4, u, st.d4);
    st.step = sixth * (v + 2.0 * (st.v2 + st.v3) + st.v4);
    plus(s, st.plant, q, st.step, st.q_next);
    q.swap(st.q_next);
    v = v + sixth * (st.a1 + 2.0 * (st.a2 + st.a3) + st.a4);
    if (x != nullptr) st.current = st.current + sixth * (st.d1 + 2.0 * (st.d2 + st.d3) + st.d4);
  }
}

/// e = q_d ⊖ q (on the controller's model) and ė = q̇_d − q̇ at what the controller reads.
void tracking_error(const Scenario &s, LoopState &st, const RowMap &q_ref, const RowMap &v_ref) {
  const Vec &q = *st.cq, &v = *st.cv;
  if (s.control_euclidean) {
    st.error = q_ref - q;
  } else {
    Vec target = q_ref;
    pinocchio::difference(*st.control->model, q, target, st.error);
  }
  st.velocity_error = v_ref - v;
}

/// q̈_calc at sample k (PIDKernel.acceleration); remembers e.
void outer_loop(const Scenario &s, LoopState &st, int k) {
  const RowMap q_ref(s.q_ref + static_cast<std::ptrdiff_t>(k) * s.nq, s.nq);
  const RowMap v_ref(s.v_ref + static_cast<std::ptrdiff_t>(k) * s.nv, s.nv);
  const RowMap a_ref(s.a_ref + static_cast<std::ptrdiff_t>(k) * s.nv, s.nv);
  tracking_error(s, st, q_ref, v_ref);
  if (s.kp.diagonal && s.kd.diagonal) {
    st.a = s.kd.diag.cwiseProduct(st.velocity_error) + s.kp.diag.cwiseProduct(st.error);
  } else {
    apply(s.kd, st.velocity_error, st.a);
    apply(s.kp, st.error, st.term);
    st.a = st.a + st.term;
  }
  if (s.feedforward) st.a = a_ref + st.a;
  if (s.integrating) {
    apply(s.ki, st.integral, st.term);
    st.a = st.a + st.term;
  }
}

/// τ = M̂ q̈_calc + N̂ at sample k (CTLike.compute before its clip), into st.tau; on a
/// term-scaled estimate (M̂ = α_M M, Ĉ = α_C C, ĝ = α_g g) each term as ModelEstimate forms it:
///   one RNEA   α RNEA(q, q̇, a) when α_M = α_C = α_g = α; α (RNEA(q, q̇, a) − g) + α_g g when
///              α_M = α_C = α; else α_M (RNEA(q, 0, a) − g) + α_C (N(q, q̇) − g) + α_g g;
///   N̂ = α N (α_C = α_g = α), else α_C (N − g) + α_g g;  ĝ = α_g g (zeros when α_g = 0).
void inner_loop(const Scenario &s, LoopState &st, int k) {
  const Vec &q = *st.cq, &v = *st.cv;
  const double am = s.inertia_scale, ac = s.coriolis_scale, ag = s.gravity_scale;
  Dynamics &model = *(st.control != nullptr ? st.control : &st.plant);  // (none: not called)
  if (s.one_rnea) {
    if (am == ac && am == ag) {
      st.tau = model.rnea(q, v, st.a);
      if (am != 1.0) st.tau = am * st.tau;
    } else if (am == ac) {
      st.gravity = model.gravity(q);
      st.tau = am * (model.rnea(q, v, st.a) - st.gravity) + ag * st.gravity;
    } else {
      st.gravity = model.gravity(q);
      st.term = model.rnea(q, st.zero, st.a) - st.gravity;  // M a
      st.tau = am * st.term + ac * (model.nonlinear(q, v) - st.gravity) + ag * st.gravity;
    }
    return;
  }
  switch (s.inertia) {
    case INERTIA_MODEL:
      if (am == 1.0) {
        st.tau.noalias() = model.mass(q) * st.a;
      } else {
        st.scaled = am * model.mass(q);
        st.tau.noalias() = st.scaled * st.a;
      }
      break;
    case INERTIA_MATRIX:
      st.tau.noalias() = s.inertia_matrix * st.a;
      break;
    default:
      st.tau = s.inertia_diag.cwiseProduct(st.a);
  }
  switch (s.nonlinear) {
    case NONLINEAR_MODEL:
      if (ac == ag) {
        if (ac == 1.0)
          st.tau = st.tau + model.nonlinear(q, v);
        else
          st.tau = st.tau + ac * model.nonlinear(q, v);
      } else {
        st.gravity = model.gravity(q);
        st.term = ac * (model.nonlinear(q, v) - st.gravity) + ag * st.gravity;
        st.tau = st.tau + st.term;
      }
      break;
    case NONLINEAR_GRAVITY:
      if (ag == 0.0)
        st.tau.array() += 0.0;  // (+ zeros, as numpy adds them: −0 becomes +0)
      else if (ag == 1.0)
        st.tau = st.tau + model.gravity(q);
      else
        st.tau = st.tau + ag * model.gravity(q);
      break;
    case NONLINEAR_TABLE:
      st.tau = st.tau + RowMap(s.nonlinear_table + static_cast<std::ptrdiff_t>(k) * s.nv, s.nv);
      break;
    default:
      break;
  }
}

/// φ(s) of sliding mode, per joint, as numpy computes it: np.sign (0 at 0, NaN kept),
/// np.clip(s / ε, −1, 1) (NaN kept), np.tanh(s / ε).
double switch_value(int switching, double x, double width) {
  switch (switching) {
    case SWITCH_SAT: {
      const double y = x / width;
      return std::isnan(y) ? y : std::min(std::max(y, -1.0), 1.0);
    }
    case SWITCH_TANH:
      return std::tanh(x / width);
    default:
      return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : x);  // (±0 stays 0, NaN stays NaN)
  }
}

/// Sliding mode at sample k (SlidingSurface, then SlidingMode.compute and
/// ModelEstimate.reference_torque, in their order), τ into st.tau and s into st.a:
///   s = ė + Λe,  q̇_s = q̇_d + Λe,  q̈_s = q̈_d + Λė,
///   τ = (α_M M(q)) q̈_s [+ (α_C C(q, q̇)) q̇_s] + α_g g(q) + K φ(s).
void sliding_law(const Scenario &s, LoopState &st, int k) {
  const RowMap q_ref(s.q_ref + static_cast<std::ptrdiff_t>(k) * s.nq, s.nq);
  const RowMap v_ref(s.v_ref + static_cast<std::ptrdiff_t>(k) * s.nv, s.nv);
  const RowMap a_ref(s.a_ref + static_cast<std::ptrdiff_t>(k) * s.nv, s.nv);
  tracking_error(s, st, q_ref, v_ref);
  apply(s.lam, st.error, st.term);  // Λe
  st.a = st.velocity_error + st.term;
  st.sliding_v = v_ref + st.term;
  apply(s.lam, st.velocity_error, st.term);  // Λė
  st.sliding_a = a_ref + st.term;
  const Vec &q = *st.cq, &v = *st.cv;
  Dynamics &model = *st.control;
  if (s.inertia_scale == 1.0) {
    st.tau.noalias() = model.mass(q) * st.sliding_a;
  } else {
    st.scaled = s.inertia_scale * model.mass(q);
    st.tau.noalias() = st.scaled * st.sliding_a;
  }
  if (s.gravity_scale == 0.0)
    st.gravity.setZero();
  else if (s.gravity_scale == 1.0)
    st.gravity = model.gravity(q);
  else
    st.gravity = s.gravity_scale * model.gravity(q);
  if (s.coriolis_scale == 0.0) {
    st.tau = st.tau + st.gravity;
  } else {
    st.scaled = s.coriolis_scale * model.coriolis(q, v);
    st.term.noalias() = st.scaled * st.sliding_v;
    st.tau = st.tau + st.term + st.gravity;
  }
  const bool layer = s.switching != SWITCH_SIGN;
  for (int i = 0; i < s.nv; ++i)
    st.phi[i] = switch_value(s.switching, st.a[i], layer ? s.width[i] : 1.0);
  apply(s.switch_gain, st.phi, st.term);
  st.tau = st.tau + st.term;
}

/// Slotine–Li at sample k (SlotineLiAdaptive.compute and slotine_li_regressor, in their order),
/// τ into st.tau and r into st.a:
///   r = ė + Λe,  q̇_r = q̇_d + Λe,  q̈_r = q̈_d + Λė (+ k r),
///   Y = 1.25 Y_τ(q, (q̇ + q̇_r)/√5, 0.8 q̈_r) − 0.25 Y_τ(q, q̇ − q̇_r, 0),
///   τ = (Y P) φ̂ + K_v r [+ Y π_known].
void adaptive_law(const Scenario &s, LoopState &st, int k) {
  const RowMap q_ref(s.q_ref + static_cast<std::ptrdiff_t>(k) * s.nq, s.nq);
  const RowMap v_ref(s.v_ref + static_cast<std::ptrdiff_t>(k) * s.nv, s.nv);
  const RowMap a_ref(s.a_ref + static_cast<std::ptrdiff_t>(k) * s.nv, s.nv);
  tracking_error(s, st, q_ref, v_ref);
  apply(s.lam, st.error, st.term);  // Λe
  st.a = st.velocity_error + st.term;
  st.sliding_v = v_ref + st.term;
  apply(s.lam, st.velocity_error, st.term);  // Λė
  st.sliding_a = a_ref + st.term;
  if (s.inertia_rate != 0.0) st.sliding_a = st.sliding_a + s.inertia_rate * st.a;
  const Vec &q = *st.cq, &v = *st.cv;
  Dynamics &model = *st.control;
  const double root5 = std::sqrt(5.0);
  st.arg_v = (v + st.sliding_v) / root5;
  st.arg_a = 0.8 * st.sliding_a;
  st.full = 1.25 * model.regressor(q, st.arg_v, st.arg_a);
  st.arg_v = v - st.sliding_v;
  st.full = st.full - 0.25 * model.regressor(q, st.arg_v, st.zero);
  st.reduced.noalias() = st.full * s.basis;
  st.tau.noalias() = st.reduced * st.phi_hat;
  apply(s.kv, st.a, st.term);
  st.tau = st.tau + st.term;
  if (s.has_known) {
    st.term.noalias() = st.full * s.known;
    st.tau = st.tau + st.term;
  }
  if (st.hold)  // r_hold and r − r_hold (hold.cpp)
    hold_correct(s, *st.hold, *model.model, model.data, q, st.phi_hat, st.tau, st.a);
}

/// φ̂ ← φ̂ + dt Γ (Y P)ᵀ r (r − r_hold under the hold correction), then the masses max(φ̂_i, 0)
/// (NaN kept) when projecting (SlotineLiAdaptive.advance).
void adapt(const Scenario &s, LoopState &st) {
  if (st.hold) hold_enter(*st.hold, st.u);  // (the issued command: held over the period)
  st.phi_rate.noalias() = st.reduced.transpose() * (st.hold ? st.hold->r_adapt : st.a);
  apply(s.gamma, st.phi_rate, st.phi_step);
  st.phi_hat = st.phi_hat + s.dt * st.phi_step;
  if (!s.project_masses) return;
  for (Eigen::Index i = 0; i < st.phi_hat.size(); ++i)
    if (s.mass_mask[i] != 0.0 && !std::isnan(st.phi_hat[i]))
      st.phi_hat[i] = std::max(st.phi_hat[i], 0.0);
}

/// ε ← ε + dt ε̇ under the applied input u (PIDKernel.advance_applied and advance).
void advance(const Scenario &s, LoopState &st) {
  if (!s.integrating) return;
  st.rate = st.error;
  // Δ = u − τ_cmd exists only where something can saturate (else u *is* the command)
  bool excess = false;
  if (s.has_limit || s.has_control_limit) {
    st.excess = st.u - st.tau;
    excess = (st.excess.array() != 0.0).any();  // (NaN counts, as np.any counts it)
  }
  if (excess && s.anti_windup) {
    // Δ in the outer loop's units: M̂⁻¹ (u − τ_cmd)
    switch (s.inertia) {
      case INERTIA_MODEL:  // (M̂ = α_M M(q) of a term-scaled estimate)
        if (s.inertia_scale == 1.0) {
          st.excess = st.control->mass(*st.cq).partialPivLu().solve(st.excess);
        } else {
          st.scaled = s.inertia_scale * st.control->mass(*st.cq);
          st.excess = st.scaled.partialPivLu().solve(st.excess);
        }
        break;
      case INERTIA_MATRIX:
        st.excess = s.inertia_matrix.partialPivLu().solve(st.excess);
        break;
      default:
        st.excess = st.excess.cwiseQuotient(s.inertia_diag);
    }
    for (int i = 0; i < s.nv; ++i)
      if (s.clamp[i] && st.excess[i] * st.rate[i] < 0.0) st.rate[i] = 0.0;
    st.rate = st.rate + s.tracking.cwiseProduct(st.excess);
  }
  st.integral = st.integral + s.dt * st.rate;
}

/// The result's tracking error e = q_d ⊖ q on the plant (as ctkit.sim.logs.build_result forms
/// it): the controller's own e when both are formed alike.
void log_error(const Scenario &s, LoopState &st, int k, OutMap out) {
  if (s.plant_euclidean && s.control_euclidean && !s.sensing) {
    out = st.error;
    return;
  }
  const RowMap q_ref(s.q_ref + static_cast<std::ptrdiff_t>(k) * s.nq, s.nq);
  if (s.plant_euclidean) {
    out = q_ref - st.q;
    return;
  }
  st.q_stage = q_ref;
  pinocchio::difference(*st.plant.model, st.q, st.q_stage, st.excess);
  out = st.excess;
}

/// What the controller sees at sample k (ctkit.sensing), into st.qm and st.vm:
///   q~_k = Q_r(q_j) + b_q + w_q,k,  Q_r(x) = r nearbyint(x / r) (x where r = 0),  j = max(k − dm, 0)
///   v~_k = v_j + b_v + w_v,k (measured), or an estimator's v^_k from q~ (started at rest at q~_0)
/// (the true q_j and v_j are the logged ones: j <= k). Each entry is one scalar expression,
/// evaluated left to right as numpy evaluates the same expression elementwise.
void measure(const Scenario &s, LoopState &st, int k) {
  const int nq = s.nq, nv = s.nv, j = std::max(k - s.measurement_delay, 0);
  const double *q = s.q_log + static_cast<std::ptrdiff_t>(j) * nq;
  const double *v = s.v_log + static_cast<std::ptrdiff_t>(j) * nv;
  const double *wq =
      s.position_noise ? s.position_noise + static_cast<std::ptrdiff_t>(k) * nq : nullptr;
  const double *wv =
      s.velocity_noise ? s.velocity_noise + static_cast<std::ptrdiff_t>(k) * nv : nullptr;
  for (int i = 0; i < nq; ++i) {
    double x = q[i];
    if (s.quantise) {
      const double r = s.resolution[i];
      if (r > 0.0) x = r * std::nearbyint(x / r);
    }
    if (s.has_position_bias) x = x + s.position_bias[i];
    if (wq != nullptr) x = x + wq[i];
    st.qm[i] = x;
  }
  if (s.has_torque_reading)  // ctkit.sim.joint_torque at the true state with ctkit.sensing's
    // Channel, read before (read_joint_torque, torque_loop.cpp)
    OutMap(s.torque_measured + static_cast<std::ptrdiff_t>(k) * nv, nv) = st.torque_loop.reading;
  if (s.velocity == VELOCITY_MEASURED) {
    for (int i = 0; i < nv; ++i) {
      double x = v[i];
      if (s.has_velocity_bias) x = x + s.velocity_bias[i];
      if (wv != nullptr) x = x + wv[i];
      st.vm[i] = x;
    }
    return;
  }
  const double T = s.dt;
  if (k == 0) {  // at rest at the first measurement (VelocityEstimator.start), then one step
    st.previous = st.qm;
    st.position = st.qm;
    st.rate_estimate.setZero();
    st.vm.setZero();
  }
  for (int i = 0; i < nv; ++i) {
    const double y = st.qm[i];
    switch (s.estimator) {
      case ESTIMATOR_BACKWARD:
        st.vm[i] = (y - st.previous[i]) / T;
        break;
      case ESTIMATOR_LOW_PASS: {
        const double a = s.estimator_gain[i];
        st.vm[i] = a * st.vm[i] + (1.0 - a) * ((y - st.previous[i]) / T);
        break;
      }
      default: {  // ESTIMATOR_ALPHA_BETA
        const double p = st.position[i] + T * st.rate_estimate[i];
        const double r = y - p;
        st.position[i] = p + s.estimator_gain[i] * r;
        st.rate_estimate[i] = st.rate_estimate[i] + s.estimator_rate[i] * r;
        st.vm[i] = st.rate_estimate[i];
      }
    }
    st.previous[i] = y;
  }
}

/// The torque applied over [t_k, t_k+1): u_k itself, or u_{k−d} from the delay line (which takes
/// u_k in its place); ``push`` false only reads it (the last sample applies nothing).
const Vec &delayed(const Scenario &s, LoopState &st, bool push) {
  if (s.command_delay <= 0) return st.u;
  Vec &oldest = st.line[static_cast<size_t>(st.head)];
  st.applied = oldest;
  if (push) {
    oldest = st.u;
    st.head = (st.head + 1) % s.command_delay;
  }
  return st.applied;
}

void loop(Scenario &s, int until) {
  if (!s.loop) s.loop = std::make_unique<LoopState>(s);
  LoopState &st = *s.loop;
  const int nq = s.nq, nv = s.nv, last = s.steps - 1;
  const int end = std::min(until, s.steps);
  for (int &k = st.k; k < end; ++k) {
    const std::ptrdiff_t at = static_cast<std::ptrdiff_t>(k) * nv;
    OutMap(s.q_log + static_cast<std::ptrdiff_t>(k) * nq, nq) = st.q;
    OutMap(s.v_log + at, nv) = st.v;
    if (s.has_motor) OutMap(s.motor_current + at, nv) = st.current;
    if (s.has_elastic) {
      const size_t n = st.elastic.size();
      for (size_t e = 0; e < n; ++e) {
        s.motor_position[at + st.elastic[e].second] = st.current[static_cast<Eigen::Index>(e)];
        s.motor_velocity[at + st.elastic[e].second] =
            st.current[static_cast<Eigen::Index>(n + e)];
      }
    }
    if (k > 0) {  // the state the last period reached, checked before anything uses it
      const double size = st.q.squaredNorm() + st.v.squaredNorm();
      if (!(size < s.max_state_sq)) {
        s.status = DIVERGED;
        s.stop_time = static_cast<double>(k - 1) * s.dt + s.dt;
        return;
      }
    }
    if (s.has_torque_loop || s.has_torque_reading)  // the sensor at the true state (torque_loop.cpp)
      read_joint_torque(s, st.torque_loop, k, st.q, st.v, st.current, st.elastic, st.input);
    // the contact at the true state: its logs and the force sensor's reading (contact.cpp)
    if (s.has_contact) contact_sample(s, *st.contact, st.q, st.v, k, st.force_reading);
    if (s.sensing) {
      measure(s, st, k);
      OutMap(s.q_measured + static_cast<std::ptrdiff_t>(k) * nq, nq) = st.qm;
      OutMap(s.v_measured + at, nv) = st.vm;
    }
    if (st.task) {  // the task-space family (task.cpp)
      task_law(s, *st.task, *st.control->model, st.control->data, *st.cq, *st.cv,
               st.force_reading, k, st.tau, st.a);
    } else if (s.law == LAW_SLIDING) {
      sliding_law(s, st, k);
    } else if (s.law == LAW_ADAPTIVE) {
      if (s.phi_log != nullptr)  // φ̂ at the sample (before its advance)
        OutMap(s.phi_log + static_cast<std::ptrdiff_t>(k) * s.parameters, s.parameters) =
            st.phi_hat;
      adaptive_law(s, st, k);
    } else if (is_force_law(s.law)) {  // (force_law.cpp)
      force_law(s, *st.force_law, k, *st.cq, *st.cv, st.force_reading, st.error, st.tau);
    } else {
      outer_loop(s, st, k);
      inner_loop(s, st, k);
      if (st.observer) observe(s, *st.observer, k, *st.cq, *st.cv, st.a, st.tau);
    }
    // the command: the controller's own clip, then the plant's saturation
    if (s.has_control_limit)
      clip(st.tau, s.control_limit, st.tau_cmd);
    else
      st.tau_cmd = st.tau;
    if (s.has_torque_loop) torque_loop_command(s, st.torque_loop, k, *st.cv, st.tau_cmd);
    if (s.has_drive) drive_command(s, st.drive, k, *st.cv, st.tau_cmd);  // V (drive.cpp)
    if (s.has_limit)
      clip(st.tau_cmd, s.limit, st.u);
    else
      st.u = st.tau_cmd;
    log_error(s, st, k, OutMap(s.error_log + at, nv));
    OutMap(s.tau_cmd + at, nv) = st.tau_cmd;
    // the torque applied over [t_k, t_k+1) (u_{k-d} under a delay; pushed when it is applied)
    if (s.tau != nullptr) OutMap(s.tau + at, nv) = delayed(s, st, false);
    OutMap(s.integral + at, nv) = st.integral;
    OutMap(s.a_cmd + at, nv) = st.a;
    if (is_force_law(s.law)) force_law_log(s, *st.force_law, k);
    s.count = k + 1;
    // a command that is not finite is logged whole, then refused before anything applies it
    // (the plant's clip would turn an infinity into the limit): ctkit.sim.checks.finite_command
    if (!st.tau_cmd.allFinite()) {
      s.status = NONFINITE;
      s.stop_time = static_cast<double>(k) * s.dt;
      return;
    }
    if (k == last) {
      s.status = COMPLETED;
      ++k;
      return;
    }
    if (s.has_torque_loop) torque_loop_enter(s, st.torque_loop, k, st.u);  // u: the τ_d it is
    if (s.has_drive) drive_enter(s, st.drive, st.u);  // u: the torque the voltage stands for
    if (s.law == LAW_ADAPTIVE) {
      adapt(s, st);
    } else if (is_force_law(s.law)) {
      force_law_advance(s, *st.force_law, st.u, st.tau);  // (its own command: a torque loop
      // issues another, and hands back the τ_d its input stands for)
    } else {
      advance(s, st);
      if (st.observer) observer_advance(s, *st.observer, st.u);  // (the issued command u_k)
    }
    if (st.task) task_advance(s, *st.task);
    if (s.has_drive) drive_leave(st.drive, st.u);
    if (s.has_torque_loop) torque_loop_leave(st.torque_loop, st.u);
    const Vec &u = delayed(s, st, true);
    if (s.has_torque_reading || s.has_torque_loop) st.input = u;
    // the held net torque (Plant.input_torque): gain u − τ_D,const, into its own vector
    // (acceleration() writes st.tau_net)
    if (s.has_input_gain) {
      st.held = s.input_gain.cwiseProduct(u);
      if (s.has_constant) st.held = st.held - s.constant;
      period(s, st, st.held, u);
    } else if (s.has_constant) {
      st.held = u - s.constant;
      period(s, st, st.held, u);
    } else {
      period(s, st, u, u);
    }
  }
}

}  // namespace

void run_scenario(Scenario &s, int until) {
  if (s.status != RUNNING) return;
  try {
    loop(s, until);
  } catch (const std::exception &exc) {
    s.status = FAILED;
    s.error = exc.what();
  } catch (...) {
    s.status = FAILED;
    s.error = "unknown C++ exception";
  }
}

void run_scenarios(const std::vector<Scenario *> &scenarios, int until, int threads,
                   const Poll &poll, int poll_every) {
  const int n = static_cast<int>(scenarios.size());
  // no more workers than scenarios, nor than the CPU has threads (this work only computes)
  const int cpus = static_cast<int>(std::thread::hardware_concurrency());
  const int workers = std::max(1, std::min({threads, n, cpus > 0 ? cpus : threads}));
  const int every = std::max(1, poll_every);
  double total = 0.0;  // the samples to run
  for (const Scenario *s : scenarios)
    if (s->status == RUNNING) total += std::max(0, std::min(until, s->steps) - next_sample(*s));
  std::atomic<int> next{0};
  std::atomic<bool> stop{false};
  std::atomic<long long> done{0};
  // each scenario to its end, ``every`` samples at a time; the calling thread (worker 0) polls
  // between those pieces, and a poll that says stop ends every worker at its next piece
  auto work = [&](bool polling) {
    for (int i = next++; i < n && !stop; i = next++) {
      Scenario &s = *scenarios[i];
      while (s.status == RUNNING && next_sample(s) < std::min(until, s.steps) && !stop) {
        const int from = next_sample(s);
        run_scenario(s, std::min(from + every, until));
        done += next_sample(s) - from;
        if (polling && poll && !poll(total > 0 ? static_cast<double>(done) / total : 1.0))
          stop = true;
        if (next_sample(s) == from) break;  // (it ended: diverged or failed)
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(workers - 1);
  for (int w = 1; w < workers; ++w) {
    try {
      pool.emplace_back(work, false);
    } catch (const std::system_error &) {
      break;  // no thread to be had: the ones started (and this one) take every scenario
    }
  }
  work(true);
  for (std::thread &t : pool) t.join();
}

int next_sample(const Scenario &s) { return s.loop ? s.loop->k : 0; }

Vec integral_state(const Scenario &s) { return s.loop ? s.loop->integral : Vec::Zero(s.nv); }

Vec adaptive_state(const Scenario &s) { return s.loop ? s.loop->phi_hat : s.phi0; }

const ObserverState *observer_state(const Scenario &s) {  // (kernel-observers)
  return s.loop ? s.loop->observer.get() : nullptr;
}

Vec force_integral_state(const Scenario &s) {  // (kernel-contact)
  if (s.loop && s.loop->force_law) return s.loop->force_law->integral;
  return Vec::Zero(3);
}

double task_integral(const Scenario &s) {  // (kernel-task)
  return s.loop && s.loop->task ? s.loop->task->integral : 0.0;
}

const HoldState *hold_state(const Scenario &s) {  // (kernel-hold)
  return s.loop ? s.loop->hold.get() : nullptr;
}

}  // namespace ctkit_kernel
