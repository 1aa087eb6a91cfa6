# treegen unit tests; cli_test runs the built canopy-treegen binary by its path.
canopy_test(treegen_test
  SOURCES treegen_test.cpp export_test.cpp cli_test.cpp
  LIBS canopy_treegen canopy_tinygltf nlohmann_json::nlohmann_json)
target_compile_definitions(treegen_test PRIVATE CANOPY_TREEGEN_BIN="$<TARGET_FILE:canopy-treegen>")
add_dependencies(treegen_test canopy-treegen)
