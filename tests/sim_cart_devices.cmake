# The cart's `sim` GPIO and gamepad backends against soi-sim as a child process.
soi_gtest(sim_cart_devices_tests LABEL hil
  SOURCES hil/sim_cart_devices_test.cpp
  LIBS soi::cart_sim soi::sim_client)
target_compile_definitions(sim_cart_devices_tests PRIVATE SOI_SIM_EXE="$<TARGET_FILE:soi-sim>")
add_dependencies(sim_cart_devices_tests soi-sim)
