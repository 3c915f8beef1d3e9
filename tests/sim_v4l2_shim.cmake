# The cart's V4L2 camera backend, unchanged, against soi-sim through the V4L2 shim
# (LD_PRELOAD through the test's ENVIRONMENT) with soi-sim as a child process.
if(NOT TARGET soi_v4l2_shim OR NOT SOI_WITH_V4L2)
  return()
endif()
# Not soi_gtest: the discovered tests need the ENVIRONMENT property.
add_executable(sim_v4l2_shim_tests hil/sim_v4l2_shim_test.cpp)
target_link_libraries(sim_v4l2_shim_tests PRIVATE soi::cart_camera soi::sim_client soi::image
                      PkgConfig::LIBMODBUS GTest::gtest GTest::gtest_main)
target_compile_definitions(sim_v4l2_shim_tests PRIVATE SOI_SIM_EXE="$<TARGET_FILE:soi-sim>")
soi_project_target(sim_v4l2_shim_tests)
add_dependencies(sim_v4l2_shim_tests soi-sim soi_v4l2_shim)
get_target_property(soi_shim_dir soi_v4l2_shim BINARY_DIR)
gtest_discover_tests(sim_v4l2_shim_tests DISCOVERY_MODE PRE_TEST
  PROPERTIES LABELS hil TIMEOUT 300
             ENVIRONMENT "LD_PRELOAD=${soi_shim_dir}/libsoi_v4l2_shim.so")
