# host: batch processing of capture runs and the `soi` command line.
# Each component is one soi_library with an explicit link list (docs/architecture.md, "Layers").
foreach(component report calibration track batch export errormodel planning spacetime eval features vdgm render sea serve prefetch
        novel_view demo viewer cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
