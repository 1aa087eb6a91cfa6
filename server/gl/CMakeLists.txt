# canopy_gl: headless EGL context, shaders, FBOs, meshes, readback. Thin: no engine policy here.
pkg_check_modules(EPOXY REQUIRED IMPORTED_TARGET epoxy)
add_library(canopy_gl context.cpp shader.cpp)
target_include_directories(canopy_gl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(canopy_gl PUBLIC PkgConfig::EPOXY PRIVATE canopy_options)
target_compile_definitions(canopy_gl PUBLIC $<$<CONFIG:Debug>:CANOPY_GL_DEBUG=1>)
