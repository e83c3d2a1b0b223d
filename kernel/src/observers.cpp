// The CT-like law's disturbance observers and the tabulated disturbance (see observers.hpp).
// Each operation is written in the order numpy evaluates the Python expression; the matrix
// products M̂ q̇ and Ĉᵀ q̇ are Eigen's (numpy's BLAS may round them otherwise: to round-off).
#include "observers.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/model.hpp>

#include <algorithm>
#include <cmath>

namespace ctkit_kernel {

namespace {

using VecRef = Eigen::Ref<const Vec>;
using Data = pinocchio::DataTpl<double, 0, pinocchio::JointCollectionDefaultTpl>;

/// M̂(q) = α_M M(q), both triangles (ModelEstimate.mass_matrix).
const Mat &mass(const Scenario &s, ObserverState &o, const Vec &q) {
  pinocchio::crba(*s.observer_model, o.data, VecRef(q), pinocchio::Convention::LOCAL);
  o.data.M.triangularView<Eigen::StrictlyLower>() =
      o.data.M.transpose().triangularView<Eigen::StrictlyLower>();
  if (s.observer_inertia_scale == 1.0) return o.data.M;
  o.scaled = s.observer_inertia_scale * o.data.M;
  return o.scaled;
}

}  // namespace

ObserverState::ObserverState(const Scenario &s)
    : data(s.observer_model != nullptr ? Data(*s.observer_model) : Data()) {
  for (Vec *x : {&v_calc, &a_cmd, &p0, &integral, &residual, &estimate, &momentum, &rate, &term})
    x->setZero(s.nv);
  q = s.q0;
  v = s.v0;
  if (s.observer == OBSERVER_ESTIMATOR) {
    v_calc = s.v0;  // reset: q̇_calc ← q̇(0) (the true initial state: ŵ(0) = l (q̇(0) − q̇~_0))
  } else if (s.observer == OBSERVER_MOMENTUM) {
    p0.noalias() = mass(s, *this, s.q0) * s.v0;  // reset: p(0) ← M̂(q0) q̇0
  }
}

void observe(const Scenario &s, ObserverState &o, int k, const Vec &q, const Vec &v, const Vec &a,
             Vec &tau) {
  if (s.observer == OBSERVER_ESTIMATOR) {  // ŵ = l (q̇_calc − q̇)
    o.a_cmd = a;
    o.estimate = s.observer_gain.cwiseProduct(o.v_calc - v);
  } else {  // τ̂_D = −r, r = K_O (M̂(q) q̇ − p(0) − ∫)
    o.q = q;
    o.v = v;
    o.momentum.noalias() = mass(s, o, q) * v;
    o.residual = s.observer_gain.cwiseProduct((o.momentum - o.p0) - o.integral);
    o.estimate = -o.residual;
  }
  if (s.observer_log != nullptr)
    Eigen::Map<Vec>(s.observer_log + static_cast<std::ptrdiff_t>(k) * s.nv, s.nv) = o.estimate;
  if (s.observer_compensate) tau = tau + o.estimate;
}

void observer_advance(const Scenario &s, ObserverState &o, const Vec &u) {
  if (s.observer == OBSERVER_ESTIMATOR) {  // q̇_calc ← q̇_calc + dt q̈_calc
    o.v_calc = o.v_calc + s.dt * o.a_cmd;
    return;
  }
  // ∫ ← ∫ + dt (u + Ĉᵀ q̇ − ĝ + r) at the sample's (q~, q̇~), Ĉ = α_C C (always scaled, as
  // ModelEstimate.coriolis_matrix)
  const Model &model = *s.observer_model;
  pinocchio::computeCoriolisMatrix(model, o.data, VecRef(o.q), VecRef(o.v));
  o.scaled = s.observer_coriolis_scale * o.data.C;
  o.term.noalias() = o.scaled.transpose() * o.v;
  o.rate = u + o.term;
  if (s.observer_gravity_scale != 0.0) {  // (α_g = 0: ĝ is zeros, and x − 0 is x)
    const Vec &g = pinocchio::computeGeneralizedGravity(model, o.data, VecRef(o.q));
    if (s.observer_gravity_scale == 1.0)
      o.rate = o.rate - g;
    else
      o.rate = o.rate - s.observer_gravity_scale * g;
  }
  o.rate = o.rate + o.residual;
  o.integral = o.integral + s.dt * o.rate;
}

void table_disturbance(const Scenario &s, double t, Vec &out) {
  const Vec &times = s.disturbance_times;
  const Mat &values = s.disturbance_values;
  const Eigen::Index n = times.size(), last = n - 1;
  out.resize(s.nv);
  // np.interp(t, times, values[:, j]): fp[0] before the first time, fp[-1] from the last,
  // fp[j] at a time of the table, else slope (t − x_j) + fp[j]
  if (!(t > times[0])) {
    out = values.row(0).transpose();
    return;
  }
  if (!(t < times[last])) {
    out = values.row(last).transpose();
    return;
  }
  const double *begin = times.data();
  const Eigen::Index j = (std::upper_bound(begin, begin + n, t) - begin) - 1;  // x_j <= t < x_j+1
  if (times[j] == t) {
    out = values.row(j).transpose();
    return;
  }
  const double span = times[j + 1] - times[j], offset = t - times[j];
  for (int i = 0; i < s.nv; ++i) {
    const double slope = (values(j + 1, i) - values(j, i)) / span;
    out[i] = slope * offset + values(j, i);
  }
}

std::string observer_problem(const Scenario &s) {
  auto count = [](const char *name, Eigen::Index got, Eigen::Index want) {
    return std::string(name) + " has " + std::to_string(got) + " entries, expected " +
           std::to_string(want);
  };
  if (s.observer != OBSERVER_NONE) {
    if (s.observer != OBSERVER_ESTIMATOR && s.observer != OBSERVER_MOMENTUM)
      return "unknown observer kind";
    if (s.law != LAW_CT) return "an observer needs the CT-like law (law 0)";
    if (s.observer_gain.size() != s.nv) return count("observer_gain", s.observer_gain.size(), s.nv);
    if (s.observer == OBSERVER_MOMENTUM) {
      if (s.observer_model == nullptr)
        return "the momentum observer needs its model (set_observer_model)";
      if (model_nq(*s.observer_model) != s.nq || model_nv(*s.observer_model) != s.nv)
        return "the observer's model does not have nq and nv";
    }
  }
  if (s.observer == OBSERVER_NONE && s.observer_log != nullptr)
    return "the observer's log is set but observer is 0";
  if (s.has_table_disturbance) {
    const Eigen::Index rows = s.disturbance_times.size();
    if (rows < 1) return "the disturbance table has no rows";
    if (s.disturbance_values.rows() != rows || s.disturbance_values.cols() != s.nv)
      return "disturbance_values is not (" + std::to_string(rows) + ", nv) (one row per time)";
    for (Eigen::Index i = 0; i < rows; ++i) {
      if (!std::isfinite(s.disturbance_times[i]) ||
          (i > 0 && !(s.disturbance_times[i] > s.disturbance_times[i - 1])))
        return "disturbance_times must be finite and strictly increasing";
    }
  }
  return {};
}

}  // namespace ctkit_kernel
