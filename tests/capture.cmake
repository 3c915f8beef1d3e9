# cart capture: the capture pipeline (camera -> tracker stage and JPEG pool -> dataset).
soi_gtest(capture_unit_tests LABEL unit
  SOURCES unit/cart/capture_pipeline_test.cpp unit/cart/capture_preview_test.cpp
  LIBS soi::cart_capture soi::camera soi::dataset soi::image soi::config)

# The rest runs soi-sim or renders with its libraries (not in a cart build).
if(SOI_PART_SIM)
  soi_gtest(capture_sim_process_tests LABEL hil
    SOURCES hil/capture_sim_camera_test.cpp
    LIBS soi::cart_capture soi::cart_sim soi::sim_client soi::dataset)
  target_compile_definitions(capture_sim_process_tests PRIVATE SOI_SIM_EXE="$<TARGET_FILE:soi-sim>")
  add_dependencies(capture_sim_process_tests soi-sim)

  soi_benchmark(capture_bench
    SOURCES bench/capture_bench.cpp
    LIBS soi::cart_capture soi::cart_daemon soi::cart_tracking soi::fiducial soi::sim_render soi::sim_physics soi::sim_world soi::scene soi::camera
         soi::image soi::opencv CLI11::CLI11)
  if(TARGET capture_bench)
    target_compile_definitions(capture_bench PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
  endif()

  # The live preview on the sim camera, live then recording mode (soi-sim in lockstep).
  soi_gtest(capture_preview_sim_tests LABEL hil
    SOURCES unit/cart/capture_preview_sim_test.cpp
    LIBS soi::cart_capture soi::camera soi::cart_sim soi::sim_client soi::dataset soi::image)
  target_compile_definitions(capture_preview_sim_tests PRIVATE SOI_SIM_EXE="$<TARGET_FILE:soi-sim>")
  target_include_directories(capture_preview_sim_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/hil)
  add_dependencies(capture_preview_sim_tests soi-sim)
endif()
