// The force-sensing laws (branch kernel-contact), each operation in the order numpy evaluates
// the Python expression:
//   ctkit.controllers.direct_force.DirectForceControl
//     F = −F̃,  e = P (F_d − F),  F_c = P ((F_d + K_F e) + K_I ξ) [+ (I − P)(K_h (x_h − x) − D_h J_p q̇)],
//     F_c ← F_c (F_max / ‖F_c‖) when longer,  τ = J_pᵀ F_c − K_v q̇ [+ ĝ(q)];
//     ξ ← ξ + dt e while P F ≠ 0, not cut and u = τ
//   ctkit.controllers.impedance.JointImpedance
//     r = K_d e + D_d (q̇_d − q̇);  τ = RNEA(q, q̇, q̈_d) + r, or with M_d
//     τ_ext = J_sᵀ F̃,  τ = RNEA(q, q̇, q̈_d + M_d⁻¹ (r + τ_ext)) − τ_ext
// numpy forms the 3 × 3 and 3 × nv products by BLAS, these by loops or Eigen: to round-off.
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/model.hpp>

#include <cmath>

#include "contact.hpp"

namespace ctkit_kernel {

namespace {

using VecRef = Eigen::Ref<const Vec>;
using RowMap = Eigen::Map<const Vec>;

/// K x for a diagonal or full gain (ctkit.gains.Gain.__call__).
template <typename In, typename Out>
void gain(const Gain &g, const In &x, Out &out) {
  if (g.diagonal)
    out = g.diag.cwiseProduct(x);
  else
    out = g.matrix * x;
}

Eigen::Vector3d row3(const Vec &x) { return Eigen::Vector3d(x[0], x[1], x[2]); }

/// The linear rows J_p of the frame's world-aligned Jacobian at q (into f.jacobian).
void frame_jacobian(const Scenario &s, ForceLawState &f, const Vec &q) {
  f.jacobian.setZero();
  pinocchio::computeFrameJacobian(*s.control, f.data, q,
                                  static_cast<pinocchio::FrameIndex>(s.force_frame),
                                  pinocchio::LOCAL_WORLD_ALIGNED, f.jacobian);
}

void direct_force(const Scenario &s, ForceLawState &f, const Vec &q, const Vec &v,
                  const Eigen::Vector3d &reading, Vec &tau) {
  frame_jacobian(s, f, q);
  const Eigen::Vector3d target = row3(s.force_target);
  const Eigen::Matrix3d P = s.force_projector;
  f.applied = -reading;
  const Eigen::Vector3d difference = target - f.applied;
  f.error = P * difference;
  Eigen::Vector3d term, inner;
  gain(s.force_kp, f.error, term);
  inner = target + term;
  gain(s.force_ki, f.integral, term);
  inner = inner + term;
  f.command = P * inner;
  if (s.force_hold) {
    // x as frame_pose gives it: computeFrameJacobian above left oMf as updateFramePlacement
    const pinocchio::SE3 &pose = f.data.oMf[static_cast<size_t>(s.force_frame)];
    const Eigen::Vector3d offset = row3(s.force_hold_position) - pose.translation();
    Eigen::Vector3d speed, held, damped;
    speed = f.jacobian.topRows<3>() * v;
    gain(s.hold_stiffness, offset, held);
    gain(s.hold_damping, speed, damped);
    held = held - damped;
    const Eigen::Matrix3d free = s.force_free;
    term = free * held;
    f.command = f.command + term;
  }
  bool cut = false;
  if (s.has_force_limit) {
    const double size = std::sqrt(f.command.dot(f.command));
    if (size > s.force_limit) {
      f.command = f.command * (s.force_limit / size);
      cut = true;
    }
  }
  const Eigen::Vector3d along = P * f.applied;
  f.integrate = (along.array() != 0.0).any() && !cut;
  tau.noalias() = f.jacobian.topRows<3>().transpose() * f.command;
  gain(s.joint_damping, v, f.scratch);
  tau = tau - f.scratch;
  if (s.force_gravity)
    tau = tau + pinocchio::computeGeneralizedGravity(*s.control, f.data, VecRef(q));
}

void joint_impedance(const Scenario &s, ForceLawState &f, int k, const Vec &q, const Vec &v,
                     const Eigen::Vector3d &reading, Vec &error, Vec &tau) {
  const RowMap q_ref(s.q_ref + static_cast<std::ptrdiff_t>(k) * s.nq, s.nq);
  const RowMap v_ref(s.v_ref + static_cast<std::ptrdiff_t>(k) * s.nv, s.nv);
  const RowMap a_ref(s.a_ref + static_cast<std::ptrdiff_t>(k) * s.nv, s.nv);
  if (s.control_euclidean) {
    error = q_ref - q;
  } else {
    Vec target = q_ref;
    pinocchio::difference(*s.control, q, target, error);
  }
  gain(s.impedance_stiffness, error, f.restoring);
  f.scratch = v_ref - v;
  gain(s.impedance_damping, f.scratch, f.a_cmd);
  f.restoring = f.restoring + f.a_cmd;
  if (!s.impedance_inertia) {
    f.a_cmd = a_ref;
    tau = pinocchio::rnea(*s.control, f.data, VecRef(q), VecRef(v), VecRef(f.a_cmd));
    tau = tau + f.restoring;
    return;
  }
  frame_jacobian(s, f, q);
  f.external.noalias() = f.jacobian.topRows<3>().transpose() * reading;
  f.scratch = f.restoring + f.external;
  f.a_cmd.noalias() = s.impedance_inertia_inverse * f.scratch;
  f.a_cmd = a_ref + f.a_cmd;
  tau = pinocchio::rnea(*s.control, f.data, VecRef(q), VecRef(v), VecRef(f.a_cmd));
  tau = tau - f.external;
}

}  // namespace

ForceLawState::ForceLawState(const Scenario &s) : data(*s.control) {
  jacobian.setZero(6, s.nv);
  applied.setZero();
  error.setZero();
  command.setZero();
  integral.setZero();
  for (Vec *x : {&restoring, &external, &a_cmd, &scratch}) x->setZero(s.nv);
}

void force_law(const Scenario &s, ForceLawState &f, int k, const Vec &q, const Vec &v,
               const Eigen::Vector3d &reading, Vec &error, Vec &tau) {
  if (s.law == LAW_DIRECT_FORCE)
    direct_force(s, f, q, v, reading, tau);
  else
    joint_impedance(s, f, k, q, v, reading, error, tau);
}

void force_law_advance(const Scenario &s, ForceLawState &f, const Vec &u, const Vec &tau_cmd) {
  if (s.law != LAW_DIRECT_FORCE || !f.integrate) return;
  if (!(u.array() == tau_cmd.array()).all()) return;  // (np.array_equal: NaN is unequal)
  f.integral = f.integral + s.dt * f.error;
}

void force_law_log(const Scenario &s, const ForceLawState &f, int k) {
  const std::ptrdiff_t at = static_cast<std::ptrdiff_t>(k);
  if (s.law == LAW_JOINT_IMPEDANCE) {
    if (s.external_torque != nullptr)
      Eigen::Map<Vec>(s.external_torque + at * s.nv, s.nv) = f.external;
    return;
  }
  const Eigen::Vector3d *values[] = {&f.applied, &f.error, &f.integral, &f.command};
  double *logs[] = {s.applied_force, s.force_error, s.force_integral, s.force_command};
  for (int i = 0; i < 4; ++i)
    if (logs[i] != nullptr)
      for (int j = 0; j < 3; ++j) logs[i][3 * at + j] = (*values[i])[j];
}

std::string force_law_problem(const Scenario &s) {
  if (s.control == nullptr) return "a force law needs the controller's model";
  auto gain_fits = [](const Gain &g, int n) {
    return g.diagonal ? g.diag.size() == n : (g.matrix.rows() == n && g.matrix.cols() == n);
  };
  if (s.force_frame < 0 || s.force_frame >= static_cast<int>(s.control->nframes))
    return "force_frame is not a frame of the controller's model";
  if (s.law == LAW_JOINT_IMPEDANCE) {
    if (!gain_fits(s.impedance_stiffness, s.nv) || !gain_fits(s.impedance_damping, s.nv))
      return "the impedance's gains (set_impedance) are not (nv,) or (nv, nv)";
    if (s.impedance_inertia && (s.impedance_inertia_inverse.rows() != s.nv ||
                                s.impedance_inertia_inverse.cols() != s.nv))
      return "impedance_inertia_inverse is not nv x nv";
    if (s.external_torque == nullptr) return "the impedance needs its log (set_force_law_logs)";
    return "";
  }
  for (const Gain *g : {&s.force_kp, &s.force_ki, &s.hold_stiffness, &s.hold_damping})
    if (!gain_fits(*g, 3)) return "a force gain (set_direct_force) is not (3,) or (3, 3)";
  if (!gain_fits(s.joint_damping, s.nv)) return "the joint damping K_v is not (nv,) or (nv, nv)";
  if (s.force_target.size() != 3 || s.force_hold_position.size() != 3)
    return "force_target and force_hold_position need 3 entries";
  if (s.force_projector.rows() != 3 || s.force_projector.cols() != 3 ||
      s.force_free.rows() != 3 || s.force_free.cols() != 3)
    return "force_projector and force_free must be 3 x 3";
  if (s.applied_force == nullptr || s.force_error == nullptr || s.force_integral == nullptr ||
      s.force_command == nullptr)
    return "direct force control needs its logs (set_force_law_logs)";
  return "";
}

}  // namespace ctkit_kernel
