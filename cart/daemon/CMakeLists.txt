# daemon: soi-cartd, which joins the cart's components: the device backends chosen by the
# config (the `sim` ones from cart/backends/sim), tracking and the live pose, the safety supervisor, zigzag runs, the capture pipeline and the control API.
soi_library(cart_daemon
  SOURCES backends.cpp config.cpp control_authority.cpp systemd.cpp odometry_history.cpp api_fanout.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::cart_api soi::cart_console soi::cart_drive soi::cart_gpio soi::cart_camera soi::cart_gamepad
              soi::cart_tracking soi::cart_motion soi::cart_safety
              soi::cart_sim soi::config soi::dataset soi::scene)
if(SOI_WITH_SYSTEMD)
  target_link_libraries(soi_cart_daemon PRIVATE PkgConfig::LIBSYSTEMD)
  target_compile_definitions(soi_cart_daemon PRIVATE SOI_HAVE_SYSTEMD=1)
else()
  target_compile_definitions(soi_cart_daemon PRIVATE SOI_HAVE_SYSTEMD=0)
endif()
target_sources(soi_cart_daemon PRIVATE localizer.cpp run_controller.cpp cartd.cpp)
target_link_libraries(soi_cart_daemon PUBLIC soi::cart_capture)

add_executable(soi-cartd main.cpp)
target_link_libraries(soi-cartd PRIVATE soi::cart_daemon CLI11::CLI11)
soi_project_target(soi-cartd)
# As for soi-sim: GCC 12 -Wnull-dereference false positive inside std::string in CLI11.
target_compile_options(soi-cartd PRIVATE -Wno-null-dereference)
install(TARGETS soi-cartd RUNTIME DESTINATION bin)
install(FILES soi-cartd.service DESTINATION lib/systemd/system)
