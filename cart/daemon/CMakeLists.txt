# daemon: soi-cartd, which joins the cart's components: the device backends chosen by the
# config (the `sim` ones from cart/backends/sim), tracking and the live pose, the safety supervisor, zigzag runs, the capture pipeline and the control API.
soi_library(cart_daemon
  SOURCES backends.cpp config.cpp control_authority.cpp systemd.cpp odometry_history.cpp api_fanout.cpp
          lockstep_clock.cpp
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
install(TARGETS soi-cartd RUNTIME DESTINATION bin COMPONENT cart)
# The unit names the daemon by its installed path, known only at install time: cpack installs
# with the package's prefix (/usr), whatever prefix the build was configured with.
set(soi_unit ${CMAKE_CURRENT_BINARY_DIR}/soi-cartd.service)
install(CODE "set(SOI_BINDIR \"\${CMAKE_INSTALL_PREFIX}/bin\")
configure_file(\"${CMAKE_CURRENT_SOURCE_DIR}/soi-cartd.service.in\" \"${soi_unit}\" @ONLY)"
        COMPONENT cart)
install(FILES ${soi_unit} DESTINATION lib/systemd/system COMPONENT cart)
# Example configs, for /etc/soi/cart.yaml (docs/cartd.md).
install(FILES config/sim-office.yaml config/cart-zlac8015d-v4l2.yaml
              config/camera-paraboloid-nominal-512.yaml DESTINATION share/soi/examples
        COMPONENT cart)
