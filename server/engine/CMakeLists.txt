# canopy_forest: a scene made real on the CPU (treegen models, placement, clusters, terrain).
add_library(canopy_forest forest.cpp)
target_include_directories(canopy_forest PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(canopy_forest PUBLIC canopy_scene canopy_treegen PRIVATE canopy_options)

# canopy_engine: the frame loop tying the impostor policy to the GL layer.
# engine -> {impostor, gl, scene} -> treegen. Not built where GL is left out (sanitizer unit builds).
if(TARGET canopy_gl)
  add_library(canopy_engine gpu_forest.cpp engine.cpp)
  target_include_directories(canopy_engine PUBLIC ${PROJECT_SOURCE_DIR}/server)
  target_link_libraries(canopy_engine PUBLIC canopy_forest canopy_impostor canopy_gl
                        PRIVATE canopy_options)
endif()
