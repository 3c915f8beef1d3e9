# Man pages and bash completion for the programs, from their own --help.
#   man pages: help2man (Debian's) runs each program's --help at build time (target `man`, part
#   of all) into man/<program>.1, installed to share/man/man1; without help2man, or when
#   cross-compiling (the programs cannot run here), there are none and the summary says so.
#   completion: host/cli/soi-completion.bash asks the programs' --help as the user types,
#   installed to share/bash-completion/completions/<program>.
find_program(SOI_HELP2MAN help2man)
set(SOI_MAN_PAGES OFF)
if(SOI_HELP2MAN AND NOT CMAKE_CROSSCOMPILING)
  set(SOI_MAN_PAGES ON)
endif()
set(soi_man_pages)
foreach(spec IN ITEMS
        "soi|host|the Sea of Images host tools: datasets, calibration, compression, walkthroughs"
        "soi-sim|host|the Sea of Images hardware simulator"
        "soi-sim-capture|host|render a simulated zigzag capture into a dataset"
        "soi-cartd|cart|the Sea of Images capture cart daemon")
  string(REPLACE "|" ";" parts "${spec}")
  list(GET parts 0 prog)
  list(GET parts 1 component)
  list(GET parts 2 what)
  if(NOT TARGET ${prog})
    continue()
  endif()
  install(FILES ${CMAKE_SOURCE_DIR}/host/cli/soi-completion.bash
          DESTINATION share/bash-completion/completions RENAME ${prog} COMPONENT ${component})
  if(SOI_MAN_PAGES)
    set(page ${CMAKE_BINARY_DIR}/man/${prog}.1)
    add_custom_command(OUTPUT ${page}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/man
      COMMAND ${SOI_HELP2MAN} --no-info --no-discard-stderr --version-string=${PROJECT_VERSION}
              --name=${what} --output=${page} $<TARGET_FILE:${prog}>
      DEPENDS ${prog}
      COMMENT "man page ${prog}.1 from ${prog} --help"
      VERBATIM)
    list(APPEND soi_man_pages ${page})
    install(FILES ${page} DESTINATION share/man/man1 COMPONENT ${component})
  endif()
endforeach()
if(soi_man_pages)
  add_custom_target(man ALL DEPENDS ${soi_man_pages})
endif()
