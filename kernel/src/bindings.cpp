// The Python module ctkit_kernel._core: scenarios filled from Python, run with the GIL released.
//
// ctkit.sim.compiled is the only caller: it checks every input and allocates every log (numpy
// arrays it owns); this module checks only what would make C++ read or write out of bounds.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "contact.hpp"
#include "hold.hpp"
#include "kernel.hpp"
#include "observers.hpp"
#include "task.hpp"

namespace nb = nanobind;
using namespace ctkit_kernel;

namespace ctkit_kernel {
/// The seconds one step of a law's Pinocchio ``calls`` take on ``model`` at ``q`` (q̇ = 0.1,
/// q̈ = 0.2, τ = RNEA(q, q̇, q̈)), each call as the loop makes it, the median of ``repeats``
/// rounds of ``count`` steps, on the wall clock or (``cpu``) in the thread's CPU time; ``frame``
/// is the frame of the kinematic calls. The names: aba,
/// rnea, crba, nle, gravity, coriolis, regressor, kinematics, jacobian, jacobian_dot (an
/// unknown one, an empty list, count or repeats < 1, a frame out of range: invalid_argument).
/// (kernel-bench: declared here, the one caller, not in kernel.hpp; defined in reference.cpp.)
double law_floor(const Model &model, const Vec &q, const std::vector<std::string> &calls,
                 int frame, int count, int repeats, bool cpu);
}  // namespace ctkit_kernel

