# The soak (tests/soak): soi-cartd against soi-sim in lockstep, run after run of the office with
# every kind of stop, memory, descriptors, frame rate and live pose sampled after each. Label
# `soak` (scripts/soak: eight hours of simulator time); a few minutes of it are labelled hil.
if(SOI_PART_SIM AND TARGET soi::report)
  soi_gtest(cartd_soak_tests LABEL soak TIMEOUT 36000 SERIAL
    SOURCES soak/cartd_soak_test.cpp
    LIBS soi::cart_api soi::sim_client soi::dataset soi::report)
  target_include_directories(cartd_soak_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/hil)
  target_compile_definitions(cartd_soak_tests PRIVATE SOI_SIM_EXE="$<TARGET_FILE:soi-sim>"
                                                      SOI_CARTD_EXE="$<TARGET_FILE:soi-cartd>"
                                                      SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
  add_dependencies(cartd_soak_tests soi-sim soi-cartd)
  add_test(NAME cartd_soak_sample COMMAND cartd_soak_tests)
  set_tests_properties(cartd_soak_sample PROPERTIES LABELS hil TIMEOUT 600 RUN_SERIAL TRUE
    ENVIRONMENT "SOI_SOAK_SIM_S=180;SOI_SOAK_OUT=${CMAKE_BINARY_DIR}/artifacts/soak-sample")
endif()
