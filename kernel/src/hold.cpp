// Slotine–Li's zero-order hold correction (branch kernel-hold; see hold.hpp), in the order of
// ctkit.controllers.adaptive.SlotineLiAdaptive._hold_response and
// ctkit.identification.regressor.mass_matrix_of:
//   π̂ = π_known + P φ̂;  M̂ = Σ_i J_iᵀ I_i(π̂_i) J_i (the body Jacobians and the spatial
//   inertias of the estimated parameters: the value of mass_matrix_of's regressor columns
//   Y_τ(q, 0, e_j) π̂ − Y_τ(q, 0, 0) π̂, one Jacobian pass for nv + 1 regressors);
//   M̂ ← ½ (M̂ + M̂ᵀ);
//   L Lᵀ = M̂ (Cholesky; r_hold = 0 where it fails);
//   f = dt (½ (τ − τ_held) − (K_v r_hold + k (M̂ r_hold)));  r_hold ← r_hold + L⁻ᵀ L⁻¹ f.
// numpy factors M̂ with LAPACK and solves the two triangles as general systems (LU), Eigen with
// its LLT and triangular solves, and the products are BLAS's against Eigen's: the two agree to
// round-off, not bit for bit (M̂ summed in another order than the regressor's, too).
#include "hold.hpp"

#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/algorithm/jacobian.hpp>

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

/// The 6 x 6 spatial inertia (linear, angular) of one body's ten parameters ``p`` (m, m c,
/// I about the joint frame's origin: pinocchio's dynamic parameters), linear in them, so that
/// any estimate (m = 0, say) has one: [[m 1, −[m c]×], [[m c]×, I]] (pinocchio's Inertia::matrix).
void spatial_inertia(const double *p, Eigen::Matrix<double, 6, 6> &out) {
  out.setZero();
  out(0, 0) = out(1, 1) = out(2, 2) = p[0];
  const double x = p[1], y = p[2], z = p[3];
  Eigen::Matrix3d skew;
  skew << 0.0, -z, y, z, 0.0, -x, -y, x, 0.0;
  out.bottomLeftCorner<3, 3>() = skew;
  out.topRightCorner<3, 3>() = -skew;
  out.bottomRightCorner<3, 3>() << p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9];
}

}  // namespace

HoldState::HoldState(const Scenario &s) {
  for (Vec *x : {&r_hold, &held, &r_adapt, &change, &stiffness, &forcing, &step, &term})
    x->setZero(s.nv);
  columns.setZero(s.nv, s.nv);
  jacobian.setZero(6, s.nv);
  weighted.setZero(6, s.nv);
  inertia.setZero(s.nv, s.nv);
}

void hold_correct(const Scenario &s, HoldState &h, const Model &model, HoldData &data,
                  const Vec &q, const Vec &phi_hat, const Vec &tau, const Vec &r) {
  h.r_adapt = r;  // (the first sample: nothing held yet, φ̂ adapts on r)
  if (!h.has_held) return;
  // M(q; π̂) = Σ_i J_iᵀ I_i(π̂_i) J_i, then ½ (M + Mᵀ) (mass_matrix_of's value)
  h.pi_hat.noalias() = s.basis * phi_hat;
  if (s.has_known) h.pi_hat = s.known + h.pi_hat;
  pinocchio::computeJointJacobians(model, data, VecRef(q));
  h.columns.setZero();
  for (int i = 1; i < model.njoints; ++i) {
    spatial_inertia(h.pi_hat.data() + 10 * (i - 1), h.body);
    h.jacobian.setZero();
    pinocchio::getJointJacobian(model, data, static_cast<pinocchio::JointIndex>(i),
                                pinocchio::LOCAL, h.jacobian);
    h.weighted.noalias() = h.body * h.jacobian;
    h.columns.noalias() += h.jacobian.transpose() * h.weighted;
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
