# canopy_stream_core: pacing/flow control, config, HTTP helpers, session hub. No GL, no sockets:
# unit-tested alone (tests/unit/stream/).
add_library(canopy_stream_core pacing.cpp config.cpp http_util.cpp session.cpp)
target_include_directories(canopy_stream_core PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(canopy_stream_core PUBLIC canopy_protocol PRIVATE nlohmann_json::nlohmann_json canopy_options)
find_package(Threads REQUIRED)
target_link_libraries(canopy_stream_core PUBLIC Threads::Threads)

# canopy_stream: the WebSocket service (libwebsockets) + render thread + encoder pool.
# stream -> engine: only when the engine is configured in this build.
if(TARGET canopy_engine AND TARGET canopy_codec)
  pkg_check_modules(LWS REQUIRED IMPORTED_TARGET libwebsockets)
  add_library(canopy_stream server.cpp render_loop.cpp)
  target_include_directories(canopy_stream PUBLIC ${PROJECT_SOURCE_DIR}/server)
  target_link_libraries(canopy_stream PUBLIC canopy_stream_core canopy_engine
                        PRIVATE canopy_codec PkgConfig::LWS nlohmann_json::nlohmann_json canopy_options)
endif()
