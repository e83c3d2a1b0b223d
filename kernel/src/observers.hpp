// The CT-like law's disturbance observers and the tabulated disturbance τ_D(t) (branch
// kernel-observers): an internal header shared by loop.cpp (the hooks), bindings.cpp (the
// bounds checks) and observers.cpp (the code).
//
//   ctkit.controllers.observers.DisturbanceEstimator   ŵ = l (q̇_calc − q̇~),  q̇_calc ← q̇_calc + dt q̈_calc
//   ctkit.controllers.observers.MomentumObserver       r = K_O (M̂(q~) q̇~ − p(0) − ∫),
//                                                      ∫ ← ∫ + dt (u + Ĉᵀ(q~, q̇~) q̇~ − ĝ(q~) + r)
//   ctkit.sim.disturbance.TabulatedDisturbance         τ_D(t): np.interp per joint
#pragma once

#include <pinocchio/multibody/data.hpp>

#include <string>

#include "kernel.hpp"

namespace ctkit_kernel {

/// The CT-like law's observer (the Scenario field ``observer``).
enum ObserverKind : int { OBSERVER_NONE = 0, OBSERVER_ESTIMATOR = 1, OBSERVER_MOMENTUM = 2 };

/// An observer's state between samples, and the workspace of its own model.
struct ObserverState {
  explicit ObserverState(const Scenario &s);
  pinocchio::DataTpl<double, 0, pinocchio::JointCollectionDefaultTpl> data;
  Vec v_calc, a_cmd;                   // the estimator: q̇_calc and q̈_calc of the sample
  Vec p0, integral, residual, q, v;    // the momentum observer: p(0), ∫, r, and (q~, q̇~)
  Vec estimate, momentum, rate, term;  // τ̂ and scratch
  Mat scaled;                          // α M̂(q) or α Ĉ(q, q̇)
};

/// τ̂ at sample k from what the controller read (q, v) and its q̈_calc ``a``, logged; added to
/// ``tau`` when the law compensates (CTLike.compute: tau = tau + estimate).
void observe(const Scenario &s, ObserverState &o, int k, const Vec &q, const Vec &v, const Vec &a,
             Vec &tau);

/// The observer's state over the control period under the saturated command ``u`` (the torque
/// CTLike.advance is handed: the command issued, before a delay line).
void observer_advance(const Scenario &s, ObserverState &o, const Vec &u);

/// τ_D(t) of the table into ``out`` (np.interp per joint, constant beyond the ends).
void table_disturbance(const Scenario &s, double t, Vec &out);

/// The observer's state where ``s``'s loop stands, or null (no observer, or not started): for
/// ctkit.sim.compiled to leave the Python observer where the Python loop leaves it (loop.cpp).
const ObserverState *observer_state(const Scenario &s);

/// What makes the observer's or the table's fields unsafe to run (empty: nothing).
std::string observer_problem(const Scenario &s);

}  // namespace ctkit_kernel
