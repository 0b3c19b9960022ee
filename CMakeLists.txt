# Builds kickverify.ocp._bridge: Pinocchio's templated algorithms run with casadi::SX scalars,
# compiled against the exact `pin` and `casadi` wheels of the build environment (see
# pyproject.toml [build-system]). Everything else in the package is pure Python and is shipped
# by scikit-build-core's wheel.packages.
#
# Where the pieces come from (located through the build environment's Python, never the system):
#   Pinocchio, Boost headers+libs  <site-packages>/cmeel.prefix          (wheels pin, cmeel-boost)
#   Eigen headers                  <site-packages>/cmeel.prefix/include/eigen3   (cmeel-eigen)
#   CasADi headers + libcasadi     <dir of casadi/__init__.py>           (wheel casadi)
#   pybind11                       `python -m pybind11 --cmakedir`      (wheel pybind11)
# Each can be overridden with -DKICKVERIFY_CMEEL_PREFIX=... / -DKICKVERIFY_CASADI_DIR=...
cmake_minimum_required(VERSION 3.21...3.31)
project(kickverify_bridge LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# Optimisation of the bridge itself. Evaluating a casadi.Function runs inside libcasadi, so this
# only affects how fast the symbolic graphs are *built*; measured in bench/bench_bridge_build.md.
set(KICKVERIFY_BRIDGE_OPT "-O2" CACHE STRING "Optimisation flags for the bridge sources")

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)

# ---------------------------------------------------------------------------------------------
# Locate the wheels from the build environment's Python (find_spec does not import them).
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c [=[
import importlib.util, os, sys
def pkg_dir(name):
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        return ""
    return os.path.realpath(list(spec.submodule_search_locations)[0])
def has(prefix, *parts):
    return os.path.exists(os.path.join(prefix, "include", *parts))
# Candidates in order: cmeel.prefix beside a site-packages entry of sys.path (pip's isolated
# build environment puts its own first and hides the target environment's site-packages, but
# not the paths that the target's cmeel .pth file added), then the one holding `pinocchio`.
candidates = []
for entry in sys.path:
    if entry and "cmeel.prefix" not in entry:
        candidates.append(os.path.join(entry, "cmeel.prefix"))
pin = pkg_dir("pinocchio")
if pin:  # <prefix>/lib/pythonX.Y/site-packages/pinocchio
    candidates.append(os.path.join(pin, "..", "..", "..", ".."))
candidates = [os.path.realpath(c) for c in candidates if has(c, "pinocchio", "autodiff", "casadi.hpp")]
complete = [c for c in candidates if has(c, "eigen3", "Eigen", "Core")]
cmeel = (complete or candidates or [""])[0]
print("CMEEL=" + cmeel)
print("CASADI=" + pkg_dir("casadi"))
try:
    import pybind11
    print("PYBIND11=" + pybind11.get_cmake_dir())
except Exception:
    print("PYBIND11=")
]=]
  OUTPUT_VARIABLE _kv_locate
  RESULT_VARIABLE _kv_locate_rc
  OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT _kv_locate_rc EQUAL 0)
  message(FATAL_ERROR "kickverify bridge: could not run ${Python_EXECUTABLE} to locate the pin and casadi wheels")
endif()
string(REGEX MATCH "CMEEL=([^\n]*)" _ "${_kv_locate}")
set(_kv_cmeel "${CMAKE_MATCH_1}")
string(REGEX MATCH "CASADI=([^\n]*)" _ "${_kv_locate}")
set(_kv_casadi "${CMAKE_MATCH_1}")
string(REGEX MATCH "PYBIND11=([^\n]*)" _ "${_kv_locate}")
set(_kv_pybind11 "${CMAKE_MATCH_1}")

# Not cached: an isolated build environment lives in a new temporary directory each time, and a
# reused build tree (build/{wheel_tag}) must not keep pointing at a deleted one.
if(NOT KICKVERIFY_CMEEL_PREFIX)
  set(KICKVERIFY_CMEEL_PREFIX "${_kv_cmeel}")
endif()
if(NOT KICKVERIFY_CASADI_DIR)
  set(KICKVERIFY_CASADI_DIR "${_kv_casadi}")
endif()
message(STATUS "kickverify bridge: Python ${Python_EXECUTABLE}")
message(STATUS "kickverify bridge: cmeel prefix ${KICKVERIFY_CMEEL_PREFIX}")
message(STATUS "kickverify bridge: casadi ${KICKVERIFY_CASADI_DIR}")

