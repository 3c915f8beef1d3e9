# The install tree (cmake/SoiPackaging.cmake): installed into a temporary prefix, the programs run
# from there and hold nothing of the source or build tree (tests/install.sh).
add_test(NAME install_tree COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install.sh ${CMAKE_BINARY_DIR}
                                   ${CMAKE_SOURCE_DIR})
set_tests_properties(install_tree PROPERTIES LABELS unit TIMEOUT 300)
