// The task-space family at one sample (branch kernel-task), each operation in the order the
// Python path performs it, so that both round alike but for the SVD and the matrix products
// (LAPACK and BLAS there, Eigen here: the tests hold the two to 1e-12 relative):
//   ctkit.taskspace.task.FrameTask.measure   oMf, J, J̇ (LOCAL_WORLD_ALIGNED) rows, J̇ q̇, J q̇
//   ctkit.taskspace.task.FrameTask.errors    e = (p_d − p)[rows] or (p_d − p, log(R_d Rᵀ)),
//                                            ė = ẏ_d[rows] − J q̇, ÿ_d[rows]
//   ctkit.trajectory.so3.log3                the SO(3) logarithm (and its branch near π)
//   ctkit.taskspace.pinv                     J# = V diag(σ/(σ² + λ²)) Uᵀ, J̄ = M⁻¹Jᵀ Λ,
//                                            Λ = (J M⁻¹ Jᵀ + max(λ², 1e-12) I)⁻¹
//   ctkit.controllers.task_feedback          q̈₀ = Kp₀ (q_p ⊖ q) − Kd₀ q̇, (I − Jᵀ J̄ᵀ) τ₀
//   ctkit.controllers.cartesian              τ = RNEA(q, q̇, J⁺ a + q̈₀ − J⁺ J q̈₀), or
//                                            Jᵀ Λ a + N + (I − Jᵀ J̄ᵀ) M q̈₀
//   ctkit.controllers.impedance              CartesianImpedance.compute_task
//   ctkit.controllers.hybrid                 HybridForceMotion.compute_task and advance
// The Pinocchio calls are the ones the Python bindings make: forwardKinematics and
// updateFramePlacement (frame_pose), computeFrameJacobian into a zeroed (6, nv) matrix
// (frame_jacobian), computeJointJacobiansTimeVariation, updateFramePlacements and
// getFrameJacobianTimeVariation into a zeroed matrix (frame_jacobian_dot), crba with both
// triangles, nonLinearEffects, rnea and difference.
#include "task.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <tuple>

