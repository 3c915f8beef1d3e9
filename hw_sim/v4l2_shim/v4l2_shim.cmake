# v4l2_shim: libsoi_v4l2_shim.so, an LD_PRELOAD library that makes one device path look like a
# UVC camera fed by soi-sim's camera frame stream (docs/simulator.md "V4L2 shim").
#
# The shim carries its own copy of the simulator client built against protobuf-lite messages
# (generated here with protoc's `lite` option) and exports only the libc entry points it
# interposes (exports.map). A program that links the full client (soi-sim itself, soi-cartd,
# the hil tests) registers soi/v1/sim.proto in libprotobuf's generated pool; a second full copy
# in the preloaded library would register it again, which protobuf aborts on.
if(NOT SOI_HAVE_V4L2_HEADER)
  return()
endif()

set(soi_shim_gen ${CMAKE_CURRENT_BINARY_DIR}/v4l2_shim/proto_lite)
set(soi_shim_protos soi/v1/geometry.proto soi/v1/sim.proto)
set(soi_shim_proto_out)
foreach(p IN LISTS soi_shim_protos)
  string(REGEX REPLACE "\\.proto$" "" stem ${p})
  list(APPEND soi_shim_proto_out ${soi_shim_gen}/${stem}.pb.cc ${soi_shim_gen}/${stem}.pb.h)
endforeach()
add_custom_command(
  OUTPUT ${soi_shim_proto_out}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${soi_shim_gen}
  COMMAND protobuf::protoc --cpp_out=lite:${soi_shim_gen} -I ${CMAKE_SOURCE_DIR}/proto
          ${soi_shim_protos}
  DEPENDS ${CMAKE_SOURCE_DIR}/proto/soi/v1/geometry.proto ${CMAKE_SOURCE_DIR}/proto/soi/v1/sim.proto
  COMMENT "protoc (lite) for the V4L2 shim"
  VERBATIM)

# Generated code: compiled without the project's warning flags.
add_library(soi_v4l2_shim_proto OBJECT ${soi_shim_proto_out})
target_include_directories(soi_v4l2_shim_proto PUBLIC ${soi_shim_gen})
target_link_libraries(soi_v4l2_shim_proto PUBLIC protobuf::libprotobuf-lite)
set_target_properties(soi_v4l2_shim_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The simulator client's own sources, compiled again against the lite messages.
get_target_property(soi_shim_client_sources soi_proto_sim_link SOURCES)
set(soi_shim_client_abs)
foreach(s IN LISTS soi_shim_client_sources)
  if(IS_ABSOLUTE ${s})
    list(APPEND soi_shim_client_abs ${s})
  else()
    list(APPEND soi_shim_client_abs ${CMAKE_SOURCE_DIR}/proto/${s})
  endif()
endforeach()

add_library(soi_v4l2_shim SHARED
  v4l2_shim/interpose.cpp v4l2_shim/shim_device.cpp ${soi_shim_client_abs})
target_include_directories(soi_v4l2_shim BEFORE PRIVATE ${soi_shim_gen})
target_include_directories(soi_v4l2_shim PRIVATE ${SOI_HW_SIM_INCLUDE} ${CMAKE_SOURCE_DIR}/proto/include)
target_link_libraries(soi_v4l2_shim PRIVATE soi_v4l2_shim_proto soi::core soi::camera
                                            soi::geometry soi::image Threads::Threads ${CMAKE_DL_LIBS})
target_link_options(soi_v4l2_shim PRIVATE
  -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/v4l2_shim/exports.map -Wl,--no-undefined)
set_target_properties(soi_v4l2_shim PROPERTIES
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/v4l2_shim/exports.map)
soi_project_target(soi_v4l2_shim)
