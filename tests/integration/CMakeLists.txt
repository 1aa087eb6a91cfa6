# Integration tests: a real canopy-server process on a free loopback port, driven by a raw
# WebSocket client (ws_client.cpp). They need a GL context (llvmpipe is fine): *_gltest, label gl.
if(TARGET canopy-server)
  add_library(canopy_itest_client STATIC ws_client.cpp)
  target_compile_definitions(canopy_itest_client PUBLIC CANOPY_SERVER_EXE="$<TARGET_FILE:canopy-server>")
  target_link_libraries(canopy_itest_client PRIVATE canopy_options)
  canopy_test(server_gltest SOURCES server_gltest.cpp
              LIBS canopy_itest_client canopy_protocol canopy_codec nlohmann_json::nlohmann_json
              TIMEOUT 300)
  add_dependencies(server_gltest canopy-server)
  # Hostile input, timeouts, storms, extremes (issue 9); the shared protocol vectors drive part of it.
  canopy_test(hostile_gltest SOURCES hostile_gltest.cpp
              LIBS canopy_itest_client canopy_protocol canopy_codec canopy_forest nlohmann_json::nlohmann_json
              TIMEOUT 600)
  target_include_directories(hostile_gltest PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/protocol)
  target_compile_definitions(hostile_gltest PRIVATE
                             CANOPY_PROTOCOL_VECTORS="${PROJECT_SOURCE_DIR}/protocol/vectors")
  add_dependencies(hostile_gltest canopy-server)
endif()

# stream_measure: the issue-5 measurement client (not a test): see stream_measure.cpp.
if(TARGET canopy-server)
  add_executable(stream_measure stream_measure.cpp)
  target_link_libraries(stream_measure PRIVATE canopy_itest_client canopy_cli canopy_protocol nlohmann_json::nlohmann_json canopy_options)
endif()