namespace ctkit_kernel {

namespace {

using VecRef = Eigen::Ref<const Vec>;
constexpr double kSmall = 1e-8;  // ctkit.trajectory.so3._SMALL
constexpr double kPi = 3.141592653589793;

/// K x for a task gain, as ctkit.gains.Gain applies it (its diagonal, else the matrix).
void gain_apply(const Mat &gain, bool diagonal, const Vec &x, Vec &out) {
  if (diagonal)
    out = gain.diagonal().cwiseProduct(x);
  else
    out.noalias() = gain * x;
}

/// sqrt(x0² + x1² + x2²) summed left to right, as numpy's norm over the last axis.
double norm3(double x0, double x1, double x2) { return std::sqrt(x0 * x0 + x1 * x1 + x2 * x2); }

/// ω = log(D) of a rotation D (ctkit.trajectory.so3.log3, its expressions in its order).
void log3(const Eigen::Matrix3d &r, double out[3]) {
  const double vee[3] = {0.5 * (r(2, 1) - r(1, 2)), 0.5 * (r(0, 2) - r(2, 0)),
                         0.5 * (r(1, 0) - r(0, 1))};
  const double sin_theta = norm3(vee[0], vee[1], vee[2]);
  const double theta = std::atan2(sin_theta, 0.5 * (((r(0, 0) + r(1, 1)) + r(2, 2)) - 1.0));
  if (theta > kPi - 1e-4) {  // (_log_near_pi) R + I ≈ 2 n nᵀ: the axis from the symmetric part
    Eigen::Matrix3d sym;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) sym(i, j) = 0.5 * (r(i, j) + r(j, i)) + (i == j ? 1.0 : 0.0);
    int column = 0;  // numpy's argmax: the first of the largest
    for (int i = 1; i < 3; ++i)
      if (sym(i, i) > sym(column, column)) column = i;
    double axis[3] = {sym(0, column), sym(1, column), sym(2, column)};
    const double length = norm3(axis[0], axis[1], axis[2]);
    for (double &a : axis) a = a / length;
    const double dot = (axis[0] * vee[0] + axis[1] * vee[1]) + axis[2] * vee[2];
    const double signed_theta = (dot < 0.0 ? -1.0 : 1.0) * theta;
    for (int i = 0; i < 3; ++i) out[i] = signed_theta * axis[i];
    return;
  }
  const double regular = theta < kSmall ? 1.0 + theta * theta / 6.0 : theta / sin_theta;
  for (int i = 0; i < 3; ++i) out[i] = regular * vee[i];
}

/// λ² of the damping schedule at σ_min (ctkit.taskspace.pinv.Damping.factor).
double damping_factor(const Scenario &s, double sigma_min) {
  if (sigma_min >= s.task_threshold) return 0.0;
  const double ratio = sigma_min / s.task_threshold;
  return s.task_max_damping * s.task_max_damping * (1.0 - ratio * ratio);
}

/// The SVD conditioning of J (pinv._conditioning): σ_min, λ², w into ``ts``; J# into
/// ts.inverse when ``invert``.
double conditioning(const Scenario &s, TaskState &ts, bool invert) {
  const Eigen::Index m = ts.jacobian.rows(), nv = ts.jacobian.cols();
  double lam2;
  if (invert) {
    Eigen::JacobiSVD<Mat> svd(ts.jacobian, Eigen::ComputeThinU | Eigen::ComputeThinV);
    ts.sigma = svd.singularValues();
    ts.sigma_min = m <= nv ? ts.sigma[ts.sigma.size() - 1] : 0.0;
    lam2 = damping_factor(s, ts.sigma_min);
    if (lam2 == 0.0 && ts.sigma_min <= 0.0) lam2 = 1e-12;
    ts.work = ts.sigma.array() / (ts.sigma.array() * ts.sigma.array() + lam2);
    ts.scratch = svd.matrixV() * ts.work.asDiagonal();
    ts.inverse.noalias() = ts.scratch * svd.matrixU().transpose();
  } else {
    Eigen::JacobiSVD<Mat> svd(ts.jacobian);
    ts.sigma = svd.singularValues();
    ts.sigma_min = m <= nv ? ts.sigma[ts.sigma.size() - 1] : 0.0;
    lam2 = damping_factor(s, ts.sigma_min);
    if (lam2 == 0.0 && ts.sigma_min <= 0.0) lam2 = 1e-12;
  }
  double product = 1.0;  // numpy's prod, left to right
  for (Eigen::Index i = 0; i < ts.sigma.size(); ++i) product = product * ts.sigma[i];
  ts.manipulability = m <= nv ? product : 0.0;
  ts.damping = std::sqrt(lam2);
  return lam2;
}

/// J̄ = M⁻¹ Jᵀ Λ into ts.inverse and Λ = (J M⁻¹ Jᵀ + max(λ², 1e-12) I)⁻¹ into ts.inertia
/// (pinv.dynamically_consistent_inverse; M in ts.mass).
void dynamic_inverse(const Scenario &s, TaskState &ts) {
  const double lam2 = conditioning(s, ts, false);
  const Eigen::Index m = ts.jacobian.rows();
  ts.m_inv_jt = ts.mass.partialPivLu().solve(ts.jacobian.transpose());
  ts.scratch.noalias() = ts.jacobian * ts.m_inv_jt;
  ts.scratch = ts.scratch + std::max(lam2, 1e-12) * Mat::Identity(m, m);
  ts.inertia = ts.scratch.partialPivLu().inverse();
  ts.inverse.noalias() = ts.m_inv_jt * ts.inertia;
}

/// The frame's placement, J, J̇, J̇ q̇ and J q̇ (FrameTask.measure), then e, ė and ÿ_d
/// (FrameTask.errors) at sample k.
void measure(const Scenario &s, TaskState &ts, const Model &model, TaskData &data, const Vec &q,
             const Vec &v, int k) {
  const auto frame = static_cast<pinocchio::FrameIndex>(s.task_frame);
  pinocchio::forwardKinematics(model, data, VecRef(q));
  const auto &pose = pinocchio::updateFramePlacement(model, data, frame);
  ts.position = pose.translation();
  ts.rotation = pose.rotation();
  const Eigen::Vector3d &position = ts.position;
  const Eigen::Matrix3d &rotation = ts.rotation;
  ts.full.setZero();
  pinocchio::computeFrameJacobian(model, data, VecRef(q), frame,
                                  pinocchio::LOCAL_WORLD_ALIGNED, ts.full);
  pinocchio::computeJointJacobiansTimeVariation(model, data, VecRef(q), VecRef(v));
  pinocchio::updateFramePlacements(model, data);
  ts.full_dot.setZero();
  pinocchio::getFrameJacobianTimeVariation(model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED,
                                           ts.full_dot);
  const int m = s.task_dim;
  for (int i = 0; i < m; ++i) {
    ts.jacobian.row(i) = ts.full.row(ts.rows[i]);
    ts.jacobian_dot.row(i) = ts.full_dot.row(ts.rows[i]);
  }
  ts.jdv.noalias() = ts.jacobian_dot * v;
  ts.velocity.noalias() = ts.jacobian * v;
  // the errors against the reference's sample k
  double e_position[3];
  for (int i = 0; i < 3; ++i) e_position[i] = s.task_position(k, i) - position[i];
  if (s.task_pose) {
    Eigen::Matrix3d d;  // R_d Rᵀ, each entry summed left to right
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        d(i, j) = (s.task_rotation(k, 3 * i) * rotation(j, 0) +
                   s.task_rotation(k, 3 * i + 1) * rotation(j, 1)) +
                  s.task_rotation(k, 3 * i + 2) * rotation(j, 2);
    double omega[3];
    log3(d, omega);
    for (int i = 0; i < 3; ++i) {
      ts.error[i] = e_position[i];
      ts.error[3 + i] = omega[i];
    }
  } else {
    for (int i = 0; i < m; ++i) ts.error[i] = e_position[ts.rows[i]];
  }
  for (int i = 0; i < m; ++i) {
    ts.velocity_error[i] = s.task_velocity(k, ts.rows[i]) - ts.velocity[i];
    ts.acceleration_ref[i] = s.task_acceleration(k, ts.rows[i]);
  }
}

/// q̈₀ = Kp₀ (q_p ⊖ q) − Kd₀ q̇, zero without a posture task (null_acceleration).
void null_acceleration(const Scenario &s, TaskState &ts, const Model &model, const Vec &q,
                       const Vec &v) {
  if (!s.task_posture) {
    ts.a_null.setZero();
    return;
  }
  pinocchio::difference(model, VecRef(q), VecRef(s.posture_target), ts.difference);
  ts.a_null = s.posture_kp * ts.difference - s.posture_kd * v;
}

/// a_task = ÿ_d + Kd ė + Kp e (TaskFeedback.measure, before − J̇ q̇), into ts.a_task.
void task_pd(const Scenario &s, TaskState &ts) {
  gain_apply(s.task_kd, s.task_kd_diagonal, ts.velocity_error, ts.work);
  gain_apply(s.task_kp, s.task_kp_diagonal, ts.error, ts.work2);
  ts.a_task = ts.acceleration_ref + ts.work + ts.work2;
}

/// q̈_cmd = J⁺ x + q̈₀ − J⁺ (J q̈₀) into ts.a_cmd, for x in ts.a_task.
void joint_acceleration(TaskState &ts, const Vec &x) {
  ts.a_cmd.noalias() = ts.inverse * x;
  ts.work.noalias() = ts.jacobian * ts.a_null;
  ts.work2.noalias() = ts.inverse * ts.work;
  ts.a_cmd = ts.a_cmd + ts.a_null - ts.work2;
}

/// The task's signals into row k of its log: e, w, σ_min, λ, then the law's own.
void log_signals(Scenario &s, const TaskState &ts, int k) {
  if (s.task_log == nullptr) return;
  const int m = s.task_dim;
  double *row = s.task_log + static_cast<std::ptrdiff_t>(k) * s.task_log_width;
  for (int i = 0; i < m; ++i) row[i] = ts.error[i];
  row[m] = ts.manipulability;
  row[m + 1] = ts.sigma_min;
  row[m + 2] = ts.damping;
  if (s.task_law == TASK_IMPEDANCE) {
    for (int i = 0; i < m; ++i) row[m + 3 + i] = ts.force_task[i];
  } else if (s.task_law == TASK_HYBRID) {
    row[m + 3] = ts.f;
    row[m + 4] = ts.f_error;
    row[m + 5] = ts.f_cmd;
  }
  if (s.task_log_frame) {  // the frame's placement, for the result's x (ctkit.sim.task_run)
    double *frame = row + s.task_log_width - 12;
    for (int i = 0; i < 3; ++i) frame[i] = ts.position[i];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) frame[3 + 3 * i + j] = ts.rotation(i, j);
  }
}