namespace {

using Input = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using Output = nb::ndarray<double, nb::c_contig, nb::device::cpu>;

/// An array a scenario reads or writes: the shape it was bound with, and the size field (nq or
/// nv) its columns follow, so that a scenario resized after binding is refused, not overrun.
struct Bound {
  size_t rows, cols;
  const int *width;
};

/// A scenario and the Python objects whose memory it reads and writes.
struct PyScenario : Scenario {
  std::vector<nb::object> keep;
  std::map<std::string, Bound> bound;
};

void check_shape(const char *name, size_t ndim, const int64_t *shape, size_t rows, size_t cols) {
  if (ndim != 2 || static_cast<size_t>(shape[0]) != rows || static_cast<size_t>(shape[1]) != cols)
    throw nb::value_error((std::string(name) + ": expected a C-contiguous float64 array of (" +
                           std::to_string(rows) + ", " + std::to_string(cols) + ")")
                              .c_str());
}

/// ``object`` as the array the kernel reads or writes in place: a C-contiguous float64 array, never
/// a converted copy (the scenario keeps ``object`` alive, not a temporary).
template <typename Array>
Array exact(const char *name, nb::handle object) {
  Array array;
  if (!nb::try_cast<Array>(object, array, false))
    throw nb::type_error(
        (std::string(name) + ": expected a C-contiguous float64 numpy array").c_str());
  return array;
}

/// ``array`` (steps, width) bound to ``s`` as ``name`` (kept alive, its shape remembered).
template <typename Array>
auto bind(PyScenario &s, const char *name, const Array &array, nb::handle owner,
          const int &width) {
  const size_t rows = static_cast<size_t>(s.steps), cols = static_cast<size_t>(width);
  check_shape(name, array.ndim(), array.shape_ptr(), rows, cols);
  s.keep.emplace_back(nb::borrow(owner));
  s.bound[name] = Bound{rows, cols, &width};
  return array.data();
}

const double *input(PyScenario &s, const char *name, const Input &array, nb::handle owner,
                    const int &width) {
  return bind(s, name, array, owner, width);
}

double *output(PyScenario &s, const char *name, const Output &array, nb::handle owner,
               const int &width) {
  return bind(s, name, array, owner, width);
}

const Model *model(PyScenario &s, const char *name, nb::handle object) {
  const Model *m = model_from_python(object.ptr());
  if (m == nullptr)
    throw nb::type_error((std::string(name) + ": expected a pinocchio.Model").c_str());
  s.keep.emplace_back(nb::borrow(object));
  return m;
}

Gain gain(const Input &array, int nv, const char *name) {
  Gain g;
  if (array.ndim() == 1 && array.shape(0) == static_cast<size_t>(nv)) {
    g.diagonal = true;
    g.diag = Eigen::Map<const Vec>(array.data(), nv);
    return g;
  }
  if (array.ndim() == 2 && array.shape(0) == static_cast<size_t>(nv) &&
      array.shape(1) == static_cast<size_t>(nv)) {
    g.diagonal = false;
    // row-major numpy into a column-major matrix
    g.matrix = Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(array.data(), nv,
                                                                                 nv);
    return g;
  }
  throw nb::value_error((std::string(name) + ": expected (nv,) or (nv, nv)").c_str());
}

/// A scenario the loop can run without reading or writing out of bounds, or a ValueError naming
/// what is missing or of the wrong size.
void validate(const PyScenario &s) {
  auto fail = [](const std::string &what) { throw nb::value_error(("scenario: " + what).c_str()); };
  auto size = [&](const char *name, Eigen::Index got, Eigen::Index want) {
    if (got != want)
      fail(std::string(name) + " has " + std::to_string(got) + " entries, expected " +
           std::to_string(want));
  };
  for (const auto &[name, b] : s.bound)  // (steps, nq or nv) as when it was bound
    if (b.rows != static_cast<size_t>(s.steps) || b.cols != static_cast<size_t>(*b.width))
      fail(name + " was bound as (" + std::to_string(b.rows) + ", " + std::to_string(b.cols) +
           ") but the scenario is now (" + std::to_string(s.steps) + ", " +
           std::to_string(*b.width) + "): bind it again");
  if (s.plant == nullptr || s.q_log == nullptr || s.q_ref == nullptr || s.tau_cmd == nullptr ||
      s.integral == nullptr || s.a_cmd == nullptr || s.error_log == nullptr)
    fail("plant, reference and logs must be set before run()");
  if (s.nq < 1 || s.nv < 1 || s.steps < 1 || s.n_sub < 1 || !(s.dt > 0.0))
    fail("nq, nv, steps, n_sub and dt must be positive");
  if (model_nq(*s.plant) != s.nq || model_nv(*s.plant) != s.nv)
    fail("the plant's model does not have nq and nv");
  const bool needs_control = s.law == LAW_SLIDING || s.law == LAW_ADAPTIVE || s.one_rnea || s.inertia == INERTIA_MODEL ||
                             s.nonlinear == NONLINEAR_MODEL || s.nonlinear == NONLINEAR_GRAVITY ||
                             !s.control_euclidean;
  if (needs_control && s.control == nullptr) fail("the law needs the controller's model");
  if (s.control != nullptr && (model_nq(*s.control) != s.nq || model_nv(*s.control) != s.nv))
    fail("the controller's model does not have nq and nv");
  if (s.control_euclidean && s.nq != s.nv) fail("e = q_d - q needs nq == nv");
  size("q0", s.q0.size(), s.nq);
  size("v0", s.v0.size(), s.nv);
  if (s.has_limit) size("limit", s.limit.size(), s.nv);
  if (s.has_friction) size("friction", s.friction.size(), s.nv);
  if (s.has_coulomb) {
    if (!s.has_friction) fail("has_coulomb needs has_friction (B, zeros for none)");
    size("coulomb", s.coulomb.size(), s.nv);
    size("velocity_scale", s.velocity_scale.size(), s.nv);
  }
  if (s.has_constant) size("constant", s.constant.size(), s.nv);
  if (s.has_control_limit) size("control_limit", s.control_limit.size(), s.nv);
  if (s.task_law != TASK_NONE) {  // the task-space family: its own checks (task.cpp)
    const std::string problem = task_problem(s);
    if (!problem.empty()) fail(problem);
  } else if (s.law == LAW_SLIDING) {  // τ = M̂ q̈_s + Ĉ q̇_s + ĝ + K φ(s): Λ, K, ε; nothing integrated
    for (const Gain *g : {&s.lam, &s.switch_gain}) {
      if (g->diagonal) size("a sliding gain (set_sliding)", g->diag.size(), s.nv);
      else if (g->matrix.rows() != s.nv || g->matrix.cols() != s.nv)
        fail("a sliding gain is not nv x nv");
    }
    if (s.switching == SWITCH_SAT || s.switching == SWITCH_TANH)
      size("width", s.width.size(), s.nv);
    else if (s.switching != SWITCH_SIGN)
      fail("unknown switching kind");
    if (s.integrating) fail("sliding mode integrates nothing (integrating must be false)");
  } else if (s.law == LAW_ADAPTIVE) {  // τ = Y P φ̂ + Y π_known + K_v r: Λ, K_v, Γ, P, π, φ̂(0)
    const int p = s.parameters;
    if (p < 1) fail("parameters must be >= 1");
    for (const Gain *g : {&s.lam, &s.kv}) {
      if (g->diagonal) size("a gain of set_adaptive", g->diag.size(), s.nv);
      else if (g->matrix.rows() != s.nv || g->matrix.cols() != s.nv)
        fail("a gain of set_adaptive is not nv x nv");
    }
    if (s.gamma.diagonal) size("gamma", s.gamma.diag.size(), p);
    else if (s.gamma.matrix.rows() != p || s.gamma.matrix.cols() != p)
      fail("gamma is not parameters x parameters");
    const Eigen::Index pi = 10 * (model_njoints(*s.control) - 1);
    if (s.basis.rows() != pi || s.basis.cols() != p)
      fail("basis is not (10 (njoints - 1), parameters) of the controller's model");
    if (s.has_known) size("known", s.known.size(), pi);
    size("phi0", s.phi0.size(), p);
    if (s.project_masses) size("mass_mask", s.mass_mask.size(), p);
    if (s.integrating) fail("Slotine-Li integrates nothing but phi (integrating must be false)");
  } else if (is_force_law(s.law)) {  // DirectForceControl, JointImpedance (force_law.cpp)
    if (const std::string problem = force_law_problem(s); !problem.empty()) fail(problem);
  } else if (s.law != LAW_CT) {
    fail("unknown law kind");
  } else {
  for (const Gain *g : {&s.kp, &s.kd, &s.ki}) {
    if (g->diagonal) size("a gain", g->diag.size(), s.nv);
    else if (g->matrix.rows() != s.nv || g->matrix.cols() != s.nv) fail("a gain is not nv x nv");
  }
  if (s.clamp.size() != s.nv) fail("set_gains() must be called");
  size("tracking", s.tracking.size(), s.nv);
  if (s.inertia == INERTIA_DIAGONAL) size("inertia_diag", s.inertia_diag.size(), s.nv);
  else if (s.inertia == INERTIA_MATRIX) {
    if (s.inertia_matrix.rows() != s.nv || s.inertia_matrix.cols() != s.nv)
      fail("inertia_matrix is not nv x nv");
  } else if (s.inertia != INERTIA_MODEL) fail("unknown inertia kind");
  if (s.nonlinear < NONLINEAR_NONE || s.nonlinear > NONLINEAR_TABLE) fail("unknown nonlinear kind");
  if (s.nonlinear == NONLINEAR_TABLE && s.nonlinear_table == nullptr)
    fail("the nonlinear table is not set");
  }
  if (s.has_stops) {
    for (const Vec *x : {&s.stop_lower, &s.stop_upper, &s.stop_stiffness, &s.stop_damping})
      size("a joint stop's parameter", x->size(), s.nv);
    std::vector<bool> single(static_cast<size_t>(s.nv), false);  // (the coordinates it reads)
    for (const auto &[iq, iv] : single_coordinates(*s.plant)) single[static_cast<size_t>(iv)] = true;
    for (int i = 0; i < s.nv; ++i)
      if (std::isfinite(s.stop_lower[i]) && !single[static_cast<size_t>(i)])
        fail("a joint stop at v coordinate " + std::to_string(i) +
             ", which is not a single-coordinate joint's");
  }
  if (s.has_gravcomp) {
    if (s.gravcomp == nullptr) fail("has_gravcomp needs its model (set_gravcomp_model)");
    if (model_nq(*s.gravcomp) != s.nq || model_nv(*s.gravcomp) != s.nv)
      fail("the gravity-compensation model does not have nq and nv");
  }
  if (s.has_input_gain) size("input_gain", s.input_gain.size(), s.nv);
  if (s.has_motor) {
    for (const Vec *x : {&s.motor_torque_constant, &s.motor_back_emf, &s.motor_resistance,
                         &s.motor_inductance})
      size("a motor's parameter", x->size(), s.nv);
    if (s.motor_current == nullptr) fail("has_motor needs the currents' log (set_motor_log)");
  } else if (s.motor_current != nullptr) {
    fail("the currents' log is set but has_motor is false");
  }
  if (s.has_elastic) {
    if (s.has_motor) fail("has_elastic and has_motor: one actuator per plant");
    for (const Vec *x : {&s.elastic_inertia, &s.elastic_motor_damping, &s.elastic_stiffness,
                         &s.elastic_damping, &s.elastic_theta0, &s.elastic_omega0})
      size("an elastic joint's parameter", x->size(), s.nv);
    std::vector<bool> single(static_cast<size_t>(s.nv), false);
    for (const auto &[iq, iv] : single_coordinates(*s.plant)) single[static_cast<size_t>(iv)] = true;
    for (int i = 0; i < s.nv; ++i)
      if (s.elastic_inertia[i] > 0.0 && !single[static_cast<size_t>(i)])
        fail("an elastic joint at v coordinate " + std::to_string(i) +
             ", which is not a single-coordinate joint's");
    if (s.motor_position == nullptr || s.motor_velocity == nullptr)
      fail("has_elastic needs the motors' logs (set_elastic_logs)");
  } else if (s.motor_position != nullptr || s.motor_velocity != nullptr) {
    fail("the motors' logs are set but has_elastic is false");
  }
  if (const std::string problem = observer_problem(s); !problem.empty()) fail(problem);
  // kernel-drive: the drive's parameters and its log; no other stage around the law
  if (s.has_drive) {
    for (const Vec *x : {&s.drive_volt_per_torque, &s.drive_back_emf})
      size("a voltage drive's parameter", x->size(), s.nv);
    if (s.drive_request == nullptr) fail("has_drive needs the torque request's log (set_drive_log)");
    if (s.has_torque_loop) fail("has_drive and has_torque_loop: one stage after the law");
  } else if (s.drive_request != nullptr) {
    fail("the torque request's log is set but has_drive is false");
  }
  // kernel-torque-loop: the loop's gains, its feedforward table and logs, the sensor's B_m
  if (s.has_torque_loop) {
    size("torque_sensor_damping", s.torque_sensor_damping.size(), s.nv);
    for (const Vec *x : {&s.torque_gain, &s.torque_derivative, &s.torque_spring})
      size("a torque loop's gain", x->size(), s.nv);
    if (s.has_torque_feedforward != (s.torque_feedforward != nullptr))
      fail("has_torque_feedforward needs its table (set_torque_feedforward), and only then");
  } else if (s.has_torque_feedforward || s.torque_feedforward != nullptr ||
             s.torque_desired != nullptr) {
    fail("a torque loop's table or logs are set but has_torque_loop is false");
  }
  if (const std::string problem = contact_problem(s); !problem.empty()) fail(problem);
  // kernel-hold: Slotine–Li's correction, on its law only
  if (s.hold_correction && (s.law != LAW_ADAPTIVE || s.task_law != TASK_NONE))
    fail("hold_correction is Slotine-Li's (law must be 2, with no task law)");
  if (s.command_delay < 0) fail("command_delay must be >= 0");
  if (s.command_delay > 0 && s.tau == nullptr)
    fail("a delayed command needs the log of the applied torque (set_logs' tau)");
  if (!s.sensing) {
    if (s.position_noise != nullptr || s.velocity_noise != nullptr || s.quantise ||
        s.has_position_bias || s.has_velocity_bias || s.measurement_delay != 0 ||
        s.has_torque_reading || s.torque_noise != nullptr)
      fail("a sensor is set but sensing is false");
    return;
  }
  if (s.has_torque_reading) {
    if (s.torque_measured == nullptr) fail("the torque reading needs its log (set_measured_logs)");
    size("torque_bias", s.torque_bias.size(), s.nv);
    size("torque_sensor_damping", s.torque_sensor_damping.size(), s.nv);  // (kernel-torque-loop)
  } else if (s.torque_noise != nullptr) {
    fail("torque noise is set but has_torque_reading is false");
  }
  if (s.q_measured == nullptr || s.v_measured == nullptr)
    fail("sensing needs the measured logs (set_measured_logs)");
  if (s.measurement_delay < 0) fail("measurement_delay must be >= 0");
  if (s.quantise) size("resolution", s.resolution.size(), s.nq);
  if (s.has_position_bias) size("position_bias", s.position_bias.size(), s.nq);
  if (s.has_velocity_bias) size("velocity_bias", s.velocity_bias.size(), s.nv);
  if (s.velocity == VELOCITY_ESTIMATED) {
    if (s.nq != s.nv) fail("a velocity estimator needs nq == nv");
    if (s.estimator == ESTIMATOR_LOW_PASS || s.estimator == ESTIMATOR_ALPHA_BETA)
      size("estimator_gain", s.estimator_gain.size(), s.nv);
    if (s.estimator == ESTIMATOR_ALPHA_BETA) size("estimator_rate", s.estimator_rate.size(), s.nv);
    else if (s.estimator != ESTIMATOR_BACKWARD && s.estimator != ESTIMATOR_LOW_PASS)
      fail("unknown estimator kind");
  } else if (s.velocity != VELOCITY_MEASURED) {
    fail("unknown velocity kind");
  }
}

/// The steps of a reference loop's arrays on ``m`` (each (steps, nq or nv)), or a ValueError.
size_t loop_arrays(const Model &m, const Input &q_ref, const Input &v_ref, const Input &a_ref,
                   const Vec &q0, const Output &q_log, const Output &v_log,
                   const Output &tau_log) {
  const size_t steps = q_ref.shape(0);
  const size_t nq = static_cast<size_t>(model_nq(m)), nv = static_cast<size_t>(model_nv(m));
  check_shape("q_ref", q_ref.ndim(), q_ref.shape_ptr(), steps, nq);
  check_shape("v_ref", v_ref.ndim(), v_ref.shape_ptr(), steps, nv);
  check_shape("a_ref", a_ref.ndim(), a_ref.shape_ptr(), steps, nv);
  check_shape("q_log", q_log.ndim(), q_log.shape_ptr(), steps, nq);
  check_shape("v_log", v_log.ndim(), v_log.shape_ptr(), steps, nv);
  check_shape("tau_log", tau_log.ndim(), tau_log.shape_ptr(), steps, nv);
  if (q0.size() != model_nq(m)) throw nb::value_error("q0: expected (nq,)");
  if (nq != nv) throw nb::value_error("a reference loop needs Euclidean joints (nq == nv)");
  return steps;
}

void run(const std::vector<PyScenario *> &scenarios, int until, int threads,
         nb::object progress, int poll_every) {
  for (PyScenario *s : scenarios) validate(*s);
  std::vector<Scenario *> plain(scenarios.begin(), scenarios.end());
  // the calling thread takes the GIL back now and then: for Ctrl-C (the interpreter's signal
  // handlers), and for ``progress(fraction)``; an exception from either stops the run
  bool raised = false;
  Poll poll = [&](double fraction) {
    nb::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) {
      raised = true;
      return false;
    }
    if (!progress.is_none()) {
      try {
        progress(fraction);
      } catch (nb::python_error &error) {
        error.restore();
        raised = true;
        return false;
      }
    }
    return true;
  };
  {
    nb::gil_scoped_release release;
    run_scenarios(plain, until, threads, poll, poll_every);
  }
  if (raised) throw nb::python_error();
}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "ctkit's compiled closed loop (see ctkit.sim.compiled)";
  m.attr("PINOCCHIO_VERSION") = CTKIT_PINOCCHIO_VERSION;
  // the Scenario fields ctkit.sim.compiled sets: raised when one is added (2: Coulomb friction,
  // 3: sensing and delay)
  m.attr("INTERFACE") = 6;
  m.attr("RUNNING") = static_cast<int>(RUNNING);
  m.attr("COMPLETED") = static_cast<int>(COMPLETED);
  m.attr("DIVERGED") = static_cast<int>(DIVERGED);
  m.attr("FAILED") = static_cast<int>(FAILED);
  m.attr("NONFINITE") = static_cast<int>(NONFINITE);

  nb::class_<PyScenario> scenario(m, "Scenario");
  scenario.def(nb::init<>());
  // the plain fields, read-write, as kernel.hpp's list declares them
