# server/: scene, GL backend, impostor engine, encoder, WebSocket service, mains.
# Dependencies point one way: app -> stream -> engine -> {impostor, gl, scene} -> treegen.
foreach(module image codec scene impostor gl engine stream app)
  canopy_module_dir(${module} ${module})
endforeach()
