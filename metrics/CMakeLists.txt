# metrics: the services' Prometheus metrics (registry of counters and gauges,
# the /metrics HTTP endpoint, the metrics.jsonl writer). No sockets of the
# cluster's protocol: the learner loop uses it in one process as in many.
add_library(freefloat_metrics src/metrics.cpp)
add_library(freefloat::metrics ALIAS freefloat_metrics)
target_include_directories(freefloat_metrics PUBLIC include)
target_link_libraries(freefloat_metrics
  PUBLIC freefloat::common Threads::Threads
  PRIVATE freefloat_flags nlohmann_json::nlohmann_json)
