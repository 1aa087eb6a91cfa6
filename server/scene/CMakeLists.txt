# canopy_scene: scene file, terrain, placement, clustering, culling, cameras and paths.
# Pure CPU (no GL include); deps glm + nlohmann_json only.
add_library(canopy_scene
  error.cpp json_check.cpp scene.cpp terrain.cpp placement.cpp cluster.cpp culling.cpp
  camera.cpp paths.cpp layout.cpp)
target_include_directories(canopy_scene PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(canopy_scene PUBLIC glm::glm nlohmann_json::nlohmann_json PRIVATE canopy_options)
