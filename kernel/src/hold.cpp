// Slotine–Li's zero-order hold correction (branch kernel-hold; see hold.hpp), in the order of
// ctkit.controllers.adaptive.SlotineLiAdaptive._hold_response and
// ctkit.identification.regressor.mass_matrix_of:
//   π̂ = π_known + P φ̂;  g = Y_τ(q, 0, 0) π̂;  M̂ e_j = Y_τ(q, 0, e_j) π̂ − g;  M̂ ← ½ (M̂ + M̂ᵀ)
//   L Lᵀ = M̂ (Cholesky; r_hold = 0 where it fails);
//   f = dt (½ (τ − τ_held) − (K_v r_hold + k (M̂ r_hold)));  r_hold ← r_hold + L⁻ᵀ L⁻¹ f.
// numpy factors M̂ with LAPACK and solves the two triangles as general systems (LU), Eigen with
// its LLT and triangular solves, and the products are BLAS's against Eigen's: the two agree to
// round-off, not bit for bit.
#include "hold.hpp"

#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/algorithm/regressor.hpp>

namespace ctkit_kernel {

namespace {

using VecRef = Eigen::Ref<const Vec>;

/// K x for a diagonal or full gain (ctkit.gains.Gain.__call__).
void apply_gain(const Gain &gain, const Vec &x, Vec &out) {
  if (gain.diagonal)
    out = gain.diag.cwiseProduct(x);
  else
    out.noalias() = gain.matrix * x;
}

}  // namespace

HoldState::HoldState(const Scenario &s) {
  for (Vec *x : {&r_hold, &held, &r_adapt, &gravity, &unit, &zero, &change, &stiffness, &forcing,
                 &step, &term})
    x->setZero(s.nv);
  columns.setZero(s.nv, s.nv);
  inertia.setZero(s.nv, s.nv);
}

void hold_correct(const Scenario &s, HoldState &h, const Model &model, HoldData &data,
                  const Vec &q, const Vec &phi_hat, const Vec &tau, const Vec &r) {
  h.r_adapt = r;  // (the first sample: nothing held yet, φ̂ adapts on r)
  if (!h.has_held) return;
  // M(q; π̂) from the regressor (mass_matrix_of)
  h.pi_hat.noalias() = s.basis * phi_hat;
  if (s.has_known) h.pi_hat = s.known + h.pi_hat;
  h.gravity.noalias() =
      pinocchio::computeJointTorqueRegressor(model, data, VecRef(q), VecRef(h.zero),
                                             VecRef(h.zero)) *
      h.pi_hat;
  for (int j = 0; j < s.nv; ++j) {
    h.unit.setZero();
    h.unit[j] = 1.0;
    h.term.noalias() = pinocchio::computeJointTorqueRegressor(model, data, VecRef(q),
                                                              VecRef(h.zero), VecRef(h.unit)) *
                       h.pi_hat;
    h.columns.col(j) = h.term - h.gravity;
  }
  h.inertia = 0.5 * (h.columns + h.columns.transpose());
  // L Lᵀ = M̂, or r_hold restarts at 0 (np.linalg.cholesky's LinAlgError)
  h.llt.compute(h.inertia);
  if (h.llt.info() != Eigen::Success) {
    h.r_hold.setZero();
    h.r_adapt = r - h.r_hold;
    return;
  }
  h.change = tau - h.held;
  apply_gain(s.kv, h.r_hold, h.stiffness);
  h.term.noalias() = h.inertia * h.r_hold;
  h.stiffness = h.stiffness + s.inertia_rate * h.term;
  h.forcing = s.dt * (0.5 * h.change - h.stiffness);
  h.step = h.forcing;
  h.llt.matrixL().solveInPlace(h.step);
  h.llt.matrixU().solveInPlace(h.step);
  h.r_hold = h.r_hold + h.step;
  h.r_adapt = r - h.r_hold;
}

void hold_enter(HoldState &h, const Vec &u) {
  h.held = u;
  h.has_held = true;
}

}  // namespace ctkit_kernel
