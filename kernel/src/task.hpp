// The task-space family in the kernel (branch kernel-task): Cartesian computed torque, Cartesian
// impedance and hybrid force/motion control, each at one sample (task.cpp), over the state it
// carries between samples (TaskState). loop.cpp holds one TaskState per scenario with a task law
// (Scenario::task_law != TASK_NONE) and calls task_law at each sample and task_advance after it.
#pragma once

#include <Eigen/Core>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include <string>

#include "kernel.hpp"

namespace ctkit_kernel {

/// The task-space laws (Scenario::task_law): none (the joint laws), Cartesian computed torque
/// (ctkit.controllers.cartesian), Cartesian impedance and hybrid force/motion
/// (ctkit.controllers.impedance, ctkit.controllers.hybrid), each its ctkit law TaskLaw.
enum TaskLaw : int { TASK_NONE = 0, TASK_CARTESIAN = 1, TASK_IMPEDANCE = 2, TASK_HYBRID = 3 };

using TaskData = pinocchio::DataTpl<double, 0, pinocchio::JointCollectionDefaultTpl>;

/// What a task law carries between samples, and its workspace.
struct TaskState {
  explicit TaskState(const Scenario &s);
  Eigen::VectorXi rows;  // the task's rows of the twist [v; ω] (m)
  Mat full, full_dot;    // J and J̇ of the frame (6, nv), LOCAL_WORLD_ALIGNED
  Mat jacobian, jacobian_dot, inverse, mass, m_inv_jt, inertia, scratch;  // J, J̇ (m, nv), J⁺ ...
  Vec jdv, velocity, error, velocity_error, acceleration_ref, a_task, a_null, a_cmd, work, work2,
      torque, nonlinear, force_task, sigma;
  Vec difference;                  // q_p ⊖ q (nv)
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // the frame's p and R at the sample
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double damping = 0.0, sigma_min = 0.0, manipulability = 0.0;  // λ, σ_min, w of the inverse
  double integral = 0.0, f = 0.0, f_error = 0.0, f_cmd = 0.0;   // hybrid's force loop
};

/// τ of the scenario's task law at sample k (into ``tau``), q̈_cmd or the task acceleration into
/// ``a_cmd`` (the a_cmd log, which the result does not report for these laws), and the task's
/// signals into row k of its log; (q, v) what the controller reads, ``force`` the force sensor's
/// reading in world axes (zero without a contact), the model and its workspace the controller's.
void task_law(Scenario &s, TaskState &ts, const Model &model, TaskData &data, const Vec &q,
              const Vec &v, const Eigen::Vector3d &force, int k, Vec &tau, Vec &a_cmd);

/// After the sample: hybrid's ∫ (f_d − f) dt ← + dt (f_d − f) while in contact (f > 0).
void task_advance(const Scenario &s, TaskState &ts);

/// What makes the scenario's task law read or write out of bounds (empty: nothing).
std::string task_problem(const Scenario &s);

/// Hybrid's force integral where the scenario's loop stands (0 before it ran, or another law).
double task_integral(const Scenario &s);

/// The minimal C++ Cartesian computed-torque loop (exact model, scalar Kp and Kd, a position
/// (m = 3) or pose (m = 6) task of frame ``frame``, damped least squares, the null-space posture
/// Kp0 (q_p − q) − Kd0 q̇ when nv > m): the references (steps, 3), (steps, 9) row-major R_d,
/// (steps, 6) twice; the plant and logs as reference_loop's.
void cartesian_reference_loop(const Model &model, bool rk4, int steps, double dt, int frame,
                              bool pose, const double *position, const double *rotation,
                              const double *velocity, const double *acceleration, const Vec &q0,
                              double kp, double kd, double posture_kp, double posture_kd,
                              const Vec &posture, double threshold, double max_damping,
                              double *q_log, double *v_log, double *tau_log);

}  // namespace ctkit_kernel
