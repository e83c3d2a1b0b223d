// The voltage drive (ctkit.controllers.voltage_drive.DriveLaw): a stage after any law's torque
// request. Internal to the kernel: loop.cpp holds a DriveState in its LoopState and calls these
// at the sample.
#pragma once

#include "kernel.hpp"

namespace ctkit_kernel {

/// What the drive carries over a sample: the back-EMF it compensated and the issued command.
struct DriveState {
  Vec emf;     // b ⊙ ṽ [V]
  Vec issued;  // the issued (saturated) voltage, kept while the inner law advances
  Vec x;       // scratch: the torque the issued voltage stands for
};

/// Sizes the state's vectors (nv each).
void drive_setup(const Scenario &s, DriveState &d);

/// The drive's voltage at sample k from the inner law's request τ_cmd (in ``tau_cmd``, replaced
/// by V = a ⊙ τ_cmd + b ⊙ ṽ) and the velocity the controller reads ``v_read``
/// (VoltageDrive.compute); logs τ_cmd.
void drive_command(const Scenario &s, DriveState &d, int k, const Vec &v_read, Vec &tau_cmd);

/// Before the inner law advances: ``u`` (the issued voltage) is kept and replaced by the torque it
/// stands for, (u − b ⊙ ṽ) / a (VoltageDrive.advance); drive_leave puts it back.
void drive_enter(const Scenario &s, DriveState &d, Vec &u);
void drive_leave(DriveState &d, Vec &u);

}  // namespace ctkit_kernel
