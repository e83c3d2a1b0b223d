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

namespace ctkit_kernel {

/// The force-sensing laws of branch kernel-contact (Scenario::law; numbered apart from the
/// other families'): DirectForceControl and JointImpedance.
enum ForceLaw : int { LAW_DIRECT_FORCE = 20, LAW_JOINT_IMPEDANCE = 21 };

/// Whether ``law`` is one of the force-sensing laws above.
inline bool is_force_law(int law) {
  return law == LAW_DIRECT_FORCE || law == LAW_JOINT_IMPEDANCE;
}

/// A force law's workspace and state: its own pinocchio Data on the controller's model, J, and
/// DirectForceControl's F, e, F_c, ξ and whether ξ integrates after this sample, or
/// JointImpedance's τ_ext.
struct ForceLawState {
  explicit ForceLawState(const Scenario &s);
  pinocchio::DataTpl<double, 0, pinocchio::JointCollectionDefaultTpl> data;
  pinocchio::DataTpl<double, 0, pinocchio::JointCollectionDefaultTpl>::Matrix6x jacobian;
  Eigen::Vector3d applied, error, command, integral;
  bool integrate = false;
  Vec restoring, external, a_cmd, scratch;
};

/// The law's torque τ at sample k from what the controller reads (q, q̇) and the force sensor's
/// ``reading`` [N] (DirectForceControl.compute, JointImpedance.compute, in their order), into
/// ``tau``; JointImpedance's e = q_d ⊖ q into ``error``. A joint torque loop may call it for its
/// desired torque.
void force_law(const Scenario &s, ForceLawState &f, int k, const Vec &q, const Vec &v,
               const Eigen::Vector3d &reading, Vec &error, Vec &tau);

/// After the sample: DirectForceControl's ξ ← ξ + dt e when it integrates and the issued input
/// ``u`` is the law's own command ``tau_cmd`` (DirectForceControl.advance).
void force_law_advance(const Scenario &s, ForceLawState &f, const Vec &u, const Vec &tau_cmd);

/// The law's signals at sample k into their logs (F, e, ξ, F_c; or τ_ext).
void force_law_log(const Scenario &s, const ForceLawState &f, int k);

/// DirectForceControl's ξ where ``scenario``'s loop stands (after its last advance), or zero.
Vec force_integral_state(const Scenario &scenario);

/// What makes a force law's fields unusable (empty: nothing).
std::string force_law_problem(const Scenario &s);

}  // namespace ctkit_kernel
