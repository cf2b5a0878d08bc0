# learner: backprop + Adam, replay, DDPG/TD3 updates (spec §6).
file(GLOB FREEFLOAT_LEARNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(freefloat_learner ${FREEFLOAT_LEARNER_SOURCES})
add_library(freefloat::learner ALIAS freefloat_learner)
target_include_directories(freefloat_learner PUBLIC include PRIVATE src)
target_link_libraries(freefloat_learner PUBLIC freefloat::common freefloat::policy freefloat::envs Eigen3::Eigen Threads::Threads PRIVATE freefloat_flags)

# The big GEMMs of an update go to OpenBLAS when it is installed (Debian
# libopenblas-dev, which picks AVX2/AVX-512 kernels at run time even in the
# portable -march=x86-64-v2 build). Without it Eigen's own products are used:
# same results to rounding, about 2-3x slower (docs/performance.md).
option(FREEFLOAT_LEARNER_BLAS "Use OpenBLAS for the learner's matrix products when found" ON)
if(FREEFLOAT_LEARNER_BLAS)
  pkg_check_modules(OPENBLAS IMPORTED_TARGET openblas)
endif()
if(FREEFLOAT_LEARNER_BLAS AND OPENBLAS_FOUND)
  target_link_libraries(freefloat_learner PRIVATE PkgConfig::OPENBLAS)
  target_compile_definitions(freefloat_learner PRIVATE FREEFLOAT_LEARNER_HAVE_OPENBLAS=1)
  message(STATUS "freefloat learner: OpenBLAS ${OPENBLAS_VERSION}")
else()
  message(STATUS "freefloat learner: OpenBLAS not used, Eigen products")
endif()
# sqrt/tanh in the elementwise kernels vectorise only without errno semantics;
# nothing in the learner reads errno.
target_compile_options(freefloat_learner PRIVATE -fno-math-errno)
