# Unit tests of canopy_protocol: shared vectors (protocol/vectors/) plus hand-written cases.
canopy_test(protocol_test
  SOURCES protocol_vectors_test.cpp protocol_frame_test.cpp protocol_messages_test.cpp
  LIBS canopy_protocol nlohmann_json::nlohmann_json)
target_compile_definitions(protocol_test PRIVATE
  CANOPY_PROTOCOL_VECTORS="${CMAKE_CURRENT_SOURCE_DIR}/../../../protocol/vectors")
