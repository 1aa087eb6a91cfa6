# libFuzzer targets (CANOPY_FUZZ=ON, clang only; the `fuzz` preset). All our code in this build
# is compiled with coverage instrumentation for libFuzzer plus address+undefined sanitizers;
# only the fuzz executables link libFuzzer's main. Run them with tests/suites/fuzz.sh.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CANOPY_FUZZ needs clang (use the fuzz preset): got ${CMAKE_CXX_COMPILER_ID}")
endif()

set(_fuzz_sanitizers -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                     -fno-omit-frame-pointer)
target_compile_options(canopy_options INTERFACE ${_fuzz_sanitizers})
target_link_options(canopy_options INTERFACE -fsanitize=address,undefined)

add_custom_target(canopy_fuzz)  # builds every fuzz target: cmake --build ... --target canopy_fuzz

function(canopy_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_link_libraries(${name} PRIVATE ${F_LIBS} canopy_options)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(canopy_fuzz ${name})
endfunction()

canopy_fuzzer(protocol_client_fuzz SOURCES protocol_client_fuzz.cpp LIBS canopy_protocol)
canopy_fuzzer(protocol_server_fuzz SOURCES protocol_server_fuzz.cpp LIBS canopy_protocol)
canopy_fuzzer(frame_header_fuzz SOURCES frame_header_fuzz.cpp LIBS canopy_protocol)
canopy_fuzzer(scene_fuzz SOURCES scene_fuzz.cpp
              LIBS canopy_scene canopy_treegen nlohmann_json::nlohmann_json)
canopy_fuzzer(treegen_cli_fuzz SOURCES treegen_cli_fuzz.cpp
              LIBS canopy_treegen nlohmann_json::nlohmann_json)
