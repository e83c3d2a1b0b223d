// Slotine–Li's zero-order hold correction (branch kernel-hold): an internal header shared by
// loop.cpp (the hooks in adaptive_law and adapt), bindings.cpp (the state it leaves) and hold.cpp
// (the code). ctkit.controllers.adaptive.SlotineLiAdaptive(hold_correction=True):
//
//   r_hold,k+1 = r_hold,k + dt M̂⁻¹ [½ (τ_{k+1} − τ_k) − (K_v r_hold,k + k M̂ r_hold,k)]
//   (0 where M̂ = M(q; π̂) is not positive definite), and φ̂ adapts on r − r_hold,
//
// with M̂ = M(q; π̂) (ctkit.identification.mass_matrix_of's value, from the body Jacobians) and
// τ_k the command the law was handed by its last advance (the issued one: saturated, before a
// delay).
#pragma once

#include <Eigen/Cholesky>
#include <pinocchio/multibody/data.hpp>

#include "kernel.hpp"

namespace ctkit_kernel {

using HoldData = pinocchio::DataTpl<double, 0, pinocchio::JointCollectionDefaultTpl>;

/// What the correction carries between samples, and its workspace.
struct HoldState {
  explicit HoldState(const Scenario &s);
  Vec r_hold;             // r_hold at the last sample (nv) [rad/s]
  Vec held;               // τ the last advance was handed (nv) [N m]
  bool has_held = false;  // (false before the first advance: nothing is held yet)
  Vec r_adapt;            // r − r_hold, what φ̂ adapts on (nv) [rad/s]
  Vec pi_hat, change, stiffness, forcing, step, term;
  Mat columns, inertia;  // M(q; π̂) as summed, then ½ (M + Mᵀ)
  Mat jacobian, weighted;  // a body's J_i (6, nv), LOCAL, and I_i J_i
  Eigen::Matrix<double, 6, 6> body;  // I_i(π̂_i)
  Eigen::LLT<Mat> llt;
};

/// After Slotine–Li's law at a sample (SlotineLiAdaptive.compute and _hold_response): r_hold and
/// r − r_hold from the law's τ and r, the estimate φ̂ where it stands and the configuration the
/// law read ``q``, on the controller's ``model`` and its workspace ``data``.
void hold_correct(const Scenario &s, HoldState &h, const Model &model, HoldData &data,
                  const Vec &q, const Vec &phi_hat, const Vec &tau, const Vec &r);

/// At the law's advance: ``u`` (the issued command it is handed) is held.
void hold_enter(HoldState &h, const Vec &u);

/// The correction's state where ``s``'s loop stands, or null (no correction, or not started).
const HoldState *hold_state(const Scenario &s);

}  // namespace ctkit_kernel
