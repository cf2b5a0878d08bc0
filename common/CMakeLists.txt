add_library(freefloat_common
  src/config.cpp
  src/random.cpp
  src/atomic_file.cpp
  src/sha256.cpp
  src/progress.cpp
  src/address.cpp
  src/log_stamp.cpp
  src/number_list.cpp
  src/child_process.cpp
)
add_library(freefloat::common ALIAS freefloat_common)
target_include_directories(freefloat_common PUBLIC include)
target_link_libraries(freefloat_common
  PUBLIC Eigen3::Eigen
  PRIVATE freefloat_flags yaml-cpp)
