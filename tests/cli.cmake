# The `soi` command line (host/cli), run as a process on generated datasets.
if(TARGET soi)
  soi_gtest(cli_unit_tests LABEL unit
    SOURCES unit/host/cli_dataset_test.cpp
    LIBS soi::dataset)
  target_include_directories(cli_unit_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/unit)
  target_compile_definitions(cli_unit_tests PRIVATE SOI_CLI_PATH="$<TARGET_FILE:soi>")
  add_dependencies(cli_unit_tests soi)
  # Bash completion from soi's --help (host/cli/soi-completion.bash).
  add_test(NAME cli_completion COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/unit/host/completion_test.sh
                                       $<TARGET_FILE_DIR:soi>)
  set_tests_properties(cli_completion PROPERTIES LABELS unit TIMEOUT 60)
endif()
