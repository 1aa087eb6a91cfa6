# treegen: seeded procedural trees (library canopy_treegen, CLI canopy-treegen, bench).

# The one tinygltf implementation in the build (no stb_image: trees have no textures).
add_library(canopy_tinygltf STATIC tinygltf_impl.cpp)
target_compile_definitions(canopy_tinygltf PUBLIC TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE
                           TINYGLTF_NO_EXTERNAL_IMAGE)
target_link_libraries(canopy_tinygltf PUBLIC nlohmann_json::nlohmann_json)
set_target_properties(canopy_tinygltf PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(canopy_treegen STATIC treegen.cpp components.cpp generator.cpp drawing.cpp export.cpp)
target_include_directories(canopy_treegen PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canopy_treegen PRIVATE canopy_options canopy_tinygltf)
# Bit-exact meshes: no FMA contraction (it would change bytes between machines/compilers).
target_compile_options(canopy_treegen PRIVATE -ffp-contract=off)

add_executable(canopy-treegen cli.cpp)
target_link_libraries(canopy-treegen PRIVATE canopy_treegen nlohmann_json::nlohmann_json canopy_options)

if(CANOPY_BENCHMARKS)
  add_executable(canopy-treegen-bench bench.cpp)
  target_link_libraries(canopy-treegen-bench PRIVATE canopy_treegen benchmark::benchmark canopy_options)
endif()
