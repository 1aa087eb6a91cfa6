# canopy_protocol: wire protocol v1 (SPEC.md). Pure C++, no sockets; nlohmann_json inside.
add_library(canopy_protocol
  src/protocol.cpp
  src/json_check.cpp
  src/client.cpp
  src/server.cpp
  src/frame.cpp)
add_library(canopy::protocol ALIAS canopy_protocol)
# Public include dir = project root, so users write #include "protocol/protocol.hpp".
target_include_directories(canopy_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(canopy_protocol
  PRIVATE canopy_options nlohmann_json::nlohmann_json)
