// The contact plane (ctkit.taskspace.contact.ContactPlane and AttachedContact) in the kernel's
// plant, each operation in the order numpy evaluates the Python expression:
//   pose, J      computeFrameJacobian (world-aligned), which leaves oMf as updateFramePlacement
//   r = R o,  p = p_o + r,  J_p = J[:3] − [r]ₓ J[3:],  ṗ = J_p q̇
//   δ = (p_plane − p)·n;  F = 0 if δ <= 0, else f_n = max(0, k δ − d ṗ·n), F = f_n n
//   friction     F ← F − μ f_n v_t / √(v_t·v_t + v_s²),  v_t = ṗ − (ṗ·n) n   (μ > 0, f_n > 0)
//   τ_ext = J_pᵀ F
// numpy forms the 3-vector dot products and the small matrix products by BLAS, whose order of
// summation may differ from these loops in the last bit: the two paths agree to round-off.
#include "contact.hpp"

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/multibody/model.hpp>

#include <algorithm>
#include <cmath>

namespace ctkit_kernel {

namespace {

double dot3(const Eigen::Vector3d &a, const Eigen::Vector3d &b) {
  return (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2];
}

}  // namespace

ContactState::ContactState(const Scenario &s) : data(*s.plant) {
  jacobian.setZero(6, s.nv);
  linear.setZero(3, s.nv);
  lever.setZero();
  point.setZero();
  velocity.setZero();
  force.setZero();
  torque.setZero(s.nv);
}

const Vec &contact_torque(const Scenario &s, ContactState &c, const Vec &q, const Vec &v) {
  const Model &model = *s.plant;
  const auto frame = static_cast<pinocchio::FrameIndex>(s.contact_frame);
  c.jacobian.setZero();
  pinocchio::computeFrameJacobian(model, c.data, q, frame, pinocchio::LOCAL_WORLD_ALIGNED,
                                  c.jacobian);
  // the frame's pose as computeFrameJacobian leaves it: the forward kinematics of the frame's
  // support and oMf = oMi · placement, the very steps of forwardKinematics and
  // updateFramePlacement that frame_pose calls (the same numbers, one pass fewer)
  const pinocchio::SE3 &pose = c.data.oMf[frame];
  const Eigen::Vector3d offset(s.contact_offset[0], s.contact_offset[1], s.contact_offset[2]);
  const Eigen::Matrix3d &R = pose.rotation();
  for (int i = 0; i < 3; ++i)
    c.lever[i] = (R(i, 0) * offset[0] + R(i, 1) * offset[1]) + R(i, 2) * offset[2];
  const Eigen::Vector3d &r = c.lever;
  // [r]ₓ = [[0, −r2, r1], [r2, 0, −r0], [−r1, r0, 0]]
  const double skew[3][3] = {{0.0, -r[2], r[1]}, {r[2], 0.0, -r[0]}, {-r[1], r[0], 0.0}};
  for (int j = 0; j < s.nv; ++j)
    for (int i = 0; i < 3; ++i) {
      const double cross = (skew[i][0] * c.jacobian(3, j) + skew[i][1] * c.jacobian(4, j)) +
                           skew[i][2] * c.jacobian(5, j);
      c.linear(i, j) = c.jacobian(i, j) - cross;
    }
  c.point = pose.translation() + r;
  for (int i = 0; i < 3; ++i) {
    double sum = 0.0;
    for (int j = 0; j < s.nv; ++j) sum = j == 0 ? c.linear(i, 0) * v[0] : sum + c.linear(i, j) * v[j];
    c.velocity[i] = sum;
  }
  const Eigen::Vector3d n(s.contact_normal[0], s.contact_normal[1], s.contact_normal[2]);
  const Eigen::Vector3d plane(s.contact_point[0], s.contact_point[1], s.contact_point[2]);
  const Eigen::Vector3d gap = plane - c.point;
  c.penetration = dot3(gap, n);
  if (c.penetration <= 0.0) {  // (a NaN δ goes on, as in Python)
    c.force.setZero();
    c.torque.setZero();
    return c.torque;
  }
  const double normal_speed = dot3(c.velocity, n);
  const double push = s.contact_stiffness * c.penetration - s.contact_damping * normal_speed;
  const double f_n = push > 0.0 ? push : 0.0;  // Python's max(0.0, push) (0.0 for a NaN push)
  c.force = f_n * n;
  if (s.contact_friction > 0.0 && f_n > 0.0) {
    const Eigen::Vector3d tangential = c.velocity - normal_speed * n;
    const double scale = std::sqrt(dot3(tangential, tangential) +
                                   s.contact_slip_velocity * s.contact_slip_velocity);
    const double mu_f = s.contact_friction * f_n;
    for (int i = 0; i < 3; ++i) c.force[i] = c.force[i] - mu_f * tangential[i] / scale;
  }
  for (int j = 0; j < s.nv; ++j)
    c.torque[j] = (c.linear(0, j) * c.force[0] + c.linear(1, j) * c.force[1]) +
                  c.linear(2, j) * c.force[2];
  return c.torque;
}

void contact_sample(const Scenario &s, ContactState &c, const Vec &q, const Vec &v, int k,
                    Eigen::Vector3d &reading) {
  contact_torque(s, c, q, v);
  const std::ptrdiff_t at = static_cast<std::ptrdiff_t>(k);
  for (int i = 0; i < 3; ++i) s.contact_force[3 * at + i] = c.force[i];
  s.contact_penetration[at] = c.penetration;
  Eigen::Map<Vec>(s.contact_torque_log + at * s.nv, s.nv) = c.torque;
  reading = c.force;
  if (s.has_force_channel) {
    const double *w = s.force_noise != nullptr ? s.force_noise + 3 * at : nullptr;
    for (int i = 0; i < 3; ++i) {
      double x = reading[i] + s.force_bias[i];
      if (w != nullptr) x = x + w[i];
      reading[i] = x;
    }
  }
  if (s.force_measured != nullptr)
    for (int i = 0; i < 3; ++i) s.force_measured[3 * at + i] = reading[i];
}

std::string contact_problem(const Scenario &s) {
  if (!s.has_contact) {
    if (s.contact_force != nullptr || s.has_force_channel || s.force_noise != nullptr ||
        s.force_measured != nullptr)
      return "a contact log, force channel or force noise is set but has_contact is false";
    return "";
  }
  for (const Vec *x : {&s.contact_point, &s.contact_normal, &s.contact_offset})
    if (x->size() != 3) return "a contact vector (point, normal, offset) does not have 3 entries";
  if (s.contact_frame < 0 || s.contact_frame >= static_cast<int>(s.plant->nframes))
    return "contact_frame is not a frame of the plant's model";
  if (s.contact_force == nullptr || s.contact_penetration == nullptr ||
      s.contact_torque_log == nullptr)
    return "has_contact needs the contact's logs (set_contact_logs)";
  if (s.has_force_channel && s.force_bias.size() != 3)
    return "force_bias does not have 3 entries";
  if (s.force_noise != nullptr && !s.has_force_channel)
    return "force noise is set but has_force_channel is false";
  return "";
}

}  // namespace ctkit_kernel
