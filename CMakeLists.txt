cmake_minimum_required(VERSION 3.25)
project(canopy VERSION 0.1.0 LANGUAGES C CXX)

# Canopy: one build, one target per module, dependencies point one way:
#   app -> stream -> engine -> {impostor, gl, scene} -> treegen
# Every executable lands in <build>/bin (build/bin for the release preset).

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(CANOPY_SANITIZE "address+undefined sanitizers on all our code" OFF)
option(CANOPY_TSAN "thread sanitizer on all our code" OFF)
option(CANOPY_BENCHMARKS "build Google Benchmark targets" ON)
option(CANOPY_FUZZ "build libFuzzer targets (needs clang)" OFF)
option(CANOPY_UNIT_ONLY "configure only what the unit tests need (sanitizer builds)" OFF)
# Developer convenience: a ;-list of modules (treegen, protocol, scene, impostor, gl, ...) to
# configure alone, with their tests. Empty = everything.
set(CANOPY_ONLY "" CACHE STRING "configure only these modules (empty: all)")

include(cmake/Canopy.cmake)

find_package(PkgConfig REQUIRED)
find_package(glm REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(GTest REQUIRED)
if(CANOPY_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

enable_testing()

canopy_module_dir(treegen treegen)
canopy_module_dir(protocol protocol)
add_subdirectory(server)
add_subdirectory(tests)
