# canopy_image: image files through OpenImageIO, comparisons. No GL.
# pkg-config, not OpenImageIO's CMake config: Debian's config names missing OpenCV paths.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
add_library(canopy_image image.cpp)
target_include_directories(canopy_image PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(canopy_image PUBLIC PkgConfig::OIIO PRIVATE canopy_options)
