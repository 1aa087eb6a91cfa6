# canopy_impostor: the GREMM impostor policy (importance, cost model, quality, cache, planner,
# metrics). Pure CPU: no GL include anywhere; the GPU is reached only through impostor/device.hpp.
add_library(canopy_impostor
  config.cpp
  geometry.cpp
  importance.cpp
  cost.cpp
  quality.cpp
  cache.cpp
  device.cpp
  recording_device.cpp
  planner.cpp
  metrics.cpp)
target_include_directories(canopy_impostor PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(canopy_impostor PUBLIC glm::glm nlohmann_json::nlohmann_json
                      PRIVATE canopy_options)

if(CANOPY_BENCHMARKS)
  add_executable(canopy-impostor-bench bench/planner_bench.cpp)
  target_link_libraries(canopy-impostor-bench PRIVATE canopy_impostor benchmark::benchmark
                        canopy_options)
endif()
