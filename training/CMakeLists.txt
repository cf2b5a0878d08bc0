# training: run orchestration — training configs, run directories and the
# single-process trainer (EnvPool + DDPG/TD3 + evaluator in one process).
file(GLOB FREEFLOAT_TRAINING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(freefloat_training ${FREEFLOAT_TRAINING_SOURCES})
add_library(freefloat::training ALIAS freefloat_training)
target_include_directories(freefloat_training PUBLIC include PRIVATE src)
target_link_libraries(freefloat_training
  PUBLIC freefloat::actors freefloat::learner freefloat::evaluator freefloat::policy freefloat::metrics
         freefloat::envs freefloat::common
         # Public for tests/training, which builds checkpoint files of older
         # formats field by field (proto/checkpoint.proto).
         freefloat::proto
  PRIVATE freefloat_flags nlohmann_json::nlohmann_json yaml-cpp)
