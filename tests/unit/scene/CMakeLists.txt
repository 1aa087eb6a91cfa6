# Unit tests for canopy_scene (no GL).
canopy_test(scene_file_test SOURCES scene_file_test.cpp LIBS canopy_scene)
target_compile_definitions(scene_file_test PRIVATE CANOPY_SCENES_DIR="${PROJECT_SOURCE_DIR}/server/scenes")
canopy_test(terrain_test SOURCES terrain_test.cpp LIBS canopy_scene)
canopy_test(placement_test SOURCES placement_test.cpp LIBS canopy_scene)
canopy_test(cluster_culling_test SOURCES cluster_culling_test.cpp LIBS canopy_scene)
canopy_test(camera_paths_test SOURCES camera_paths_test.cpp LIBS canopy_scene)
canopy_test(layout_test SOURCES layout_test.cpp LIBS canopy_scene)
