// The pinocchio::Model behind a pinocchio.Model Python object, through Boost.Python's registry.
//
// Pinocchio's Python bindings are Boost.Python; the wrapped object holds the very C++ model the
// Python side computes with (the plant's), so the kernel reads that one: no copy, no second parse
// of the robot file. This is the lookup boost::python::extract<Model&> makes (and Pinocchio's own
// pybind11 helper, pinocchio/bindings/python/pybind11.hpp, uses), written with the converter
// registry's two calls so that only its light headers are needed. Kept in its own translation
// unit: Boost.Python is needed nowhere else.
#include <pinocchio/multibody/model.hpp>

#include <Python.h>
#include <boost/python/converter/from_python.hpp>
#include <boost/python/converter/registry.hpp>
#include <boost/python/type_id.hpp>

#include "kernel.hpp"

namespace ctkit_kernel {

const Model *model_from_python(void *object) {
  namespace converter = boost::python::converter;
  PyObject *source = static_cast<PyObject *>(object);
  const converter::registration *registration =
      converter::registry::query(boost::python::type_id<Model>());
  if (registration == nullptr) return nullptr;  // (pinocchio is not imported)
  // the lvalue converters only: a wrapped Model instance, never a temporary
  void *found = converter::get_lvalue_from_python(source, *registration);
  if (found == nullptr) PyErr_Clear();
  return static_cast<const Model *>(found);
}

int model_nq(const Model &model) { return model.nq; }
int model_nv(const Model &model) { return model.nv; }
int model_njoints(const Model &model) { return model.njoints; }

std::vector<std::pair<int, int>> single_coordinates(const Model &model) {
  std::vector<std::pair<int, int>> out;
  for (size_t j = 1; j < model.joints.size(); ++j)
    if (model.joints[j].nq() == 1 && model.joints[j].nv() == 1)
      out.emplace_back(model.joints[j].idx_q(), model.joints[j].idx_v());
  return out;
}

}  // namespace ctkit_kernel
