# The `soi` command line. Each command group lives in its own <group>_commands.cpp and is
# registered from main.cpp (commands.hpp).
add_executable(soi main.cpp dataset_commands.cpp cart_commands.cpp calibration_commands.cpp eval_commands.cpp
  export_commands.cpp errormodel_commands.cpp truth_log.cpp
  planning_commands.cpp)
target_sources(soi PRIVATE compress_commands.cpp serve_commands.cpp)
target_link_libraries(soi PRIVATE soi::sea soi::serve soi::image soi_opencv)
target_sources(soi PRIVATE track_commands.cpp batch_commands.cpp)
target_link_libraries(soi PRIVATE soi::track soi::batch)
target_sources(soi PRIVATE walk_commands.cpp)
target_link_libraries(soi PRIVATE soi::viewer)
target_sources(soi PRIVATE demo_commands.cpp)
target_link_libraries(soi PRIVATE soi::demo)
target_sources(soi PRIVATE render_commands.cpp features_commands.cpp close_up_commands.cpp
  spacetime_commands.cpp)
target_link_libraries(soi PRIVATE soi::features soi::vdgm soi::spacetime soi::media)
target_link_libraries(soi PRIVATE soi::novel_view soi::sim_truth)
target_link_libraries(soi PRIVATE soi::run soi::dataset soi::core soi::cart_api soi::calibration soi::report soi::export soi::errormodel soi::planning soi::scene soi::config yaml-cpp CLI11::CLI11 nlohmann_json::nlohmann_json)
soi_project_target(soi)
# GCC 12 at -O2 reports -Wnull-dereference inside libstdc++'s std::string when CLI11's option
# parsing is inlined here (a known false positive); keep every other warning an error.
target_compile_options(soi PRIVATE -Wno-null-dereference)
# soi plan-fiducials --verify: a rendered capture of the plan, scored against the truth.
target_link_libraries(soi PRIVATE soi::eval)
install(TARGETS soi RUNTIME DESTINATION bin COMPONENT host)
