# canopy_gl: headless EGL context, shaders, FBOs, meshes, true rendering, impostor textures,
# readback. Thin: no engine policy here.
pkg_check_modules(EPOXY REQUIRED IMPORTED_TARGET epoxy)
add_library(canopy_gl context.cpp shader.cpp mesh.cpp renderer.cpp readback.cpp impostor_atlas.cpp timer.cpp)
target_include_directories(canopy_gl PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(canopy_gl PUBLIC PkgConfig::EPOXY canopy_image glm::glm PRIVATE canopy_options)
target_compile_definitions(canopy_gl PUBLIC $<$<CONFIG:Debug>:CANOPY_GL_DEBUG=1>)