# ---------------------------------------------------------------------------------------------
# Headers and libraries; every miss stops the build with the piece and the fix.
set(_kv_fix "Install the build requirements of pyproject.toml (pin==4.1.0, casadi==3.8.2, cmeel-eigen==3.4.1, pybind11) into the build environment: `pip install -e .` does so with build isolation.")

find_path(KV_PINOCCHIO_INCLUDE pinocchio/autodiff/casadi.hpp
  PATHS "${KICKVERIFY_CMEEL_PREFIX}/include" NO_DEFAULT_PATH NO_CACHE)
if(NOT KV_PINOCCHIO_INCLUDE)
  message(FATAL_ERROR "kickverify bridge: Pinocchio headers (pinocchio/autodiff/casadi.hpp) not found under '${KICKVERIFY_CMEEL_PREFIX}/include' (wheel `pin`). ${_kv_fix}")
endif()
find_path(KV_BOOST_INCLUDE boost/version.hpp
  PATHS "${KICKVERIFY_CMEEL_PREFIX}/include" NO_DEFAULT_PATH NO_CACHE)
if(NOT KV_BOOST_INCLUDE)
  message(FATAL_ERROR "kickverify bridge: Boost headers (boost/version.hpp) not found under '${KICKVERIFY_CMEEL_PREFIX}/include' (wheel `cmeel-boost`, a dependency of `pin`). ${_kv_fix}")
endif()
find_path(KV_EIGEN_INCLUDE Eigen/Core
  PATHS "${KICKVERIFY_CMEEL_PREFIX}/include/eigen3" NO_DEFAULT_PATH NO_CACHE)
if(NOT KV_EIGEN_INCLUDE)
  message(FATAL_ERROR "kickverify bridge: Eigen headers (eigen3/Eigen/Core) not found under '${KICKVERIFY_CMEEL_PREFIX}/include' (wheel `cmeel-eigen`). ${_kv_fix}")
endif()
find_path(KV_CASADI_INCLUDE casadi/casadi.hpp
  PATHS "${KICKVERIFY_CASADI_DIR}/include" NO_DEFAULT_PATH NO_CACHE)
if(NOT KV_CASADI_INCLUDE)
  message(FATAL_ERROR "kickverify bridge: CasADi C++ headers (casadi/casadi.hpp) not found under '${KICKVERIFY_CASADI_DIR}/include' (wheel `casadi`). ${_kv_fix}")
endif()

find_library(KV_PINOCCHIO_LIB pinocchio_default
  PATHS "${KICKVERIFY_CMEEL_PREFIX}/lib" NO_DEFAULT_PATH NO_CACHE)
find_library(KV_BOOST_SERIALIZATION_LIB boost_serialization
  PATHS "${KICKVERIFY_CMEEL_PREFIX}/lib" NO_DEFAULT_PATH NO_CACHE)
# The casadi wheel ships libcasadi.so and libcasadi.so.<soversion>.
find_library(KV_CASADI_LIB NAMES casadi
  PATHS "${KICKVERIFY_CASADI_DIR}" NO_DEFAULT_PATH NO_CACHE)
foreach(_lib KV_PINOCCHIO_LIB KV_BOOST_SERIALIZATION_LIB KV_CASADI_LIB)
  if(NOT ${_lib})
    message(FATAL_ERROR "kickverify bridge: library ${_lib} (libpinocchio_default / libboost_serialization in '${KICKVERIFY_CMEEL_PREFIX}/lib', libcasadi in '${KICKVERIFY_CASADI_DIR}') not found. ${_kv_fix}")
  endif()
endforeach()

# Versions as the headers say them; recorded in the module and compared at import.
file(STRINGS "${KV_PINOCCHIO_INCLUDE}/pinocchio/config.hpp" _kv_pin_version
  REGEX "define PINOCCHIO_VERSION \"")
file(STRINGS "${KV_CASADI_INCLUDE}/casadi/config.h" _kv_casadi_version
  REGEX "define CASADI_VERSION_STRING \"")
string(REGEX REPLACE ".*\"(.*)\".*" "\\1" _kv_pin_version "${_kv_pin_version}")
string(REGEX REPLACE ".*\"(.*)\".*" "\\1" _kv_casadi_version "${_kv_casadi_version}")
message(STATUS "kickverify bridge: Pinocchio ${_kv_pin_version}, CasADi ${_kv_casadi_version}")

if(NOT _kv_pybind11)
  message(FATAL_ERROR "kickverify bridge: pybind11 not importable by ${Python_EXECUTABLE}. ${_kv_fix}")
endif()
set(pybind11_DIR "${_kv_pybind11}" CACHE PATH "pybind11 CMake package of the build environment" FORCE)
find_package(pybind11 CONFIG REQUIRED)