void cartesian(const Scenario &s, TaskState &ts, const Model &model, TaskData &data,
               const Vec &q, const Vec &v, Vec &tau) {
  task_pd(s, ts);
  ts.a_task = ts.a_task - ts.jdv;
  null_acceleration(s, ts, model, q, v);
  if (!s.task_dynamic && !s.task_operational) {
    conditioning(s, ts, true);
  } else {
    ts.mass = pinocchio::crba(model, data, VecRef(q), pinocchio::Convention::LOCAL);
    ts.mass.triangularView<Eigen::StrictlyLower>() =
        ts.mass.transpose().triangularView<Eigen::StrictlyLower>();
    dynamic_inverse(s, ts);
    if (s.task_operational) {  // Jᵀ (Λ a) + N + (M q̈₀ − Jᵀ (J̄ᵀ (M q̈₀)))
      ts.work.noalias() = ts.inertia * ts.a_task;
      tau.noalias() = ts.jacobian.transpose() * ts.work;
      ts.nonlinear = pinocchio::nonLinearEffects(model, data, VecRef(q), VecRef(v));
      ts.torque.noalias() = ts.mass * ts.a_null;
      ts.work.noalias() = ts.inverse.transpose() * ts.torque;
      ts.work2.noalias() = ts.jacobian.transpose() * ts.work;
      tau = tau + ts.nonlinear + (ts.torque - ts.work2);
      ts.a_cmd.setZero();
      return;
    }
  }
  joint_acceleration(ts, ts.a_task);
  tau = pinocchio::rnea(model, data, VecRef(q), VecRef(v), VecRef(ts.a_cmd));
}

