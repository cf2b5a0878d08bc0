find_package(GTest REQUIRED)
include(GoogleTest)

# freefloat_add_tests(MODULE LIBS...)
# tests/<module>/*_test.cpp     -> freefloat_<module>_tests       (ctest label "fast-unit"
#                                  or "fast-integration"; `ctest -L` takes a regular
#                                  expression, so -L fast selects both, -L unit one)
# tests/<module>/*_slowtest.cpp -> freefloat_<module>_slow_tests  (ctest label "slow")
# The fast set runs in a few minutes and also under ASan/UBSan in CI; the
# slow set (learning runs, long convergence studies) runs in the full suite.
# A binary is "integration" when its tests start the freefloat binary (its
# sources name FREEFLOAT_BINARY or the child-process helper): only those
# wait for it to be built. Per-test time limits: unit 300 s, integration
# 600 s, slow 1800 s (room for the sanitizer build's slowdown; a test past
# its limit fails by name instead of stalling the suite).
function(freefloat_add_tests module)
  set(libs ${ARGN})
  set(runs_binary OFF)
  file(GLOB module_files ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.hpp)
  foreach(f ${module_files})
    file(READ ${f} text)
    string(FIND "${text}" "FREEFLOAT_BINARY" at_binary)
    string(FIND "${text}" "support/child_process.hpp" at_child)
    if(at_binary GREATER -1 OR at_child GREATER -1)
      set(runs_binary ON)
    endif()
  endforeach()
  foreach(kind fast slow)
    if(kind STREQUAL fast)
      file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cpp)
      set(exe freefloat_${module}_tests)
      if(runs_binary)
        set(labels fast-integration)
        set(limit 600)
      else()
        set(labels fast-unit)
        set(limit 300)
      endif()
    else()
      file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_slowtest.cpp)
      set(exe freefloat_${module}_slow_tests)
      set(labels slow)
      set(limit 1800)
    endif()
    if(srcs)
      add_executable(${exe} ${srcs})
      target_link_libraries(${exe} PRIVATE ${libs} GTest::gtest GTest::gmock GTest::gtest_main freefloat_flags)
      # Test code is assertions around library calls (built -O3 in Release):
      # -O1 compiles these sources in ~70 % of the time (docs/performance.md,
      # "Build time"); the libraries under test keep -O3.
      target_compile_options(${exe} PRIVATE $<$<CONFIG:Release>:-O1>)
      target_compile_definitions(${exe} PRIVATE
        FREEFLOAT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
        FREEFLOAT_BINARY="$<TARGET_FILE:freefloat>")
      if(runs_binary OR kind STREQUAL slow)
        add_dependencies(${exe} freefloat)
      endif()
      # A high COST starts the slow tests first under `ctest -j` (a clean
      # checkout has no timing history), so the fast ones fill in beside them
      # instead of a long test starting last.
      if(kind STREQUAL slow)
        set(cost 1000)
      else()
        set(cost 1)
      endif()
      gtest_discover_tests(${exe} PROPERTIES LABELS ${labels} TIMEOUT ${limit} COST ${cost}
                           DISCOVERY_TIMEOUT 60)
    endif()
  endforeach()
endfunction()

freefloat_add_tests(common freefloat::common)
# tests/physics and tests/task both test envs/ (its two layers).
freefloat_add_tests(physics freefloat::physics freefloat::common)
freefloat_add_tests(task freefloat::envs freefloat::physics freefloat::common nlohmann_json::nlohmann_json)
freefloat_add_tests(policy freefloat::policy freefloat::common nlohmann_json::nlohmann_json)
freefloat_add_tests(evaluator freefloat::evaluator freefloat::policy freefloat::envs freefloat::common)
freefloat_add_tests(actors freefloat::actors freefloat::envs freefloat::learner freefloat::common)
freefloat_add_tests(training freefloat::training freefloat::common)
freefloat_add_tests(learner freefloat::learner freefloat::policy freefloat::envs freefloat::common)
freefloat_add_tests(services freefloat::services freefloat::transport freefloat::common)
if(TARGET freefloat::transport)
  freefloat_add_tests(transport freefloat::transport freefloat::common)
endif()
freefloat_add_tests(metrics freefloat::metrics freefloat::common)
freefloat_add_tests(bridge freefloat::bridge freefloat::policy freefloat::envs freefloat::common)
freefloat_add_tests(report freefloat::report freefloat::evaluator freefloat::common)
freefloat_add_tests(reproduce freefloat::reproduce freefloat::training freefloat::common)
# The shipped snapshots of policies/ against their documented success rates.
freefloat_add_tests(zoo freefloat::training freefloat::evaluator freefloat::policy freefloat::envs freefloat::common)
# Deployment checks (compose file, k8s manifests): parse YAML with yaml-cpp.
freefloat_add_tests(deploy freefloat::common yaml-cpp)

# The Python package (python/): pytest, one ctest per test file, against the
# module in build/python and the freefloat binary (for the C++ side of each
# comparison). Registered only where the module is built and pytest exists.
if(TARGET freefloat_python)
  execute_process(COMMAND ${FREEFLOAT_PYTHON_INTERPRETER} -c "import pytest"
                  RESULT_VARIABLE pytest_missing OUTPUT_QUIET ERROR_QUIET)
  if(pytest_missing)
    message(WARNING "Python tests not registered: ${FREEFLOAT_PYTHON_INTERPRETER} cannot import "
                    "pytest (Debian python3-pytest; scripts/install-deps.sh installs it)")
  else()
    file(GLOB python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
    foreach(file ${python_tests})
      get_filename_component(name ${file} NAME_WE)
      string(REGEX MATCH "_slow$" slow ${name})
      add_test(NAME python.${name}
               COMMAND ${FREEFLOAT_PYTHON_INTERPRETER} -m pytest -q -p no:cacheprovider ${file}
               WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
      if(slow)
        set(labels slow)
        set(limit 1800)
      else()
        set(labels fast-integration)
        set(limit 600)
      endif()
      set_tests_properties(python.${name} PROPERTIES LABELS ${labels} TIMEOUT ${limit}
        ENVIRONMENT "PYTHONPATH=${FREEFLOAT_PYTHON_BUILD_DIR};FREEFLOAT_BINARY=$<TARGET_FILE:freefloat>;FREEFLOAT_SOURCE_DIR=${PROJECT_SOURCE_DIR};FREEFLOAT_BUILD_DIR=${PROJECT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")
    endforeach()
  endif()
endif()
