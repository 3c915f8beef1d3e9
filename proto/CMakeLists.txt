# proto: the wire protocols between the project's processes. The protobuf schemas shared by the
# console, the cart, the host and the simulator (generated code in soi_proto), and the simulator
# link: the device side of soi-sim's control socket (framing, the shared-memory frame ring, the
# client), which the cart's `sim` backends and the simulator's own tools both use, so that
# neither links the other (docs/architecture.md, Layers).
# Add a schema by listing it in SOI_PROTO_FILES; its C++ lands under the build tree as
# soi/<package path>/<name>.pb.h.
set(SOI_PROTO_FILES
  soi/v1/geometry.proto
  soi/v1/sim.proto
  soi/v1/cart.proto)

add_library(soi_proto ${SOI_PROTO_FILES})
add_library(soi::proto ALIAS soi_proto)
target_link_libraries(soi_proto PUBLIC protobuf::libprotobuf)
target_include_directories(soi_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET soi_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})

# sim_link: SimLink (soi/proto/sim_link.hpp) and the frame ring (soi/proto/frame_ring.hpp).
soi_library(proto_sim_link
  SOURCES link/sim_link.cpp link/frame_ring.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/include
  PUBLIC_LIBS soi_proto soi::core Threads::Threads)
add_library(soi::sim_link ALIAS soi_proto_sim_link)
