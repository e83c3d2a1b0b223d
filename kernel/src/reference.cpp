// The benchmark's references: the minimal C++ computed-torque loop, and the dynamics floor.
//
// Neither is ctkit's loop: the first is the least a C++ program must do for the benchmark's
// closed loop (one RNEA, one or four ABA, the logs), the second the cost of the two dynamics
// calls alone. ctkit.benchmark reports its loops against both.
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include <algorithm>
#include <chrono>
#include <vector>

#include "kernel.hpp"

namespace ctkit_kernel {

using Data = pinocchio::DataTpl<double, 0, pinocchio::JointCollectionDefaultTpl>;
using VecRef = Eigen::Ref<const Vec>;
using RowMap = Eigen::Map<const Vec>;
using OutMap = Eigen::Map<Vec>;

void reference_loop(const Model &model, bool rk4, int steps, double dt, const double *q_ref,
                    const double *v_ref, const double *a_ref, const Vec &q0, double kp, double kd,
                    double *q_log, double *v_log, double *tau_log) {
  Data data(model);
  const int nq = model.nq, nv = model.nv;
  Vec q = q0, v = Vec::Zero(nv), a(nv), tau(nv), a1(nv), a2(nv), a3(nv), a4(nv);
  for (int k = 0; k < steps; ++k) {
    const std::ptrdiff_t iq = static_cast<std::ptrdiff_t>(k) * nq;
    const std::ptrdiff_t iv = static_cast<std::ptrdiff_t>(k) * nv;
    OutMap(q_log + iq, nq) = q;
    OutMap(v_log + iv, nv) = v;
    a = RowMap(a_ref + iv, nv) + kd * (RowMap(v_ref + iv, nv) - v) +
        kp * (RowMap(q_ref + iq, nq) - q);
    tau = pinocchio::rnea(model, data, VecRef(q), VecRef(v), VecRef(a));
    OutMap(tau_log + iv, nv) = tau;
    if (k == steps - 1) break;
    if (!rk4) {
      v += dt * pinocchio::aba(model, data, VecRef(q), VecRef(v), VecRef(tau));
      q += dt * v;
      continue;
    }
    const double half = 0.5 * dt;
    a1 = pinocchio::aba(model, data, VecRef(q), VecRef(v), VecRef(tau));
    const Vec v2 = v + half * a1;
    a2 = pinocchio::aba(model, data, VecRef(q + half * v), VecRef(v2), VecRef(tau));
    const Vec v3 = v + half * a2;
    a3 = pinocchio::aba(model, data, VecRef(q + half * v2), VecRef(v3), VecRef(tau));
    const Vec v4 = v + dt * a3;
    a4 = pinocchio::aba(model, data, VecRef(q + dt * v3), VecRef(v4), VecRef(tau));
    q += dt / 6.0 * (v + 2.0 * (v2 + v3) + v4);
    v += dt / 6.0 * (a1 + 2.0 * (a2 + a3) + a4);
  }
}

double dynamics_floor(const Model &model, const Vec &q, int calls, int repeats) {
  Data data(model);
  const Vec v = Vec::Constant(model.nv, 0.1), a = Vec::Constant(model.nv, 0.2);
  Vec tau = pinocchio::rnea(model, data, VecRef(q), VecRef(v), VecRef(a));
  std::vector<double> rounds;
  double sink = 0.0;
  for (int r = 0; r < std::max(1, repeats); ++r) {
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < calls; ++i) {
      sink += pinocchio::aba(model, data, VecRef(q), VecRef(v), VecRef(tau))[0];
      sink += pinocchio::rnea(model, data, VecRef(q), VecRef(v), VecRef(a))[0];
    }
    const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start;
    rounds.push_back(took.count() / std::max(1, calls));
  }
  std::sort(rounds.begin(), rounds.end());
  volatile double keep = sink;  // (the calls are not optimised away)
  (void)keep;
  return rounds[rounds.size() / 2];
}

}  // namespace ctkit_kernel
