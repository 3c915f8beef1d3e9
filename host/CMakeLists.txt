# host: batch processing of capture runs and the `soi` command line.
# Each component is one soi_library with an explicit link list (DESIGN.md section 3).
foreach(component calibration track export errormodel planning render sea prefetch viewer cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
