// The voltage drive as a stage after any law's torque request (ctkit.controllers.voltage_drive).
// Each entry is one scalar expression in the order numpy evaluates the Python one elementwise:
//   VoltageDrive.compute    e = b ṽ,  V = a τ_cmd + e
//   VoltageDrive.advance    τ = (V_applied − e) / a
#include "drive.hpp"

#include <cstddef>

namespace ctkit_kernel {

void drive_setup(const Scenario &s, DriveState &d) {
  for (Vec *x : {&d.emf, &d.issued, &d.x}) x->setZero(s.nv);
}

void drive_command(const Scenario &s, DriveState &d, int k, const Vec &v_read, Vec &tau_cmd) {
  const int nv = s.nv;
  const std::ptrdiff_t at = static_cast<std::ptrdiff_t>(k) * nv;
  for (int i = 0; i < nv; ++i) {
    const double request = tau_cmd[i];
    const double emf = s.drive_back_emf[i] * v_read[i];
    d.emf[i] = emf;
    s.drive_request[at + i] = request;
    tau_cmd[i] = s.drive_volt_per_torque[i] * request + emf;
  }
}

void drive_enter(const Scenario &s, DriveState &d, Vec &u) {
  d.issued = u;
  for (int i = 0; i < s.nv; ++i) d.x[i] = (u[i] - d.emf[i]) / s.drive_volt_per_torque[i];
  u = d.x;
}

void drive_leave(DriveState &d, Vec &u) { u.swap(d.issued); }

}  // namespace ctkit_kernel
