# Executables: canopy-bench (now), canopy-server (stream/ + app/).
add_library(canopy_cli cli.cpp host_load.cpp)
target_include_directories(canopy_cli PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(canopy_cli PRIVATE canopy_options)

add_executable(canopy-bench bench_main.cpp)
target_link_libraries(canopy-bench PRIVATE canopy_engine canopy_cli canopy_image canopy_options)

# canopy-server (issue 5): the streaming server. The default forest is embedded at build time
# (a generated header), so the binary runs from anywhere without --scene.
if(TARGET canopy_stream)
  set(_default_scene ${PROJECT_SOURCE_DIR}/server/scenes/default.json)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_default_scene})
  file(READ ${_default_scene} CANOPY_DEFAULT_SCENE_JSON)
  configure_file(default_scene.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/default_scene.hpp @ONLY)
  add_executable(canopy-server server_main.cpp)
  target_include_directories(canopy-server PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
  target_compile_definitions(canopy-server PRIVATE CANOPY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(canopy-server PRIVATE canopy_stream canopy_engine canopy_cli canopy_options)
endif()
