# client: the tools' side of the learner's request socket (`freefloat
# status`, `freefloat pull`, the bridge's snapshot follow): status queries and
# verified snapshot pulls. Below services, so the bridge needs no service.
add_library(freefloat_client src/client.cpp)
add_library(freefloat::client ALIAS freefloat_client)
target_include_directories(freefloat_client PUBLIC include)
target_link_libraries(freefloat_client
  PUBLIC freefloat::transport freefloat::proto freefloat::common
  PRIVATE freefloat::policy freefloat_flags)
