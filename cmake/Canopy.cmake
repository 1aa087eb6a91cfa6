# Shared build rules for Canopy's own code.

# Warnings are errors on our code (never on third-party headers: those come in as SYSTEM).
add_library(canopy_warnings INTERFACE)
target_compile_options(canopy_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Werror
  -Wshadow -Wnon-virtual-dtor -Woverloaded-virtual -Wcast-align
  -Wformat=2 -Wimplicit-fallthrough -Wmissing-declarations -Wundef
  -Wnull-dereference -Wdouble-promotion)

add_library(canopy_options INTERFACE)
target_link_libraries(canopy_options INTERFACE canopy_warnings)
if(CANOPY_SANITIZE)
  target_compile_options(canopy_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                         -fno-sanitize-recover=undefined)
  target_link_options(canopy_options INTERFACE -fsanitize=address,undefined)
endif()
if(CANOPY_TSAN)
  target_compile_options(canopy_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(canopy_options INTERFACE -fsanitize=thread)
endif()

include(GoogleTest)

# canopy_test_pch(): the one precompiled header that every test target reuses. GoogleTest and
# nlohmann/json are then parsed once per build rather than once per test source: with GCC 12 that
# is 2-3 s of a typical test source's 15 s. Tests still include what they use; the header only
# makes it cheaper; the tsan preset builds without it (CMAKE_DISABLE_PRECOMPILE_HEADERS: for
# its few targets the header costs more than it saves), which also compiles those tests without
# the header's includes. tests/CMakeLists.txt creates it, once, before any test (it needs GTest,
# found after this file is included), so it builds in build/tests/.
function(canopy_test_pch)
  set(src ${CMAKE_BINARY_DIR}/canopy_test_pch.cpp)
  if(NOT EXISTS ${src})
    file(WRITE ${src} "// The translation unit that builds the tests' precompiled header.\n")
  endif()
  add_library(canopy_test_pch OBJECT ${src})
  target_link_libraries(canopy_test_pch PRIVATE GTest::gtest nlohmann_json::nlohmann_json canopy_options)
  target_precompile_headers(canopy_test_pch PRIVATE <gtest/gtest.h> <nlohmann/json.hpp>)
endfunction()

# canopy_test(NAME SOURCES... LIBS ...)
#   NAME ending in _test   : needs nothing (label "unit")
#   NAME ending in _gltest : needs an EGL context (label "gl")
function(canopy_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS" ${ARGN})
  if(name MATCHES "_gltest$")
    set(label gl)
  elseif(name MATCHES "_test$")
    set(label unit)
  else()
    message(FATAL_ERROR "test target '${name}' must end in _test or _gltest")
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 120)
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main canopy_options)
  if(NOT TARGET canopy_test_pch)
    message(FATAL_ERROR "canopy_test(${name}): define tests under tests/ (after canopy_test_pch())")
  endif()
  target_precompile_headers(${name} REUSE_FROM canopy_test_pch)
  # Say so (without failing) if a test's flags ever stop matching the header's.
  target_compile_options(${name} PRIVATE -Winvalid-pch -Wno-error=invalid-pch)
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} TIMEOUT ${T_TIMEOUT}
                       DISCOVERY_TIMEOUT 60 WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
endfunction()

# canopy_wanted(MODULE OUT): OUT is TRUE when MODULE is configured in this build.
function(canopy_wanted module out)
  set(_ok TRUE)
  if(CANOPY_ONLY AND NOT module IN_LIST CANOPY_ONLY)
    set(_ok FALSE)
  endif()
  if(CANOPY_UNIT_ONLY AND module MATCHES "^(gl|app|integration|e2e)$")
    set(_ok FALSE)
  endif()
  set(${out} ${_ok} PARENT_SCOPE)
endfunction()

# canopy_module_dir(MODULE DIR): add_subdirectory(DIR) if it exists and MODULE is wanted.
function(canopy_module_dir module dir)
  canopy_wanted(${module} _wanted)
  if(_wanted AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endfunction()
