# Tests. Labels (ctest -L): lint, unit, stability, hil, browser, fuzz-smoke.
# Each area of the code base keeps its test declarations in tests/<area>.cmake. Sources:
# unit/<module>/ (common, hw_sim, cart, host, as the sources are split), stability/, hil/,
# bench/, fuzz/; fixtures and synthetic-data makers several tests share in support/ (on every
# test target's include path). Names: <component>_<topic>_test.cpp, targets
# <area>_<kind>_tests (unit, stability, ...) or <area>_<topic>_tests.
include(GoogleTest)
include_directories(${CMAKE_CURRENT_SOURCE_DIR}/support)

# Engine for fuzz harnesses (resolved in cmake/SoiOptions.cmake): libFuzzer under clang,
# otherwise a replay driver that runs the seed corpus through the harness as a unit test (so
# GCC builds still exercise every harness).
set(SOI_FUZZ_SECONDS 60 CACHE STRING "Seconds each libFuzzer harness runs in the fuzz-smoke tests")

set(SOI_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)

# Aggregate targets, so scripts can build one kind alone (the clang fuzz build builds `fuzzers`,
# scripts/cross builds `unit_tests`: every program the unit label runs).
add_custom_target(fuzzers)
add_custom_target(benchmarks)
add_custom_target(unit_tests)

# soi_gtest(<name> LABEL <label> SOURCES ... LIBS ... [TIMEOUT s] [SERIAL])
# SERIAL: the tests run alone (real-time hil tests whose timing must not share the CPU).
function(soi_gtest name)
  cmake_parse_arguments(ARG "SERIAL" "LABEL;TIMEOUT" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE SOI_TEST_DATA_DIR="${SOI_TEST_DATA_DIR}")
  soi_project_target(${name})
  set(serial FALSE)
  if(ARG_SERIAL)
    set(serial TRUE)
  endif()
  # Listing a program's tests takes a second or two under an emulator (cross builds).
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT} RUN_SERIAL ${serial})
  if(ARG_LABEL STREQUAL "unit")
    add_dependencies(unit_tests ${name})
  endif()
endfunction()

# soi_bench_out(<target>): a benchmark program's default output folder, under the build tree
# (artifacts/bench/<target>), never the working directory (tests/support/bench_out_dir.hpp).
function(soi_bench_out target)
  target_compile_definitions(${target} PRIVATE
    SOI_BENCH_DEFAULT_OUT="${CMAKE_BINARY_DIR}/artifacts/bench/${target}")
  set_property(GLOBAL APPEND PROPERTY SOI_BENCH_TARGETS ${target})
endfunction()

