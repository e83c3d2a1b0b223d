# ctkit's compiled closed loop (see README.md next to this file).
#
# Built against the Pinocchio that the `pin` wheel installed into the running Python's
# environment (cmeel prefix): its headers, its CMake config, and its precompiled template
# instantiations (libpinocchio_default, PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION), so that the
# extension instantiates none of the algorithms itself. Four small translation units compile in
# parallel.
cmake_minimum_required(VERSION 3.18...3.31)
project(ctkit_kernel LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
# -O2, and no -march=native: Eigen's alignment must be the wheel's (an ABI matter), and no
# floating-point contraction, so that the kernel's arithmetic rounds as numpy's does
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
add_compile_options(-ffp-contract=off)

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

# the cmeel prefix of the pin wheel (and of cmeel-eigen)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE CMEEL_PREFIX RESULT_VARIABLE cmeel_status)
if(NOT cmeel_status EQUAL 0 OR NOT CMEEL_PREFIX)
  message(FATAL_ERROR "ctkit-kernel: no cmeel prefix (is the pin wheel installed?)")
endif()
list(PREPEND CMAKE_PREFIX_PATH "${CMEEL_PREFIX}")
find_package(pinocchio REQUIRED CONFIG)
# Boost.Python, only to read the pinocchio.Model a Python object wraps (model_handle.cpp): the
# library the wheel's bindings use, for this Python (its headers come with Pinocchio's)
find_library(BOOST_PYTHON_LIBRARY
  NAMES "boost_python${Python_VERSION_MAJOR}${Python_VERSION_MINOR}"
  PATHS "${CMEEL_PREFIX}/lib" NO_DEFAULT_PATH REQUIRED)

nanobind_add_module(_core NB_STATIC NOMINSIZE
  src/bindings.cpp src/loop.cpp src/reference.cpp src/model_handle.cpp src/observers.cpp
  src/torque_loop.cpp src/contact.cpp src/force_law.cpp src/task.cpp src/drive.cpp
  src/hold.cpp)
target_link_libraries(_core PRIVATE pinocchio::pinocchio_default "${BOOST_PYTHON_LIBRARY}")
# Eigen's alignment as the wheel's (16 bytes, its SSE2/NEON build): fixed-size members of
# pinocchio::Model and Data must lie where libpinocchio_default expects them, even if CXXFLAGS
# carries an -march that would raise it
target_compile_definitions(_core PRIVATE
  CTKIT_PINOCCHIO_VERSION="${pinocchio_VERSION}"
  EIGEN_MAX_ALIGN_BYTES=16 EIGEN_MAX_STATIC_ALIGN_BYTES=16)
# the libraries are found where the pin wheel put them, next to this package in site-packages
set_target_properties(_core PROPERTIES
  INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib"
  BUILD_WITH_INSTALL_RPATH ON)
install(TARGETS _core LIBRARY DESTINATION ctkit_kernel)
