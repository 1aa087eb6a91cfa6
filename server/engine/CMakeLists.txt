# canopy_engine: Forest (scene + treegen models) and the frame loop tying the impostor policy
# to the GL layer. engine -> {impostor, gl, scene} -> treegen.
add_library(canopy_engine forest.cpp gpu_forest.cpp engine.cpp)
target_include_directories(canopy_engine PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(canopy_engine PUBLIC canopy_scene canopy_treegen canopy_impostor canopy_gl
                      PRIVATE canopy_options)