# soi_benchmark(<name> SOURCES ... LIBS ...): a Google Benchmark program; scripts/bench runs them.
function(soi_benchmark name)
  if(NOT SOI_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  soi_project_target(${name})
  soi_bench_out(${name})
  add_dependencies(benchmarks ${name})
endfunction()

# soi_fuzzer(<name> SOURCES ... LIBS ... CORPUS <dir>): the harness defines
# LLVMFuzzerTestOneInput. Under libFuzzer a fuzz-smoke test runs it for SOI_FUZZ_SECONDS from the
# seed corpus; under replay a unit test runs every corpus file through it once.
function(soi_fuzzer name)
  cmake_parse_arguments(ARG "" "CORPUS" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  soi_project_target(${name})
  add_dependencies(fuzzers ${name})
  if(SOI_FUZZ_ENGINE_RESOLVED STREQUAL "libfuzzer")
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    set(work ${CMAKE_CURRENT_BINARY_DIR}/fuzz-work/${name})
    add_test(NAME ${name}
      COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
              ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run-fuzzer.sh $<TARGET_FILE:${name}> ${ARG_CORPUS}
              ${work} ${SOI_FUZZ_SECONDS})
    set_tests_properties(${name} PROPERTIES LABELS fuzz-smoke TIMEOUT 900)
  else()
    target_sources(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/replay_main.cpp)
    add_test(NAME ${name} COMMAND ${name} ${ARG_CORPUS})
    set_tests_properties(${name} PROPERTIES LABELS unit TIMEOUT 300)
    add_dependencies(unit_tests ${name})
  endif()
endfunction()

# SOI_TEST_AREAS narrows the build to some areas (e.g. "camera;navspace") while working on them;
# empty (the default) declares every area, so a cached value never goes stale as areas are added.
set(SOI_ALL_TEST_AREAS lint install core geometry image media config camera navspace dataset scene cli hal sim_drive sim_physics sim_devices sim_faults sim_render sim_world sim_frames cart_drive cart_gpio cart_camera cart_gamepad sim_cart_devices sim_v4l2_shim tracking motion safety capture cart_console cartd campaign soak browser calibration track batch export errormodel planning spacetime features vdgm render sea serve prefetch novel_view demo viewer)
set(SOI_TEST_AREAS "" CACHE STRING "Test areas to declare (tests/<area>.cmake); empty = all")
set(soi_areas ${SOI_TEST_AREAS})
if(NOT soi_areas)
  set(soi_areas ${SOI_ALL_TEST_AREAS})
endif()
# A cart build (SOI_PARTS=cart) declares the areas of common and cart, and in them only the
# tests that need neither soi-sim nor the simulator's libraries (the area files test
# SOI_PART_SIM); lint (a configure of the whole project) and install (every program) need all.
set(SOI_CART_TEST_AREAS core geometry image config camera navspace dataset scene hal cart_drive
    cart_gpio cart_camera cart_gamepad tracking motion safety capture cart_console cartd)
if(NOT SOI_PART_SIM)
  string(REPLACE ";" "|" soi_cart_regex "${SOI_CART_TEST_AREAS}")
  list(FILTER soi_areas INCLUDE REGEX "^(${soi_cart_regex})$")
endif()
foreach(area IN LISTS soi_areas)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake OPTIONAL)
endforeach()

# The programs that also run under ASan + UBSan in the fuzz build (scripts/test's `sanitize`
# stage, label sanitize): the threads of the capture pipeline, the safety supervisor, the console
# server, the daemon's control loop and API dispatcher, and the dataset writer under power loss.
# Whole programs, not their discovered cases: one sanitizer report fails the program.
set(SOI_SANITIZE_TESTS safety_unit_tests capture_unit_tests cart_console_unit_tests
    cartd_unit_tests cartd_inprocess_tests dataset_unit_tests dataset_power_loss_tests)
add_custom_target(sanitize_tests)
if(SOI_FUZZ_ENGINE_RESOLVED STREQUAL "libfuzzer" OR SOI_SANITIZE OR SOI_SANITIZE_THREAD)
  foreach(t IN LISTS SOI_SANITIZE_TESTS)
    if(TARGET ${t})
      add_dependencies(sanitize_tests ${t})
      add_test(NAME sanitize_${t}
        COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1 TSAN_OPTIONS=halt_on_error=1
                UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:suppressions=${CMAKE_CURRENT_SOURCE_DIR}/sanitize/ubsan.supp
                $<TARGET_FILE:${t}>)
      set_tests_properties(sanitize_${t} PROPERTIES LABELS sanitize TIMEOUT 900)
    endif()
  endforeach()
endif()

# Every benchmark program answers --help with its options, exits 0 and writes nothing into the
# folder it was started in (bench/help_test.sh).
get_property(soi_bench_targets GLOBAL PROPERTY SOI_BENCH_TARGETS)
if(soi_bench_targets)
  set(soi_bench_files)
  foreach(t IN LISTS soi_bench_targets)
    list(APPEND soi_bench_files $<TARGET_FILE:${t}>)
  endforeach()
  add_test(NAME bench_help COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/bench/help_test.sh
                                   ${soi_bench_files})
  set_tests_properties(bench_help PROPERTIES LABELS unit TIMEOUT 120)
endif()
