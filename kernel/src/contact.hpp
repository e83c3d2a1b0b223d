// The contact plane of ctkit.taskspace.contact as a plant term of the kernel (branch
// kernel-contact): its force on the robot, J_pᵀ F at every plant stage, and at every sample the
// logs and the force sensor's reading. Internal to the extension (loop.cpp and bindings.cpp).
#pragma once

#include <pinocchio/multibody/data.hpp>

#include <string>

#include "kernel.hpp"

namespace ctkit_kernel {

/// The contact's workspace: its own pinocchio Data (the frame's pose and Jacobian) and the last
/// evaluation, F [N], δ [m] and J_pᵀ F [N m].
struct ContactState {
  explicit ContactState(const Scenario &s);
  pinocchio::DataTpl<double, 0, pinocchio::JointCollectionDefaultTpl> data;
  pinocchio::DataTpl<double, 0, pinocchio::JointCollectionDefaultTpl>::Matrix6x jacobian;
  Eigen::Matrix<double, 3, Eigen::Dynamic> linear;  // J_p = J_o − [R r]ₓ J_ω
  Eigen::Vector3d lever, point, velocity, force;
  double penetration = 0.0;
  Vec torque;  // J_pᵀ F
};

/// J_pᵀ F at (q, q̇) (AttachedContact.joint_torque), with F and δ kept in ``c``.
const Vec &contact_torque(const Scenario &s, ContactState &c, const Vec &q, const Vec &v);

/// Sample k at the true state (q, q̇): the contact's logs (F, δ, J_pᵀ F) and the force sensor's
/// reading F + b_F + w_F,k (ctkit.sensing.readings.Channel; F itself without a channel).
void contact_sample(const Scenario &s, ContactState &c, const Vec &q, const Vec &v, int k,
                    Eigen::Vector3d &reading);

/// What makes the contact's fields unusable (empty: nothing): sizes, the frame, the logs (the
/// plant's model set).
std::string contact_problem(const Scenario &s);

}  // namespace ctkit_kernel
