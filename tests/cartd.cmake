# soi-cartd: its config (unit) and the daemon as a process against soi-sim (hil).
soi_gtest(cartd_unit_tests LABEL unit
  SOURCES unit/cart/cartd_config_test.cpp unit/cart/cartd_odometry_test.cpp unit/cart/cart_api_test.cpp
  LIBS soi::cart_daemon)
target_compile_definitions(cartd_unit_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes"
                                                    SOI_CARTD_CONFIG_DIR="${CMAKE_SOURCE_DIR}/cart/daemon/config")
# Cartd in-process on fake devices named by config (the backend registry).
soi_gtest(cartd_inprocess_tests LABEL unit TIMEOUT 120
  SOURCES unit/cart/cartd_inprocess_test.cpp unit/cart/run_controller_test.cpp
  LIBS soi::cart_daemon)
target_compile_definitions(cartd_inprocess_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
if(SOI_PART_SIM)
  # The Localizer on frames the simulator's renderer draws.
  soi_gtest(localizer_inprocess_tests LABEL unit TIMEOUT 120
    SOURCES unit/cart/localizer_inprocess_test.cpp
    LIBS soi::cart_daemon soi::sim_render soi::sim_physics soi::fiducial)
  target_compile_definitions(localizer_inprocess_tests PRIVATE
                             SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
  soi_gtest(cartd_process_tests LABEL hil TIMEOUT 900 SERIAL
    SOURCES hil/cartd_process_test.cpp
    LIBS soi::cart_api soi::sim_client soi::dataset soi::scene soi::fiducial)
  target_compile_definitions(cartd_process_tests PRIVATE SOI_SIM_EXE="$<TARGET_FILE:soi-sim>"
                                                         SOI_CARTD_EXE="$<TARGET_FILE:soi-cartd>"
                                                         SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
  add_dependencies(cartd_process_tests soi-sim soi-cartd)
  # The daemon's lockstep clock against soi-sim --lockstep.
  soi_gtest(cartd_lockstep_clock_tests LABEL hil TIMEOUT 120
    SOURCES hil/cartd_lockstep_clock_test.cpp
    LIBS soi::cart_daemon)
  target_compile_definitions(cartd_lockstep_clock_tests PRIVATE SOI_SIM_EXE="$<TARGET_FILE:soi-sim>")
  add_dependencies(cartd_lockstep_clock_tests soi-sim)
  # The console under attack (loopback), the e-stop timed to the drive during each attack.
  soi_gtest(console_attack_tests LABEL hil TIMEOUT 300 SERIAL
    SOURCES hil/console_attack_test.cpp
    LIBS soi::cart_api soi::sim_client Boost::headers nlohmann_json::nlohmann_json)
  target_compile_definitions(console_attack_tests PRIVATE SOI_SIM_EXE="$<TARGET_FILE:soi-sim>"
                                                          SOI_CARTD_EXE="$<TARGET_FILE:soi-cartd>"
                                                          SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
  # Boost's own code trips GCC 12's -Wnull-dereference and -Wmaybe-uninitialized once inlined
  # here (as in cart_console.cmake).
  set_source_files_properties(hil/console_attack_test.cpp PROPERTIES COMPILE_OPTIONS
                              "-Wno-null-dereference;-Wno-maybe-uninitialized")
  add_dependencies(console_attack_tests soi-sim soi-cartd)
endif()
soi_fuzzer(cart_api_request_fuzzer
  SOURCES fuzz/cart_api_request_fuzzer.cpp
  LIBS soi::cart_api
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/cart_api_request_fuzzer)
soi_fuzzer(cartd_config_fuzzer
  SOURCES fuzz/cartd_config_fuzzer.cpp
  LIBS soi::cart_daemon
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/cartd_config_fuzzer)