void impedance(const Scenario &s, TaskState &ts, const Model &model, TaskData &data,
               const Vec &q, const Vec &v, const Eigen::Vector3d &force, Vec &tau) {
  const int m = s.task_dim;
  // restoring = K_d e + D_d ė (into ts.a_task)
  gain_apply(s.task_kp, s.task_kp_diagonal, ts.error, ts.work);
  gain_apply(s.task_kd, s.task_kd_diagonal, ts.velocity_error, ts.work2);
  ts.a_task = ts.work + ts.work2;
  ts.mass = pinocchio::crba(model, data, VecRef(q), pinocchio::Convention::LOCAL);
  ts.mass.triangularView<Eigen::StrictlyLower>() =
      ts.mass.transpose().triangularView<Eigen::StrictlyLower>();
  dynamic_inverse(s, ts);
  null_acceleration(s, ts, model, q, v);
  for (int i = 0; i < m; ++i) ts.force_task[i] = ts.rows[i] < 3 ? force[ts.rows[i]] : 0.0;
  ts.nonlinear = pinocchio::nonLinearEffects(model, data, VecRef(q), VecRef(v));
  if (!s.task_has_inertia) {
    // Jᵀ (Λ (ÿ_d − J̇ q̇) + restoring) + N + (M q̈₀ − Jᵀ (J̄ᵀ (M q̈₀)))
    ts.work = ts.acceleration_ref - ts.jdv;
    ts.work2.noalias() = ts.inertia * ts.work;
    ts.work = ts.work2 + ts.a_task;
    tau.noalias() = ts.jacobian.transpose() * ts.work;
    ts.torque.noalias() = ts.mass * ts.a_null;
    ts.work.noalias() = ts.inverse.transpose() * ts.torque;
    ts.work2.noalias() = ts.jacobian.transpose() * ts.work;
    tau = tau + ts.nonlinear + (ts.torque - ts.work2);
    ts.a_cmd.setZero();
    return;
  }
  // ÿ_cmd = ÿ_d + M_d⁻¹ (restoring + F); q̈ = J̄ (ÿ_cmd − J̇ q̇) + q̈₀ − J̄ J q̈₀;
  // τ = M q̈ + N − Jᵀ F
  ts.work = ts.a_task + ts.force_task;
  ts.work2.noalias() = s.task_inertia_inv * ts.work;
  ts.a_task = ts.acceleration_ref + ts.work2;
  ts.a_task = ts.a_task - ts.jdv;
  joint_acceleration(ts, ts.a_task);
  tau.noalias() = ts.mass * ts.a_cmd;
  ts.torque.noalias() = ts.jacobian.transpose() * ts.force_task;
  tau = tau + ts.nonlinear - ts.torque;
}

