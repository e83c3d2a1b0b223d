// The benchmark's references: the minimal C++ loops of computed torque, sliding mode and
// Slotine–Li, and the dynamics floor.
//
// Neither is ctkit's loop: the first is the least a C++ program must do for the benchmark's
// closed loop (one RNEA, one or four ABA, the logs), the second the cost of the two dynamics
// calls alone. ctkit.benchmark reports its loops against both.
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <ctime>
#include <stdexcept>
#include <string>
#include <cmath>
#include <vector>

#include "kernel.hpp"
#include "task.hpp"

namespace ctkit_kernel {

using Data = pinocchio::DataTpl<double, 0, pinocchio::JointCollectionDefaultTpl>;
using VecRef = Eigen::Ref<const Vec>;
using RowMap = Eigen::Map<const Vec>;
using OutMap = Eigen::Map<Vec>;

namespace {

/// One control period of the plant under τ: one ABA (semi-implicit Euler) or four (RK4).
void plant_step(const Model &model, Data &data, bool rk4, double dt, Vec &q, Vec &v,
                const Vec &tau) {
  if (!rk4) {
    v += dt * pinocchio::aba(model, data, VecRef(q), VecRef(v), VecRef(tau));
    q += dt * v;
    return;
  }
  const double half = 0.5 * dt;
  const Vec a1 = pinocchio::aba(model, data, VecRef(q), VecRef(v), VecRef(tau));
  const Vec v2 = v + half * a1;
  const Vec a2 = pinocchio::aba(model, data, VecRef(q + half * v), VecRef(v2), VecRef(tau));
  const Vec v3 = v + half * a2;
  const Vec a3 = pinocchio::aba(model, data, VecRef(q + half * v2), VecRef(v3), VecRef(tau));
  const Vec v4 = v + dt * a3;
  const Vec a4 = pinocchio::aba(model, data, VecRef(q + dt * v3), VecRef(v4), VecRef(tau));
  q += dt / 6.0 * (v + 2.0 * (v2 + v3) + v4);
  v += dt / 6.0 * (a1 + 2.0 * (a2 + a3) + a4);
}

/// The loop every reference shares: q, v, τ logged at each sample, τ = law(k, q, v) held over
/// the period.
template <typename Law>
void closed_loop(const Model &model, Data &data, bool rk4, int steps, double dt, const Vec &q0,
                 double *q_log, double *v_log, double *tau_log, Law law) {
  const int nq = model.nq, nv = model.nv;
  Vec q = q0, v = Vec::Zero(nv), tau(nv);
  for (int k = 0; k < steps; ++k) {
    const std::ptrdiff_t iv = static_cast<std::ptrdiff_t>(k) * nv;
    OutMap(q_log + static_cast<std::ptrdiff_t>(k) * nq, nq) = q;
    OutMap(v_log + iv, nv) = v;
    law(k, q, v, tau);
    OutMap(tau_log + iv, nv) = tau;
    if (k == steps - 1) break;
    plant_step(model, data, rk4, dt, q, v, tau);
  }
}

}  // namespace

void reference_loop(const Model &model, bool rk4, int steps, double dt, const double *q_ref,
                    const double *v_ref, const double *a_ref, const Vec &q0, double kp, double kd,
                    double *q_log, double *v_log, double *tau_log) {
  Data data(model);
  const int nq = model.nq, nv = model.nv;
  Vec a(nv);
  closed_loop(model, data, rk4, steps, dt, q0, q_log, v_log, tau_log,
              [&](int k, const Vec &q, const Vec &v, Vec &tau) {
                const std::ptrdiff_t iq = static_cast<std::ptrdiff_t>(k) * nq, iv = k * nv;
                a = RowMap(a_ref + iv, nv) + kd * (RowMap(v_ref + iv, nv) - v) +
                    kp * (RowMap(q_ref + iq, nq) - q);
                tau = pinocchio::rnea(model, data, VecRef(q), VecRef(v), VecRef(a));
              });
}

void sliding_reference_loop(const Model &model, bool rk4, int steps, double dt,
                            const double *q_ref, const double *v_ref, const double *a_ref,
                            const Vec &q0, double lam, double gain, double width, double *q_log,
                            double *v_log, double *tau_log) {
  Data data(model);
  const int nq = model.nq, nv = model.nv;
  Vec e(nv), de(nv), s(nv), vs(nv), as(nv);
  closed_loop(model, data, rk4, steps, dt, q0, q_log, v_log, tau_log,
              [&](int k, const Vec &q, const Vec &v, Vec &tau) {
                const std::ptrdiff_t iq = static_cast<std::ptrdiff_t>(k) * nq, iv = k * nv;
                e = RowMap(q_ref + iq, nq) - q;
                de = RowMap(v_ref + iv, nv) - v;
                s = de + lam * e;
                vs = RowMap(v_ref + iv, nv) + lam * e;
                as = RowMap(a_ref + iv, nv) + lam * de;
                pinocchio::crba(model, data, VecRef(q), pinocchio::Convention::LOCAL);
                tau.noalias() = data.M.selfadjointView<Eigen::Upper>() * as;
                tau.noalias() +=
                    pinocchio::computeCoriolisMatrix(model, data, VecRef(q), VecRef(v)) * vs;
                tau += pinocchio::computeGeneralizedGravity(model, data, VecRef(q));
                tau += gain * (s / width).array().tanh().matrix();
              });
}

void adaptive_reference_loop(const Model &model, bool rk4, int steps, double dt,
                             const double *q_ref, const double *v_ref, const double *a_ref,
                             const Vec &q0, double lam, double kv, double gamma, const Mat &basis,
                             const Vec &phi0, double *q_log, double *v_log, double *tau_log) {
  Data data(model);
  const int nq = model.nq, nv = model.nv;
  const double root5 = std::sqrt(5.0);
  Vec e(nv), de(nv), r(nv), vs(nv), as(nv), zero = Vec::Zero(nv), phi = phi0;
  Mat y(nv, basis.rows()), yp(nv, basis.cols());
  closed_loop(model, data, rk4, steps, dt, q0, q_log, v_log, tau_log,
              [&](int k, const Vec &q, const Vec &v, Vec &tau) {
                const std::ptrdiff_t iq = static_cast<std::ptrdiff_t>(k) * nq, iv = k * nv;
                e = RowMap(q_ref + iq, nq) - q;
                de = RowMap(v_ref + iv, nv) - v;
                r = de + lam * e;
                vs = RowMap(v_ref + iv, nv) + lam * e;
                as = RowMap(a_ref + iv, nv) + lam * de;
                y = 1.25 * pinocchio::computeJointTorqueRegressor(
                               model, data, VecRef(q), VecRef((v + vs) / root5), VecRef(0.8 * as));
                y -= 0.25 * pinocchio::computeJointTorqueRegressor(model, data, VecRef(q),
                                                                   VecRef(v - vs), VecRef(zero));
                yp.noalias() = y * basis;
                tau.noalias() = yp * phi;
                tau += kv * r;
                phi.noalias() += (dt * gamma) * (yp.transpose() * r);  // φ̂ for the next sample
              });
}

void cartesian_reference_loop(const Model &model, bool rk4, int steps, double dt, int frame,
                              bool pose, const double *position, const double *rotation,
                              const double *velocity, const double *acceleration, const Vec &q0,
                              double kp, double kd, double posture_kp, double posture_kd,
                              const Vec &posture, double threshold, double max_damping,
                              double *q_log, double *v_log, double *tau_log) {
  Data data(model);
  const int nv = model.nv, m = pose ? 6 : 3;
  const auto id = static_cast<pinocchio::FrameIndex>(frame);
  const bool redundant = nv > m;
  Mat j6 = Mat::Zero(6, nv), dj6 = Mat::Zero(6, nv), pinv(nv, m);
  Vec e(m), de(m), a(m), a_null = Vec::Zero(nv), a_cmd(nv), w(m);
  closed_loop(model, data, rk4, steps, dt, q0, q_log, v_log, tau_log,
              [&](int k, const Vec &q, const Vec &v, Vec &tau) {
                pinocchio::forwardKinematics(model, data, VecRef(q));
                const auto &oMf = pinocchio::updateFramePlacement(model, data, id);
                pinocchio::computeFrameJacobian(model, data, VecRef(q), id,
                                                pinocchio::LOCAL_WORLD_ALIGNED, j6);
                pinocchio::computeJointJacobiansTimeVariation(model, data, VecRef(q), VecRef(v));
                pinocchio::getFrameJacobianTimeVariation(model, data, id,
                                                         pinocchio::LOCAL_WORLD_ALIGNED, dj6);
                const auto J = j6.topRows(m);
                const std::ptrdiff_t k3 = static_cast<std::ptrdiff_t>(k) * 3, k6 = 2 * k3;
                e.head<3>() = Eigen::Map<const Eigen::Vector3d>(position + k3) - oMf.translation();
                if (pose) {  // log(R_d Rᵀ)
                  const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> rd(
                      rotation + 3 * k3);
                  const Eigen::Matrix3d d = rd * oMf.rotation().transpose();
                  e.tail<3>() = Eigen::AngleAxisd(d).angle() * Eigen::AngleAxisd(d).axis();
                }
                de = Eigen::Map<const Vec>(velocity + k6, m) - J * v;
                a = Eigen::Map<const Vec>(acceleration + k6, m) + kd * de + kp * e -
                    dj6.topRows(m) * v;
                Eigen::JacobiSVD<Mat> svd(J, Eigen::ComputeThinU | Eigen::ComputeThinV);
                const Vec &sigma = svd.singularValues();
                const double smin = sigma[m - 1], r = smin / threshold;
                const double lam2 = smin >= threshold ? 0.0 : max_damping * max_damping * (1.0 - r * r);
                w = sigma.array() / (sigma.array().square() + lam2);
                pinv.noalias() = svd.matrixV() * w.asDiagonal() * svd.matrixU().transpose();
                a_cmd.noalias() = pinv * a;
                if (redundant) {
                  a_null = posture_kp * (posture - q) - posture_kd * v;
                  a_cmd += a_null - pinv * (J * a_null);
                }
                tau = pinocchio::rnea(model, data, VecRef(q), VecRef(v), VecRef(a_cmd));
              });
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

// ---- kernel-bench: the dynamics floor of one law's step (ctkit.benchmark.family_batch) ----

namespace {

/// The Pinocchio calls law_floor times, by the names ctkit.benchmark.family_batch's table uses.
enum class Call { ABA, RNEA, CRBA, NLE, GRAVITY, CORIOLIS, REGRESSOR, KINEMATICS, JACOBIAN,
                  JACOBIAN_DOT };

Call call_named(const std::string &name) {
  static const std::pair<const char *, Call> names[] = {
      {"aba", Call::ABA},           {"rnea", Call::RNEA},
      {"crba", Call::CRBA},         {"nle", Call::NLE},
      {"gravity", Call::GRAVITY},   {"coriolis", Call::CORIOLIS},
      {"regressor", Call::REGRESSOR}, {"kinematics", Call::KINEMATICS},
      {"jacobian", Call::JACOBIAN}, {"jacobian_dot", Call::JACOBIAN_DOT}};
  for (const auto &entry : names)
    if (name == entry.first) return entry.second;
  throw std::invalid_argument("calls: unknown call '" + name +
                              "' (expected aba, rnea, crba, nle, gravity, coriolis, regressor, "
                              "kinematics, jacobian or jacobian_dot)");
}

/// Seconds on the wall clock, or of this thread's CPU time (``cpu``: where the system has it).
double seconds_now(bool cpu) {
#ifdef CLOCK_THREAD_CPUTIME_ID
  if (cpu) {
    timespec now{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
    return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
  }
#else
  (void)cpu;
#endif
  const std::chrono::duration<double> since = std::chrono::steady_clock::now().time_since_epoch();
  return since.count();
}

}  // namespace

double law_floor(const Model &model, const Vec &q, const std::vector<std::string> &names,
                 int frame, int count, int repeats, bool cpu) {
  if (q.size() != model.nq) throw std::invalid_argument("q: expected (nq,)");
  if (frame < 0 || frame >= static_cast<int>(model.nframes))
    throw std::invalid_argument("frame: expected 0 <= frame < nframes");
  if (names.empty()) throw std::invalid_argument("calls: expected at least one call");
  if (count < 1 || repeats < 1) throw std::invalid_argument("count, repeats: expected >= 1");
  std::vector<Call> steps;
  for (const std::string &name : names) steps.push_back(call_named(name));
  Data data(model);
  const auto id = static_cast<pinocchio::FrameIndex>(frame);
  const Vec v = Vec::Constant(model.nv, 0.1), a = Vec::Constant(model.nv, 0.2);
  const Vec tau = pinocchio::rnea(model, data, VecRef(q), VecRef(v), VecRef(a));
  Mat jacobian = Mat::Zero(6, model.nv), jacobian_dot = Mat::Zero(6, model.nv);
  std::vector<double> rounds;
  double sink = 0.0;
  for (int r = 0; r < repeats; ++r) {
    const double start = seconds_now(cpu);
    for (int i = 0; i < count; ++i) {
      for (const Call call : steps) {
        switch (call) {  // each as the kernel's loop calls it (loop.cpp's Dynamics)
          case Call::ABA:
            sink += pinocchio::aba(model, data, VecRef(q), VecRef(v), VecRef(tau),
                                   pinocchio::Convention::LOCAL)[0];
            break;
          case Call::RNEA:
            sink += pinocchio::rnea(model, data, VecRef(q), VecRef(v), VecRef(a))[0];
            break;
          case Call::CRBA:
            sink += pinocchio::crba(model, data, VecRef(q), pinocchio::Convention::LOCAL)(0, 0);
            break;
          case Call::NLE:
            sink += pinocchio::nonLinearEffects(model, data, VecRef(q), VecRef(v))[0];
            break;
          case Call::GRAVITY:
            sink += pinocchio::computeGeneralizedGravity(model, data, VecRef(q))[0];
            break;
          case Call::CORIOLIS:
            sink += pinocchio::computeCoriolisMatrix(model, data, VecRef(q), VecRef(v))(0, 0);
            break;
          case Call::REGRESSOR:
            sink += pinocchio::computeJointTorqueRegressor(model, data, VecRef(q), VecRef(v),
                                                           VecRef(a))(0, 0);
            break;
          case Call::KINEMATICS:  // the frame's pose and velocity at (q, q̇)
            pinocchio::forwardKinematics(model, data, VecRef(q), VecRef(v));
            sink += pinocchio::updateFramePlacement(model, data, id).translation()[0];
            break;
          case Call::JACOBIAN:  // J of the frame, LOCAL_WORLD_ALIGNED
            pinocchio::computeFrameJacobian(model, data, VecRef(q), id,
                                            pinocchio::LOCAL_WORLD_ALIGNED, jacobian);
            sink += jacobian(0, 0);
            break;
          case Call::JACOBIAN_DOT:  // J̇ of the frame, LOCAL_WORLD_ALIGNED
            pinocchio::computeJointJacobiansTimeVariation(model, data, VecRef(q), VecRef(v));
            pinocchio::getFrameJacobianTimeVariation(model, data, id,
                                                     pinocchio::LOCAL_WORLD_ALIGNED, jacobian_dot);
            sink += jacobian_dot(0, 0);
            break;
        }
      }
    }
    rounds.push_back((seconds_now(cpu) - start) / count);
  }
  std::sort(rounds.begin(), rounds.end());
  volatile double keep = sink;  // (the calls are not optimised away)
  (void)keep;
  return rounds[rounds.size() / 2];
}

}  // namespace ctkit_kernel
