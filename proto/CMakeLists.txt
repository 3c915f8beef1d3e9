# proto: protobuf schemas shared by the console, the cart and the host; generated code only.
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