void hybrid(const Scenario &s, TaskState &ts, const Model &model, TaskData &data, const Vec &q,
            const Vec &v, const Eigen::Vector3d &force, Vec &tau) {
  const int m = s.task_dim;
  task_pd(s, ts);
  ts.a_task = ts.a_task - ts.jdv;      // a_pd (TaskFeedback.measure)
  ts.work = ts.a_task + ts.jdv;        // S (a_pd + J̇ q̇)
  ts.work2.noalias() = s.task_selection * ts.work;
  double normal_velocity = 0.0;        // n_tᵀ ẏ, left to right
  for (int i = 0; i < m; ++i) normal_velocity = normal_velocity + s.task_normal_task[i] * ts.velocity[i];
  const double push_back = s.task_normal_damping * normal_velocity;
  for (int i = 0; i < m; ++i) ts.a_task[i] = ts.work2[i] - push_back * s.task_normal_task[i];
  ts.f = (s.task_normal[0] * force[0] + s.task_normal[1] * force[1]) + s.task_normal[2] * force[2];
  ts.f_error = s.task_force - ts.f;
  ts.f_cmd = (s.task_force + s.task_force_kp * ts.f_error) + s.task_force_ki * ts.integral;
  conditioning(s, ts, true);
  null_acceleration(s, ts, model, q, v);
  ts.work = ts.a_task - ts.jdv;
  joint_acceleration(ts, ts.work);
  for (int i = 0; i < m; ++i) ts.force_task[i] = s.task_normal_task[i] * ts.f_cmd;
  ts.torque.noalias() = ts.jacobian.transpose() * ts.force_task;
  tau = pinocchio::rnea(model, data, VecRef(q), VecRef(v), VecRef(ts.a_cmd));
  tau = tau - ts.torque;
}

}  // namespace

TaskState::TaskState(const Scenario &s) {
  const int m = s.task_dim, nv = s.nv;
  rows.resize(m);
  for (int i = 0; i < m; ++i) rows[i] = static_cast<int>(s.task_rows[i]);
  full.setZero(6, nv);
  full_dot.setZero(6, nv);
  for (Mat *x : {&jacobian, &jacobian_dot}) x->setZero(m, nv);
  inverse.setZero(nv, m);
  for (Vec *x : {&jdv, &velocity, &error, &velocity_error, &acceleration_ref, &a_task,
                 &force_task})
    x->setZero(m);
  for (Vec *x : {&a_null, &a_cmd, &torque, &nonlinear, &difference}) x->setZero(nv);
}

