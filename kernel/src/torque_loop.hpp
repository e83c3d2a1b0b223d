// The joint torque loop (ctkit.controllers.torque_loop.TorqueLoopLaw): a stage after any law's
// τ_d, and the joint torque sensors' reading it feeds back (ctkit.sim.joint_torque). Internal to
// the kernel: loop.cpp holds a TorqueLoopState in its LoopState and calls these at the sample.
#pragma once

#include <utility>
#include <vector>

#include "kernel.hpp"

namespace ctkit_kernel {

/// What the torque loop carries over a sample: the sensor's reading and the loop's terms.
struct TorqueLoopState {
  Vec reading;  // τ_s on elastic joints, τ_J = u − B_m q̇ on rigid ones, + b_τ + w_τ (as read)
  Vec omega;    // θ̇ on elastic joints, q̇ on rigid ones (the motor side's encoders: true)
  Vec desired;  // τ_d, the wrapped law's command
  Vec rate;     // K (θ̇ − ṽ)
  Vec command;  // τ_m before the feedforward
  Vec issued;   // the issued (saturated) command, kept while the wrapped law advances
  Vec total;    // τ_m with the feedforward (the command issued before the plant's saturation)
  Vec x;        // scratch
};

/// Sizes the state's vectors (nv each).
void torque_loop_setup(const Scenario &s, TorqueLoopState &tl);

/// The joint torque sensors' reading at sample k from the TRUE state (q, q̇, the elastic joints'
/// motors ``x`` = (θ_E, θ̇_E) at their (q index, v index) ``elastic``) and the input held over the
/// last period ``input`` (JointTorqueSensor.values, then the Channel's b_τ + w_τ,k when
/// has_torque_reading), into tl.reading and tl.omega.
void read_joint_torque(const Scenario &s, TorqueLoopState &tl, int k, const Vec &q, const Vec &v,
                       const Vec &x, const std::vector<std::pair<int, int>> &elastic,
                       const Vec &input);

/// The loop's command at sample k from the wrapped law's τ_d (in ``tau_cmd``, replaced by τ_m)
/// and the velocity the controller reads ``v_read`` (JointTorqueLoop.compute, then
/// ElasticJointCT's + τ_ff,k); logs τ_d, τ_s and the rate.
void torque_loop_command(const Scenario &s, TorqueLoopState &tl, int k, const Vec &v_read,
                         Vec &tau_cmd);

/// Before the wrapped law advances: ``u`` (the issued command) is kept and replaced by the τ_d it
/// stands for (JointTorqueLoop.advance, ElasticJointCT.advance); torque_loop_leave puts it back.
void torque_loop_enter(const Scenario &s, TorqueLoopState &tl, int k, Vec &u);
void torque_loop_leave(TorqueLoopState &tl, Vec &u);

}  // namespace ctkit_kernel
