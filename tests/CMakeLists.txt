# tests/: unit (*_test, no context), gl (*_gltest, EGL context), integration, fuzz, load.
foreach(dir unit gl integration load fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    if(CANOPY_UNIT_ONLY AND dir MATCHES "^(gl|integration|load)$")
      continue()
    endif()
    add_subdirectory(${dir})
  endif()
endforeach()
