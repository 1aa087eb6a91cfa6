# Executables: canopy-bench (now), canopy-server (stream/ + app/).
add_library(canopy_cli cli.cpp)
target_include_directories(canopy_cli PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(canopy_cli PRIVATE canopy_options)

add_executable(canopy-bench bench_main.cpp)
target_link_libraries(canopy-bench PRIVATE canopy_engine canopy_cli canopy_image canopy_options)
