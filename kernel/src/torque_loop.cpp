// The joint torque loop as a stage after any law's τ_d (ctkit.controllers.torque_loop,
// ctkit.controllers.elastic), and the joint torque sensors' reading (ctkit.sim.joint_torque).
// Each entry is one scalar expression in the order numpy evaluates the Python one elementwise:
//   JointTorqueSensor.values     τ_J = u − B_m q̇ (rigid), τ_s = K (θ − q) + D (θ̇ − q̇) (elastic)
//   Channel.at                   τ̃ = τ + b_τ + w_τ,k
//   JointTorqueLoop.compute      r = K (θ̇ − ṽ),  τ_m = τ_d + K_τ (τ_d − τ̃) − D_τ r
//   ElasticJointCT.compute       τ_m + τ_ff,k
//   JointTorqueLoop.advance      τ_d, or (τ_m + K_τ τ̃ + D_τ r) / (1 + K_τ) when τ_m was changed
#include "torque_loop.hpp"

#include <cstddef>

namespace ctkit_kernel {

void torque_loop_setup(const Scenario &s, TorqueLoopState &tl) {
  for (Vec *x : {&tl.reading, &tl.omega, &tl.desired, &tl.rate, &tl.command, &tl.issued,
                 &tl.total, &tl.x})
    x->setZero(s.nv);
}

void read_joint_torque(const Scenario &s, TorqueLoopState &tl, int k, const Vec &q, const Vec &v,
                       const Vec &x, const std::vector<std::pair<int, int>> &elastic,
                       const Vec &input) {
  const int nv = s.nv;
  for (int i = 0; i < nv; ++i) {  // transmitted_torque: u − B_m q̇ (no rotor inertia: B q̈ = 0)
    tl.reading[i] = input[i] - s.torque_sensor_damping[i] * v[i];
    tl.omega[i] = v[i];
  }
  const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(elastic.size());
  for (std::ptrdiff_t e = 0; e < n; ++e) {  // ElasticJoints.spring_torque
    const auto [iq, iv] = elastic[static_cast<size_t>(e)];
    const double theta = x[e], omega = x[n + e];
    tl.reading[iv] =
        s.elastic_stiffness[iv] * (theta - q[iq]) + s.elastic_damping[iv] * (omega - v[iv]);
    tl.omega[iv] = omega;
  }
  if (!s.has_torque_reading) return;
  const double *w = s.torque_noise ? s.torque_noise + static_cast<std::ptrdiff_t>(k) * nv : nullptr;
  for (int i = 0; i < nv; ++i) {
    double value = tl.reading[i] + s.torque_bias[i];
    if (w != nullptr) value = value + w[i];
    tl.reading[i] = value;
  }
}

void torque_loop_command(const Scenario &s, TorqueLoopState &tl, int k, const Vec &v_read,
                         Vec &tau_cmd) {
  const int nv = s.nv;
  const std::ptrdiff_t at = static_cast<std::ptrdiff_t>(k) * nv;
  const double *ff = s.has_torque_feedforward ? s.torque_feedforward + at : nullptr;
  tl.desired = tau_cmd;
  for (int i = 0; i < nv; ++i) {
    const double desired = tl.desired[i], measured = tl.reading[i];
    const double rate = s.torque_spring[i] * (tl.omega[i] - v_read[i]);
    const double command =
        desired + s.torque_gain[i] * (desired - measured) - s.torque_derivative[i] * rate;
    tl.rate[i] = rate;
    tl.command[i] = command;
    tau_cmd[i] = ff != nullptr ? command + ff[i] : command;
  }
  tl.total = tau_cmd;
  if (s.torque_desired != nullptr)
    for (int i = 0; i < nv; ++i) {
      s.torque_desired[at + i] = tl.desired[i];
      s.torque_read[at + i] = tl.reading[i];
      s.torque_rate[at + i] = tl.rate[i];
    }
}

void torque_loop_enter(const Scenario &s, TorqueLoopState &tl, int k, Vec &u) {
  tl.issued = u;
  // ElasticJointCT.advance: the command itself when u is the total, else u − τ_ff,k
  const Vec *x = &u;
  if (s.has_torque_feedforward) {
    if (u == tl.total) {
      x = &tl.command;
    } else {
      const double *ff = s.torque_feedforward + static_cast<std::ptrdiff_t>(k) * s.nv;
      for (int i = 0; i < s.nv; ++i) tl.x[i] = u[i] - ff[i];
      x = &tl.x;
    }
  }
  // JointTorqueLoop.advance: τ_d when x is the command (np.array_equal), else the τ_d x stands for
  if (*x == tl.command) {
    u = tl.desired;
    return;
  }
  for (int i = 0; i < s.nv; ++i) {
    const double gain = s.torque_gain[i];
    tl.x[i] = ((*x)[i] + gain * tl.reading[i] + s.torque_derivative[i] * tl.rate[i]) /
              (1.0 + gain);
  }
  u = tl.x;
}

void torque_loop_leave(TorqueLoopState &tl, Vec &u) { u.swap(tl.issued); }

}  // namespace ctkit_kernel
