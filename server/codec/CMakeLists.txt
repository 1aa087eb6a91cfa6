# canopy_codec: JPEG through TurboJPEG (libjpeg-turbo). No GL, no sockets.
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
add_library(canopy_codec jpeg.cpp)
target_include_directories(canopy_codec PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(canopy_codec PUBLIC PkgConfig::TURBOJPEG PRIVATE canopy_options)
