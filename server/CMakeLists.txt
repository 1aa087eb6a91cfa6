# server/: scene, GL backend, impostor engine, encoder, WebSocket service, mains.
# Dependencies point one way: app -> stream -> engine -> {impostor, gl, scene} -> treegen.
foreach(module scene impostor gl engine stream app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    if(CANOPY_UNIT_ONLY AND module MATCHES "^(gl|engine|stream|app)$")
      continue()
    endif()
    add_subdirectory(${module})
  endif()
endforeach()