#define CTKIT_BIND_FIELD(type, name, init, doc) scenario.def_rw(#name, &PyScenario::name, doc);
  CTKIT_SCENARIO_FIELDS(CTKIT_BIND_FIELD)
#undef CTKIT_BIND_FIELD
  scenario
      .def_ro("count", &PyScenario::count)
      .def_ro("status", &PyScenario::status)
      .def_ro("stop_time", &PyScenario::stop_time)
      .def_ro("error", &PyScenario::error)
      .def_prop_ro(
          "integral_state",
          [](const PyScenario &s) { return integral_state(s); },
          "The integrator ε where the loop stands (after the last advance) [rad·s].")
      .def_prop_ro(
          "adaptive_state",
          [](const PyScenario &s) { return adaptive_state(s); },
          "Slotine-Li's φ̂ where the loop stands (after the last advance).")
      .def_prop_ro(
          "hold_state",
          [](const PyScenario &s) -> nb::object {  // (kernel-hold)
            const HoldState *h = hold_state(s);
            if (h == nullptr) return nb::none();
            nb::object held = nb::none();
            if (h->has_held) held = nb::cast(h->held, nb::rv_policy::copy);
            return nb::make_tuple(h->r_hold, held);
          },
          "Slotine-Li's hold correction where the loop stands: (r_hold, the torque held or "
          "None before the first advance), or None (no correction, or not started).")
      .def_prop_ro(
          "task_integral",
          [](const PyScenario &s) { return task_integral(s); },
          "Hybrid force/motion's ∫ (f_d − f) dt where the loop stands [N s] (0: another law).")
      .def(
          "set_task_log",
          [](PyScenario &s, nb::handle log) {
            s.bound.erase("task log");
            s.task_log = log.is_none() ? nullptr
                                       : output(s, "task log", exact<Output>("task log", log),
                                                log, s.task_log_width);
          },
          nb::arg("log").none(),
          "Where to log the task signals (steps, task_log_width): e, w, sigma_min, lambda and "
          "the law's own, or None.")
      .def(
          "set_models",
          [](PyScenario &s, nb::handle plant, nb::handle control) {
            s.plant = model(s, "plant", plant);
            s.control = control.is_none() ? nullptr : model(s, "control", control);
          },
          nb::arg("plant"), nb::arg("control").none())
      .def(
          "set_sliding",
          [](PyScenario &s, const Input &lam, const Input &k) {
            s.lam = gain(lam, s.nv, "lam");
            s.switch_gain = gain(k, s.nv, "k");
          },
          nb::arg("lam"), nb::arg("k"),
          "Sliding mode's Λ [1/s] and K [N m], each (nv,) diagonal or (nv, nv).")
      .def(
          "set_adaptive",
          [](PyScenario &s, const Input &lam, const Input &kv, const Input &gamma) {
            s.lam = gain(lam, s.nv, "lam");
            s.kv = gain(kv, s.nv, "kv");
            s.gamma = gain(gamma, s.parameters, "gamma");
          },
          nb::arg("lam"), nb::arg("kv"), nb::arg("gamma"),
          "Slotine-Li's Λ [1/s] and K_v [N m s/rad] ((nv,) or (nv, nv)) and Γ ((p,) or (p, p); "
          "set parameters first).")
      .def(
          "set_adaptive_log",
          [](PyScenario &s, nb::handle phi) {
            s.phi_log =
                output(s, "phi_hat", exact<Output>("phi_hat", phi), phi, s.parameters);
          },
          nb::arg("phi_hat"), "Where to log φ̂ at the samples, (steps, parameters).")
      .def(
          "set_gravcomp_model",
          [](PyScenario &s, nb::handle gravcomp) {
            s.gravcomp = gravcomp.is_none() ? nullptr : model(s, "gravcomp", gravcomp);
          },
          nb::arg("gravcomp").none(),
          "The gravity-compensation model (GravityCompensation's), or None.")
      .def(
          "set_motor_log",
          [](PyScenario &s, nb::handle current) {
            s.bound.erase("motor current");
            s.motor_current =
                current.is_none()
                    ? nullptr
                    : output(s, "motor current", exact<Output>("motor current", current), current,
                             s.nv);
          },
          nb::arg("current").none(),
          "Where to log the full DC motors' currents (steps, nv) [A], or None.")
      .def(
          "set_elastic_logs",
          [](PyScenario &s, nb::handle position, nb::handle velocity) {
            s.bound.erase("motor position");
            s.bound.erase("motor velocity");
            s.motor_position =
                position.is_none()
                    ? nullptr
                    : output(s, "motor position", exact<Output>("motor position", position),
                             position, s.nv);
            s.motor_velocity =
                velocity.is_none()
                    ? nullptr
                    : output(s, "motor velocity", exact<Output>("motor velocity", velocity),
                             velocity, s.nv);
          },
          nb::arg("position").none(), nb::arg("velocity").none(),
          "Where to log the elastic joints' motor angles and velocities (steps, nv) each, or "
          "None.")
      .def_prop_ro(
          "observer_state",
          [](const PyScenario &s) -> nb::object {
            const ObserverState *o = observer_state(s);
            if (o == nullptr) return nb::none();
            return nb::make_tuple(o->v_calc, o->a_cmd, o->integral, o->residual, o->q, o->v,
                                  o->estimate);
          },
          "The observer's (q̇_calc, q̈_calc, ∫, r, q~, q̇~, τ̂) where the loop stands, or None.")
      .def(
          "set_observer_model",
          [](PyScenario &s, nb::handle observer) {
            s.observer_model = observer.is_none() ? nullptr : model(s, "observer", observer);
          },
          nb::arg("observer").none(), "The momentum observer's model (a pinocchio.Model), or None.")
      .def(
          "set_observer_log",
          [](PyScenario &s, nb::handle log) {
            s.bound.erase("observer");
            s.observer_log = log.is_none()
                                 ? nullptr
                                 : output(s, "observer", exact<Output>("observer", log), log, s.nv);
          },
          nb::arg("log").none(), "Where to log the observer's estimate (steps, nv) [N m], or None.")
      .def(
          "set_gains",
          [](PyScenario &s, const Input &kp, const Input &kd, const Input &ki,
             const std::vector<bool> &clamp) {
            s.kp = gain(kp, s.nv, "kp");
            s.kd = gain(kd, s.nv, "kd");
            s.ki = gain(ki, s.nv, "ki");
            if (clamp.size() != static_cast<size_t>(s.nv))
              throw nb::value_error("clamp: expected one flag per joint");
            s.clamp.resize(s.nv);
            for (int i = 0; i < s.nv; ++i) s.clamp[i] = clamp[i];
          },
          nb::arg("kp"), nb::arg("kd"), nb::arg("ki"), nb::arg("clamp"))
      .def(
          "set_torque_feedforward",
          [](PyScenario &s, nb::handle table) {
            s.bound.erase("torque feedforward");
            s.torque_feedforward =
                table.is_none()
                    ? nullptr
                    : input(s, "torque feedforward", exact<Input>("torque feedforward", table),
                            table, s.nv);
          },
          nb::arg("table").none(),
          "The torque loop's feedforward at the samples (steps, nv) [N m], or None.")
      .def(
          "set_torque_loop_logs",
          [](PyScenario &s, nb::handle desired, nb::handle measured, nb::handle rate) {
            for (const char *name : {"desired torque", "torque read", "torque rate"})
              s.bound.erase(name);
            if (desired.is_none() || measured.is_none() || rate.is_none()) {
              if (!(desired.is_none() && measured.is_none() && rate.is_none()))
                throw nb::value_error("set_torque_loop_logs: give all three logs or none");
              s.torque_desired = s.torque_read = s.torque_rate = nullptr;
              return;
            }
            s.torque_desired = output(s, "desired torque",
                                      exact<Output>("desired torque", desired), desired, s.nv);
            s.torque_read =
                output(s, "torque read", exact<Output>("torque read", measured), measured, s.nv);
            s.torque_rate =
                output(s, "torque rate", exact<Output>("torque rate", rate), rate, s.nv);
          },
          nb::arg("desired").none(), nb::arg("measured").none(), nb::arg("rate").none(),
          "Where to log the torque loop's tau_d, tau_s as read and K (w - v~), (steps, nv) "
          "each, or None.")
      .def(
          "set_drive_log",
          [](PyScenario &s, nb::handle request) {
            s.bound.erase("torque request");
            s.drive_request =
                request.is_none()
                    ? nullptr
                    : output(s, "torque request", exact<Output>("torque request", request),
                             request, s.nv);
          },
          nb::arg("request").none(),
          "Where to log the voltage drive's torque request tau_cmd (steps, nv) [N m], or None.")
      .def(
          "set_reference",
          [](PyScenario &s, nb::handle q, nb::handle v, nb::handle a) {
            s.q_ref = input(s, "q_ref", exact<Input>("q_ref", q), q, s.nq);
            s.v_ref = input(s, "v_ref", exact<Input>("v_ref", v), v, s.nv);
            s.a_ref = input(s, "a_ref", exact<Input>("a_ref", a), a, s.nv);
          },
          nb::arg("q_ref"), nb::arg("v_ref"), nb::arg("a_ref"))
      .def(
          "set_nonlinear_table",
          [](PyScenario &s, nb::handle table) {
            s.nonlinear_table = input(s, "nonlinear table", exact<Input>("nonlinear table", table), table, s.nv);
          },
          nb::arg("table"))
      .def(
          "set_contact_logs",
          [](PyScenario &s, nb::handle force, nb::handle penetration, nb::handle torque,
             nb::handle measured) {
            static const int three = 3, one = 1;
            for (const char *name :
                 {"contact force", "penetration", "contact torque", "force measured"})
              s.bound.erase(name);
            s.contact_force = s.contact_penetration = s.contact_torque_log = s.force_measured =
                nullptr;
            if (force.is_none()) return;
            s.contact_force =
                output(s, "contact force", exact<Output>("contact force", force), force, three);
            s.contact_penetration = output(
                s, "penetration", exact<Output>("penetration", penetration), penetration, one);
            s.contact_torque_log = output(
                s, "contact torque", exact<Output>("contact torque", torque), torque, s.nv);
            if (!measured.is_none())
              s.force_measured = output(
                  s, "force measured", exact<Output>("force measured", measured), measured, three);
          },
          nb::arg("force").none(), nb::arg("penetration").none(), nb::arg("torque").none(),
          nb::arg("measured").none() = nb::none(),
          "Where to log the contact's F (steps, 3) [N], δ (steps, 1) [m] and J_pᵀ F (steps, nv) "
          "[N m], and the force sensor's reading (steps, 3) [N] or None; None for no contact.")
      .def(
          "set_direct_force",
          [](PyScenario &s, const Input &kf, const Input &ki, const Input &kh, const Input &dh,
             const Input &kv) {
            s.force_kp = gain(kf, 3, "force_kp");
            s.force_ki = gain(ki, 3, "force_ki");
            s.hold_stiffness = gain(kh, 3, "hold_stiffness");
            s.hold_damping = gain(dh, 3, "hold_damping");
            s.joint_damping = gain(kv, s.nv, "damping");
          },
          nb::arg("force_kp"), nb::arg("force_ki"), nb::arg("hold_stiffness"),
          nb::arg("hold_damping"), nb::arg("damping"),
          "DirectForceControl's K_F, K_I, K_h, D_h ((3,) or (3, 3)) and K_v ((nv,) or (nv, nv)).")
      .def(
          "set_impedance",
          [](PyScenario &s, const Input &k, const Input &d) {
            s.impedance_stiffness = gain(k, s.nv, "stiffness");
            s.impedance_damping = gain(d, s.nv, "damping");
          },
          nb::arg("stiffness"), nb::arg("damping"),
          "JointImpedance's K_d and D_d ((nv,) or (nv, nv)).")
      .def(
          "set_force_law_logs",
          [](PyScenario &s, nb::handle applied, nb::handle error, nb::handle integral,
             nb::handle command, nb::handle external) {
            static const int three = 3;
            const char *names[] = {"applied force", "force error", "force integral",
                                   "force command"};
            nb::handle arrays[] = {applied, error, integral, command};
            double **slots[] = {&s.applied_force, &s.force_error, &s.force_integral,
                                &s.force_command};
            for (int i = 0; i < 4; ++i) {
              s.bound.erase(names[i]);
              *slots[i] = arrays[i].is_none()
                              ? nullptr
                              : output(s, names[i], exact<Output>(names[i], arrays[i]),
                                       arrays[i], three);
            }
            s.bound.erase("external torque");
            s.external_torque =
                external.is_none()
                    ? nullptr
                    : output(s, "external torque", exact<Output>("external torque", external),
                             external, s.nv);
          },
          nb::arg("applied").none(), nb::arg("error").none() = nb::none(),
          nb::arg("integral").none() = nb::none(), nb::arg("command").none() = nb::none(),
          nb::arg("external").none() = nb::none(),
          "Where to log DirectForceControl's F, e, ξ and F_c (steps, 3) each, or "
          "JointImpedance's τ_ext (steps, nv); None each for none.")
      .def_prop_ro(
          "force_state",
          [](const PyScenario &s) {
            return force_integral_state(s);
          },
          "DirectForceControl's ξ where the loop stands (after its last advance), (3,).")
      .def(
          "set_force_noise",
          [](PyScenario &s, nb::handle noise) {
            static const int three = 3;
            s.bound.erase("force noise");
            s.force_noise = noise.is_none()
                                ? nullptr
                                : input(s, "force noise", exact<Input>("force noise", noise),
                                        noise, three);
          },
          nb::arg("noise").none(), "The force sensor's noise w_F drawn up front (steps, 3) [N], or None.")
      .def(
          "set_noise",
          [](PyScenario &s, nb::handle position, nb::handle velocity, nb::handle torque) {
            s.bound.erase("position noise");
            s.bound.erase("velocity noise");
            s.bound.erase("torque noise");
            s.torque_noise = torque.is_none()
                                 ? nullptr
                                 : input(s, "torque noise", exact<Input>("torque noise", torque),
                                         torque, s.nv);
            s.position_noise =
                position.is_none()
                    ? nullptr
                    : input(s, "position noise", exact<Input>("position noise", position),
                            position, s.nq);
            s.velocity_noise =
                velocity.is_none()
                    ? nullptr
                    : input(s, "velocity noise", exact<Input>("velocity noise", velocity),
                            velocity, s.nv);
          },
          nb::arg("position").none(), nb::arg("velocity").none(),
          nb::arg("torque").none() = nb::none(),
          "The measurement noise drawn up front, w_q (steps, nq), w_v and w_tau (steps, nv), or "
          "None each.")
      .def(
          "set_measured_logs",
          [](PyScenario &s, nb::handle q, nb::handle v, nb::handle torque) {
            s.q_measured = output(s, "q_measured", exact<Output>("q_measured", q), q, s.nq);
            s.v_measured = output(s, "v_measured", exact<Output>("v_measured", v), v, s.nv);
            s.bound.erase("torque_measured");
            s.torque_measured =
                torque.is_none() ? nullptr
                                 : output(s, "torque_measured",
                                          exact<Output>("torque_measured", torque), torque, s.nv);
          },
          nb::arg("q_measured"), nb::arg("v_measured"), nb::arg("torque").none() = nb::none(),
          "Where to log what the controller saw, q~ (steps, nq) and v~ (steps, nv), and the joint "
          "torque sensors' reading (steps, nv) or None.")
      .def(
          "set_logs",
          [](PyScenario &s, nb::handle q, nb::handle v, nb::handle error, nb::handle tau_cmd,
             nb::handle tau, nb::handle integral, nb::handle a_cmd) {
            const int &nq = s.nq, &nv = s.nv;
            s.q_log = output(s, "q", exact<Output>("q", q), q, nq);
            s.v_log = output(s, "v", exact<Output>("v", v), v, nv);
            s.error_log = output(s, "error", exact<Output>("error", error), error, nv);
            s.tau_cmd = output(s, "tau_cmd", exact<Output>("tau_cmd", tau_cmd), tau_cmd, nv);
            s.bound.erase("tau");
            s.tau = tau.is_none() ? nullptr : output(s, "tau", exact<Output>("tau", tau), tau, nv);
            s.integral = output(s, "integral", exact<Output>("integral", integral), integral, nv);
            s.a_cmd = output(s, "a_cmd", exact<Output>("a_cmd", a_cmd), a_cmd, nv);
          },
          nb::arg("q"), nb::arg("v"), nb::arg("error"), nb::arg("tau_cmd"), nb::arg("tau").none(),
          nb::arg("integral"), nb::arg("a_cmd"),
          "Where to log, (steps, n) arrays each; tau None when nothing saturates.");

  m.def("run", &run, nb::arg("scenarios"), nb::arg("until"), nb::arg("threads"),
        nb::arg("progress").none() = nb::none(), nb::arg("poll_every") = 256,
        "Run the scenarios until `until` samples are logged (each stops earlier if it ends), on "
        "`threads` threads; `progress(fraction)` is called now and then, and Ctrl-C stops the "
        "run (every `poll_every` samples of the calling thread).");

  m.def(
      "reference_loop",
      [](nb::handle model_object, bool rk4, double dt, const Input &q_ref, const Input &v_ref,
         const Input &a_ref, const Vec &q0, double kp, double kd, Output q_log, Output v_log,
         Output tau_log) {
        PyScenario holder;
        const Model *m = model(holder, "model", model_object);
        const size_t steps = loop_arrays(*m, q_ref, v_ref, a_ref, q0, q_log, v_log, tau_log);
        nb::gil_scoped_release release;
        reference_loop(*m, rk4, static_cast<int>(steps), dt, q_ref.data(), v_ref.data(),
                       a_ref.data(), q0, kp, kd, q_log.data(), v_log.data(), tau_log.data());
      },
      nb::arg("model"), nb::arg("rk4"), nb::arg("dt"), nb::arg("q_ref").noconvert(),
      nb::arg("v_ref").noconvert(), nb::arg("a_ref").noconvert(), nb::arg("q0"), nb::arg("kp"),
      nb::arg("kd"), nb::arg("q_log").noconvert(), nb::arg("v_log").noconvert(),
      nb::arg("tau_log").noconvert(),
      "The minimal C++ computed-torque loop (Euclidean joints), logging q, v and tau.");

  m.def(
      "sliding_reference_loop",
      [](nb::handle model_object, bool rk4, double dt, const Input &q_ref, const Input &v_ref,
         const Input &a_ref, const Vec &q0, double lam, double k, double width, Output q_log,
         Output v_log, Output tau_log) {
        PyScenario holder;
        const Model *m = model(holder, "model", model_object);
        const size_t steps = loop_arrays(*m, q_ref, v_ref, a_ref, q0, q_log, v_log, tau_log);
        if (!(width > 0.0)) throw nb::value_error("width: expected > 0");
        nb::gil_scoped_release release;
        sliding_reference_loop(*m, rk4, static_cast<int>(steps), dt, q_ref.data(), v_ref.data(),
                               a_ref.data(), q0, lam, k, width, q_log.data(), v_log.data(),
                               tau_log.data());
      },
      nb::arg("model"), nb::arg("rk4"), nb::arg("dt"), nb::arg("q_ref").noconvert(),
      nb::arg("v_ref").noconvert(), nb::arg("a_ref").noconvert(), nb::arg("q0"), nb::arg("lam"),
      nb::arg("k"), nb::arg("width"), nb::arg("q_log").noconvert(),
      nb::arg("v_log").noconvert(), nb::arg("tau_log").noconvert(),
      "The minimal C++ sliding-mode loop (exact model, tanh(s / width)), logging q, v and tau.");

  m.def(
      "adaptive_reference_loop",
      [](nb::handle model_object, bool rk4, double dt, const Input &q_ref, const Input &v_ref,
         const Input &a_ref, const Vec &q0, double lam, double kv, double gamma, const Mat &basis,
         const Vec &phi0, Output q_log, Output v_log, Output tau_log) {
        PyScenario holder;
        const Model *m = model(holder, "model", model_object);
        const size_t steps = loop_arrays(*m, q_ref, v_ref, a_ref, q0, q_log, v_log, tau_log);
        if (basis.rows() != 10 * (model_njoints(*m) - 1) || basis.cols() != phi0.size())
          throw nb::value_error("basis: expected (10 (njoints - 1), phi0.size)");
        nb::gil_scoped_release release;
        adaptive_reference_loop(*m, rk4, static_cast<int>(steps), dt, q_ref.data(), v_ref.data(),
                                a_ref.data(), q0, lam, kv, gamma, basis, phi0, q_log.data(),
                                v_log.data(), tau_log.data());
      },
      nb::arg("model"), nb::arg("rk4"), nb::arg("dt"), nb::arg("q_ref").noconvert(),
      nb::arg("v_ref").noconvert(), nb::arg("a_ref").noconvert(), nb::arg("q0"), nb::arg("lam"),
      nb::arg("kv"), nb::arg("gamma"), nb::arg("basis"), nb::arg("phi0"),
      nb::arg("q_log").noconvert(), nb::arg("v_log").noconvert(), nb::arg("tau_log").noconvert(),
      "The minimal C++ Slotine-Li loop (pi = basis phi), logging q, v and tau.");

  m.def(
      "cartesian_reference_loop",
      [](nb::handle model_object, bool rk4, double dt, int frame, bool pose,
         const Input &position, const Input &rotation, const Input &velocity,
         const Input &acceleration, const Vec &q0, double kp, double kd, double posture_kp,
         double posture_kd, const Vec &posture, double threshold, double max_damping,
         Output q_log, Output v_log, Output tau_log) {
        PyScenario holder;
        const Model *m = model(holder, "model", model_object);
        const size_t steps = position.ndim() == 2 ? position.shape(0) : 0;
        const size_t nq = static_cast<size_t>(model_nq(*m)), nv = static_cast<size_t>(model_nv(*m));
        check_shape("position", position.ndim(), position.shape_ptr(), steps, 3);
        check_shape("rotation", rotation.ndim(), rotation.shape_ptr(), steps, 9);
        check_shape("velocity", velocity.ndim(), velocity.shape_ptr(), steps, 6);
        check_shape("acceleration", acceleration.ndim(), acceleration.shape_ptr(), steps, 6);
        check_shape("q_log", q_log.ndim(), q_log.shape_ptr(), steps, nq);
        check_shape("v_log", v_log.ndim(), v_log.shape_ptr(), steps, nv);
        check_shape("tau_log", tau_log.ndim(), tau_log.shape_ptr(), steps, nv);
        if (steps < 1) throw nb::value_error("position: expected at least one sample");
        if (nq != nv) throw nb::value_error("a reference loop needs Euclidean joints (nq == nv)");
        if (q0.size() != model_nq(*m)) throw nb::value_error("q0: expected (nq,)");
        if (posture.size() != model_nq(*m)) throw nb::value_error("posture: expected (nq,)");
        if (frame < 0 || frame >= static_cast<int>(m->frames.size()))
          throw nb::value_error("frame: not a frame index of the model");
        if (!(threshold > 0.0)) throw nb::value_error("threshold: expected > 0");
        if (static_cast<int>(nv) < (pose ? 6 : 3))
          throw nb::value_error("the task has more rows than the model has joints");
        nb::gil_scoped_release release;
        cartesian_reference_loop(*m, rk4, static_cast<int>(steps), dt, frame, pose,
                                 position.data(), rotation.data(), velocity.data(),
                                 acceleration.data(), q0, kp, kd, posture_kp, posture_kd, posture,
                                 threshold, max_damping, q_log.data(), v_log.data(),
                                 tau_log.data());
      },
      nb::arg("model"), nb::arg("rk4"), nb::arg("dt"), nb::arg("frame"), nb::arg("pose"),
      nb::arg("position").noconvert(), nb::arg("rotation").noconvert(),
      nb::arg("velocity").noconvert(), nb::arg("acceleration").noconvert(), nb::arg("q0"),
      nb::arg("kp"), nb::arg("kd"), nb::arg("posture_kp"), nb::arg("posture_kd"),
      nb::arg("posture"), nb::arg("threshold"), nb::arg("max_damping"),
      nb::arg("q_log").noconvert(), nb::arg("v_log").noconvert(), nb::arg("tau_log").noconvert(),
      "The minimal C++ Cartesian computed-torque loop (exact model, damped least squares, "
      "null-space posture), logging q, v and tau.");

  m.def(
      "model_sizes",
      [](nb::handle model_object) {
        PyScenario holder;
        const Model *m = model(holder, "model", model_object);
        return std::make_pair(model_nq(*m), model_nv(*m));
      },
      nb::arg("model"), "(nq, nv) of a pinocchio.Model as the kernel reads it.");

  m.def(
      "dynamics_floor",
      [](nb::handle model_object, const Vec &q, int calls, int repeats) {
        PyScenario holder;
        const Model *m = model(holder, "model", model_object);
        if (q.size() != model_nq(*m)) throw nb::value_error("q: expected (nq,)");
        nb::gil_scoped_release release;
        return dynamics_floor(*m, q, calls, repeats);
      },
      nb::arg("model"), nb::arg("q"), nb::arg("calls") = 2000, nb::arg("repeats") = 7,
      "Seconds per ABA + RNEA pair on the model (median of the rounds).");

  // kernel-bench: the dynamics floor of one law's step (reference.cpp's law_floor)
  m.def(
      "law_floor",
      [](nb::handle model_object, const Vec &q, const std::vector<std::string> &calls, int frame,
         int count, int repeats, bool cpu) {
        PyScenario holder;
        const Model *m = model(holder, "model", model_object);
        if (q.size() != model_nq(*m)) throw nb::value_error("q: expected (nq,)");
        nb::gil_scoped_release release;
        return law_floor(*m, q, calls, frame, count, repeats, cpu);
      },
      nb::arg("model"), nb::arg("q"), nb::arg("calls"), nb::arg("frame"),
      nb::arg("count") = 2000, nb::arg("repeats") = 7, nb::arg("cpu") = false,
      "Seconds per sequence of the named Pinocchio calls on the model (median of the rounds; "
      "the thread's CPU time with cpu=True).");
}
