cmake_minimum_required(VERSION 3.25)
project(freefloat VERSION 0.1.0 LANGUAGES C CXX)

# ---- options ---------------------------------------------------------------
option(FREEFLOAT_NATIVE "Compile for this host's instruction set (-march=native) instead of the portable level" OFF)
set(FREEFLOAT_PORTABLE_ARCH "x86-64-v2" CACHE STRING "Portable -march level used when FREEFLOAT_NATIVE is OFF")
option(FREEFLOAT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FREEFLOAT_TSAN "Build with ThreadSanitizer (not with FREEFLOAT_SANITIZE; run with TSAN_OPTIONS=suppressions=tests/tsan.supp)" OFF)
option(FREEFLOAT_BUILD_TESTS "Build the GoogleTest suites" ON)
option(FREEFLOAT_UNITY "Compile each target's sources in unity batches of 8 (faster full builds; OFF recompiles only an edited file)" ON)
option(FREEFLOAT_WERROR "Treat warnings as errors" OFF)
option(FREEFLOAT_BUILD_PYTHON "Build the freefloat Python module (needs pybind11-dev, python3-dev, python3-numpy)" ON)
option(FREEFLOAT_FUZZ "Build the libFuzzer targets (clang; scripts/fuzz-codec.sh)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(Embed)

# Flags every freefloat target gets (not third-party code).
add_library(freefloat_flags INTERFACE)
target_compile_options(freefloat_flags INTERFACE -Wall -Wextra -Wpedantic)
if(FREEFLOAT_WERROR)
  target_compile_options(freefloat_flags INTERFACE -Werror)
endif()
if(FREEFLOAT_UNITY AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # In a unity batch every source is an included file, so GCC takes a class
  # of a source with a member from that source's anonymous namespace for a
  # header's class that leaks internal linkage; it is not one.
  target_compile_options(freefloat_flags INTERFACE -Wno-subobject-linkage)
endif()
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  if(FREEFLOAT_NATIVE)
    target_compile_options(freefloat_flags INTERFACE -march=native)
  else()
    target_compile_options(freefloat_flags INTERFACE -march=${FREEFLOAT_PORTABLE_ARCH})
  endif()
endif()
if(FREEFLOAT_TSAN)
  if(FREEFLOAT_SANITIZE)
    message(FATAL_ERROR "FREEFLOAT_TSAN and FREEFLOAT_SANITIZE cannot be combined (one sanitizer runtime per build)")
  endif()
  target_compile_options(freefloat_flags INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(freefloat_flags INTERFACE -fsanitize=thread)
endif()
if(FREEFLOAT_FUZZ)
  # Coverage for libFuzzer on the project's code, with the sanitizers that
  # turn a memory error into a reported crash.
  target_compile_options(freefloat_flags INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                                                   -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(freefloat_flags INTERFACE -fsanitize=address,undefined)
endif()
if(FREEFLOAT_SANITIZE)
  target_compile_options(freefloat_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(freefloat_flags INTERFACE -fsanitize=address,undefined)
  # Sanitizer instrumentation defeats GCC's flow analysis: it reports
  # -Wmaybe-uninitialized inside libstdc++'s <regex>/<functional> that the
  # Release build does not (GCC documents such false positives under -fsanitize).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(freefloat_flags INTERFACE -Wno-maybe-uninitialized)
  endif()
endif()

# ---- dependencies (Debian packages, see scripts/install-deps.sh) -----------
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Protobuf REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)

# ---- modules (dependencies point downward: app -> services -> policy/envs -> common)
# Unity batches: most of a source's compile time is parsing its headers
# (Eigen, CLI11, protobuf, GoogleTest); a batch of 8 parses them once
# (docs/performance.md, "Build time"). File-local helpers must not share a
# name within a target.
if(FREEFLOAT_UNITY)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE 8)
endif()

add_subdirectory(common)
add_subdirectory(metrics)
add_subdirectory(proto)
add_subdirectory(envs)
add_subdirectory(policy)
add_subdirectory(learner)
add_subdirectory(evaluator)
add_subdirectory(actors)
add_subdirectory(training)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/transport/CMakeLists.txt)
  add_subdirectory(transport)
endif()
add_subdirectory(client)
add_subdirectory(services)
add_subdirectory(bridge)
add_subdirectory(report)
add_subdirectory(reproduce)
add_subdirectory(app)
if(FREEFLOAT_FUZZ)
  add_subdirectory(fuzz)
endif()
# A sanitizer build's module would need the ASan runtime preloaded into the
# interpreter: the Python module and its tests are Release-build only.
if(FREEFLOAT_BUILD_PYTHON AND NOT FREEFLOAT_SANITIZE AND NOT FREEFLOAT_TSAN)
  add_subdirectory(python)
endif()
# What the README's first command builds: the binary, and the Python
# package where it is configured (so the Python examples run after it).
add_custom_target(freefloat_main_job)
add_dependencies(freefloat_main_job freefloat)
if(TARGET freefloat_python)
  add_dependencies(freefloat_main_job freefloat_python)
endif()

if(FREEFLOAT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
