# lint: the house rules, checked on the sources and on CMake's target graph (label lint).
#   lint_layers        every link edge and include follows the layers of docs/architecture.md
#   lint_clang_format  the project's sources are as clang-format (.clang-format) writes them
add_test(NAME lint_layers COMMAND ${CMAKE_SOURCE_DIR}/scripts/module-graph --check)
set_tests_properties(lint_layers PROPERTIES LABELS lint TIMEOUT 120)
add_test(NAME lint_clang_format COMMAND ${CMAKE_SOURCE_DIR}/scripts/lint format)
set_tests_properties(lint_clang_format PROPERTIES LABELS lint TIMEOUT 300)
