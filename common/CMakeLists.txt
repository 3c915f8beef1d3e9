# common: the lowest layer. It is one module made of components, each its own library so that a
# user links only what it needs (the cart never pulls in CGAL; a parser fuzzer pulls in one
# parser). soi::common links them all.
set(SOI_COMMON_INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# Component order is dependency order: each may use only those before it. raytrace (Embree) is
# for the simulator's camera and the host's proxy warp only: a cart build (SOI_PARTS=cart) has
# none.
set(SOI_COMMON_COMPONENTS core digest geometry image media config camera hal navspace dataset run scene fiducial coverage)
if(SOI_PART_SIM OR SOI_PART_HOST)
  list(APPEND SOI_COMMON_COMPONENTS raytrace)
endif()
add_library(soi_common INTERFACE)
add_library(soi::common ALIAS soi_common)
foreach(component IN LISTS SOI_COMMON_COMPONENTS)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${component}/CMakeLists.txt)
    add_subdirectory(src/${component})
    target_link_libraries(soi_common INTERFACE soi::${component})
  endif()
endforeach()
