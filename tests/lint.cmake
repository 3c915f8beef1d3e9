# lint: the house rules, checked on the sources and on CMake's target graph (label lint).
#   lint_layers        every link edge and include follows the layers of docs/architecture.md
#   lint_clang_format  the project's sources are as clang-format (.clang-format) writes them
#   lint_clang_tidy    clang-tidy (.clang-tidy) finds nothing in the safety-critical sample
#                      (`scripts/lint tidy --sample`: the cart daemon, cart/safety, proto and
#                      common/core, with the headers they include): a few minutes on two cores.
#                      A tidy of every source takes tens of minutes there, more than the test
#                      run may (see docs/conventions.md): run `scripts/lint tidy` before a change
#                      is merged.
add_test(NAME lint_layers COMMAND ${CMAKE_SOURCE_DIR}/scripts/module-graph --check)
set_tests_properties(lint_layers PROPERTIES LABELS lint TIMEOUT 120)
add_test(NAME lint_clang_format COMMAND ${CMAKE_SOURCE_DIR}/scripts/lint format)
set_tests_properties(lint_clang_format PROPERTIES LABELS lint TIMEOUT 300)
add_test(NAME lint_clang_tidy COMMAND ${CMAKE_SOURCE_DIR}/scripts/lint tidy --sample)
set_tests_properties(lint_clang_tidy PROPERTIES LABELS lint TIMEOUT 1200
                     ENVIRONMENT "SOI_BUILD_DIR=${CMAKE_BINARY_DIR}")