# ---------------------------------------------------------------------------------------------
# No link-time optimisation (pybind11_add_module's default when this is unset): a casadi.Function
# runs inside libcasadi and the FDDP's time is in libpinocchio_default, so it made nothing faster
# and cost 75 s of the links (bench/bench_bridge_build.md).
set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)
pybind11_add_module(_bridge MODULE
  kickverify/ocp/bridge/module.cpp
  kickverify/ocp/bridge/dynamics.cpp
  kickverify/ocp/bridge/kinematics.cpp)

target_include_directories(_bridge SYSTEM PRIVATE
  "${KV_PINOCCHIO_INCLUDE}" "${KV_EIGEN_INCLUDE}" "${KV_CASADI_INCLUDE}")
target_compile_definitions(_bridge PRIVATE
  # What Pinocchio's own CMake target (pinocchio::pinocchio_headers) requires of its users.
  BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS
  BOOST_MPL_LIMIT_LIST_SIZE=30
  BOOST_MPL_LIMIT_VECTOR_SIZE=30
  BOOST_FUSION_INVOKE_MAX_ARITY=12
  BOOST_FUSION_INVOKE_FUNCTION_OBJECT_MAX_ARITY=12
  BOOST_FUSION_INVOKE_PROCEDURE_MAX_ARITY=12
  # What CasADi's own CMake target (casadi::casadi) requires: libcasadi was built with atomic
  # reference counts, and SharedObjectInternal's layout depends on it.
  CASADI_SNPRINTF=snprintf
  CASADI_WITH_THREADSAFE_SYMBOLICS
  CASADI_WITH_THREAD
  KICKVERIFY_BRIDGE_BUILD_INFO="pinocchio ${_kv_pin_version}, casadi ${_kv_casadi_version}, ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${KICKVERIFY_BRIDGE_OPT}")
# After CMAKE_CXX_FLAGS_RELEASE (-O3), so this wins; no debug info keeps memory and size down.
separate_arguments(_kv_opt UNIX_COMMAND "${KICKVERIFY_BRIDGE_OPT}")
target_compile_options(_bridge PRIVATE ${_kv_opt} -g0)
target_link_libraries(_bridge PRIVATE
  "${KV_PINOCCHIO_LIB}" "${KV_BOOST_SERIALIZATION_LIB}" "${KV_CASADI_LIB}")

# At run time the module sits in <site-packages>/kickverify/ocp/ (normal install and
# scikit-build-core's editable "redirect" install alike), next to cmeel.prefix/ and casadi/.
# The loader imports pinocchio and casadi first, so the libraries are already in the process
# even if an unusual layout defeats these rpaths.
set_target_properties(_bridge PROPERTIES
  INSTALL_RPATH "$ORIGIN/../../cmeel.prefix/lib;$ORIGIN/../../casadi"
  INSTALL_RPATH_USE_LINK_PATH OFF)

install(TARGETS _bridge LIBRARY DESTINATION kickverify/ocp)

# kickverify.ocp._ddp: box-constrained FDDP over Pinocchio's double-precision algorithms and
# analytic derivatives (kickverify/ocp/ddp.py); no CasADi.
pybind11_add_module(_ddp MODULE kickverify/ocp/bridge/ddp.cpp)
target_include_directories(_ddp SYSTEM PRIVATE "${KV_PINOCCHIO_INCLUDE}" "${KV_EIGEN_INCLUDE}")
target_compile_definitions(_ddp PRIVATE
  # Pinocchio's algorithms for double (context::Scalar) are declared extern: the calls link to the
  # instantiations inside libpinocchio_default instead of being compiled here again.
  PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
  BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS
  BOOST_MPL_LIMIT_LIST_SIZE=30
  BOOST_MPL_LIMIT_VECTOR_SIZE=30
  BOOST_FUSION_INVOKE_MAX_ARITY=12
  BOOST_FUSION_INVOKE_FUNCTION_OBJECT_MAX_ARITY=12
  BOOST_FUSION_INVOKE_PROCEDURE_MAX_ARITY=12)
target_compile_options(_ddp PRIVATE -O3 -g0)
target_link_libraries(_ddp PRIVATE "${KV_PINOCCHIO_LIB}" "${KV_BOOST_SERIALIZATION_LIB}")
set_target_properties(_ddp PROPERTIES
  INSTALL_RPATH "$ORIGIN/../../cmeel.prefix/lib"
  INSTALL_RPATH_USE_LINK_PATH OFF)
install(TARGETS _ddp LIBRARY DESTINATION kickverify/ocp)
