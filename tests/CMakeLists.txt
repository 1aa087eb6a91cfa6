# tests/: unit/<module> (*_test, no context), gl/ (*_gltest, EGL context), integration/,
# load/ (canopy-load), fuzz/. Each folder is configured when its module is wanted.
# A fuzz build (CANOPY_FUZZ, the `fuzz` preset) builds the fuzz targets and nothing else here.
if(CANOPY_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()
canopy_test_pch()  # before any test: every test target reuses it
file(GLOB unit_dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/unit
     ${CMAKE_CURRENT_SOURCE_DIR}/unit/*)
foreach(module ${unit_dirs})
  canopy_module_dir(${module} unit/${module})
endforeach()
canopy_module_dir(gl gl)
canopy_module_dir(integration integration)
canopy_module_dir(load load)
