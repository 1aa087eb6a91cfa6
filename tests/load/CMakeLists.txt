# canopy-load: scripted camera clients (libwebsockets client API) for load tests.
# Library canopy_load (everything but main, unit-tested in tests/unit/load/) + the executable.
foreach(_dep canopy_protocol canopy_scene canopy_codec canopy_image canopy_cli)
  if(NOT TARGET ${_dep})
    message(WARNING "canopy-load skipped: ${_dep} is not configured (add its module to CANOPY_ONLY)")
    return()
  endif()
endforeach()
pkg_check_modules(LWS REQUIRED IMPORTED_TARGET libwebsockets)

add_library(canopy_load STATIC stats.cpp options.cpp script.cpp runner.cpp report.cpp)
# Public include dir = tests/, so users write #include "load/load.hpp".
target_include_directories(canopy_load PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(canopy_load
  PUBLIC canopy_protocol canopy_scene canopy_image canopy_cli nlohmann_json::nlohmann_json
  PRIVATE canopy_codec PkgConfig::LWS canopy_options)

add_executable(canopy-load main.cpp)
target_link_libraries(canopy-load PRIVATE canopy_load canopy_options)

# Integration test against the real server (needs GL): server on a free loopback port, 4 clients
# for 5 s. It SKIPs when canopy-server is not built (GTEST_SKIP).
canopy_test(load_server_gltest SOURCES load_server_gltest.cpp LIBS nlohmann_json::nlohmann_json TIMEOUT 300)
target_compile_definitions(load_server_gltest PRIVATE
  CANOPY_LOAD_BIN="$<TARGET_FILE:canopy-load>"
  CANOPY_SERVER_BIN="${CMAKE_BINARY_DIR}/bin/canopy-server")
add_dependencies(load_server_gltest canopy-load)