void task_law(Scenario &s, TaskState &ts, const Model &model, TaskData &data, const Vec &q,
              const Vec &v, const Eigen::Vector3d &force, int k, Vec &tau, Vec &a_cmd) {
  measure(s, ts, model, data, q, v, k);
  if (s.task_law == TASK_IMPEDANCE)
    impedance(s, ts, model, data, q, v, force, tau);
  else if (s.task_law == TASK_HYBRID)
    hybrid(s, ts, model, data, q, v, force, tau);
  else
    cartesian(s, ts, model, data, q, v, tau);
  a_cmd = ts.a_cmd;
  log_signals(s, ts, k);
}

void task_advance(const Scenario &s, TaskState &ts) {
  if (s.task_law == TASK_HYBRID && ts.f > 0.0) ts.integral = ts.integral + s.dt * ts.f_error;
}

std::string task_problem(const Scenario &s) {
  if (s.task_law == TASK_NONE) return "";
  if (s.task_law < TASK_NONE || s.task_law > TASK_HYBRID) return "unknown task law kind";
  if (s.control == nullptr) return "the task law needs the controller's model";
  const int m = s.task_dim, nv = s.nv;
  auto shape = [&](const char *name, const Mat &x, Eigen::Index rows, Eigen::Index cols) {
    if (x.rows() == rows && x.cols() == cols) return std::string();
    return std::string(name) + " is (" + std::to_string(x.rows()) + ", " +
           std::to_string(x.cols()) + "), expected (" + std::to_string(rows) + ", " +
           std::to_string(cols) + ")";
  };
  if (m < 1 || m > 6) return "task_dim must be 1 to 6";
  if (s.task_pose && m != 6) return "a pose task has task_dim 6";
  if (s.task_rows.size() != m) return "task_rows has not task_dim entries";
  for (int i = 0; i < m; ++i) {
    const double row = s.task_rows[i];
    if (!(row >= 0.0 && row <= 5.0) || row != std::floor(row) || (!s.task_pose && row > 2.0))
      return "task_rows must be rows 0-2 of the twist (0-5 for a pose task)";
  }
  const auto frames = static_cast<int>(s.control->frames.size());
  if (s.task_frame < 0 || s.task_frame >= frames) return "task_frame is not a frame of the model";
  std::string problem;
  for (const auto &[name, x, rows, cols] :
       {std::make_tuple("task_kp", &s.task_kp, m, m), std::make_tuple("task_kd", &s.task_kd, m, m),
        std::make_tuple("task_position", &s.task_position, s.steps, 3),
        std::make_tuple("task_rotation", &s.task_rotation, s.steps, 9),
        std::make_tuple("task_velocity", &s.task_velocity, s.steps, 6),
        std::make_tuple("task_acceleration", &s.task_acceleration, s.steps, 6)}) {
    problem = shape(name, *x, rows, cols);
    if (!problem.empty()) return problem;
  }
  if (!(s.task_threshold > 0.0)) return "task_threshold must be > 0";
  if (s.task_posture && s.posture_target.size() != s.nq)
    return "posture_target has not nq entries";
  if (s.task_law == TASK_IMPEDANCE && s.task_has_inertia) {
    problem = shape("task_inertia_inv", s.task_inertia_inv, m, m);
    if (!problem.empty()) return problem;
  }
  if (s.task_law == TASK_HYBRID) {
    if (s.task_normal.size() != 3) return "task_normal has not 3 entries";
    if (s.task_normal_task.size() != m) return "task_normal_task has not task_dim entries";
    problem = shape("task_selection", s.task_selection, m, m);
    if (!problem.empty()) return problem;
  }
  const int width = m + 3 +
                    (s.task_law == TASK_IMPEDANCE ? m : (s.task_law == TASK_HYBRID ? 3 : 0)) +
                    (s.task_log_frame ? 12 : 0);
  if (s.task_log != nullptr && s.task_log_width != width)
    return "the task log has " + std::to_string(s.task_log_width) + " columns, expected " +
           std::to_string(width);
  (void)nv;
  return "";
}

}  // namespace ctkit_kernel
