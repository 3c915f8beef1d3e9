# soi_embed_files(<target> <dir> [NAMESPACE <ns>]): builds every file under <dir> into <target>.
# Generates one .cpp with the bytes of each file and a table path -> (content type, bytes),
# reachable through soi/cart/console/assets.hpp (EmbeddedAssets()). The file list is globbed
# with CONFIGURE_DEPENDS, so adding or removing a file re-runs CMake; editing one regenerates
# the .cpp.
set(SOI_EMBED_SCRIPT ${CMAKE_CURRENT_LIST_DIR}/soi_embed_generate.cmake)

function(soi_embed_files target dir)
  file(GLOB_RECURSE files CONFIGURE_DEPENDS LIST_DIRECTORIES false RELATIVE ${dir} ${dir}/*)
  list(SORT files)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${target}_embedded_files.cpp)
  set(abs)
  foreach(f IN LISTS files)
    list(APPEND abs ${dir}/${f})
  endforeach()
  string(REPLACE ";" "|" files_arg "${files}")
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DDIR=${dir} "-DFILES=${files_arg}" -DOUT=${out}
            -P ${SOI_EMBED_SCRIPT}
    DEPENDS ${abs} ${SOI_EMBED_SCRIPT}
    COMMENT "Embedding ${dir} into ${target}"
    VERBATIM)
  target_sources(${target} PRIVATE ${out})
endfunction()
