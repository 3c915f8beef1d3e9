# hw_sim: the hardware simulator. It depends on common and proto only, never on cart or host
# (docs/architecture.md, Layers). Each component is one soi_library.
set(SOI_HW_SIM_INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# drive: simulated ZLAC8015D motor drive and its Modbus RTU (pty) / TCP server.
soi_library(hw_sim_drive
  SOURCES drive/zlac8015d.cpp drive/modbus_server.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::core Threads::Threads
  PRIVATE_LIBS PkgConfig::LIBMODBUS)
add_library(soi::sim_drive ALIAS soi_hw_sim_drive)

# physics: differential-drive cart with slip, encoder noise and collisions; the true pose.
soi_library(hw_sim_physics
  SOURCES physics/cart_physics.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::geometry)
add_library(soi::sim_physics ALIAS soi_hw_sim_physics)

# devices: simulated GPIO lines and gamepad behind common's HAL interfaces.
soi_library(hw_sim_devices
  SOURCES devices/sim_devices.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::hal soi::core)
add_library(soi::sim_devices ALIAS soi_hw_sim_devices)

# faults: the fault-injection command language (`failure <component> <type> ...`).
soi_library(hw_sim_faults
  SOURCES faults/fault_command.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::core)
add_library(soi::sim_faults ALIAS soi_hw_sim_faults)

# disk: the cart's data disk under the dataset writer (common/dataset FileLayer), failing any one
# call or losing power before it, for the dataset's power-loss tests.
soi_library(hw_sim_disk
  SOURCES disk/power_loss_disk.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::dataset soi::core
  PRIVATE_LIBS fmt::fmt)
add_library(soi::sim_disk ALIAS soi_hw_sim_disk)

# render: the ray-traced camera (Embree 3) and AprilTag drawing from libapriltag's code tables.
soi_library(hw_sim_render
  SOURCES render/renderer.cpp render/texture.cpp render/tag_pattern.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::camera soi::scene soi::image
  PRIVATE_LIBS soi::raytrace embree soi::apriltag Threads::Threads)
add_library(soi::sim_render ALIAS soi_hw_sim_render)

# objects: what a close-up gets of an object (ar-vdgm-vdtm): its true mesh degraded into the
# rough model an automatic reconstruction would give, and the object filmed (soi-sim
# object-capture). object_capture.cpp opts out of -Wnull-dereference: GCC 12's false positive
# inside nlohmann::json.
soi_library(hw_sim_objects
  SOURCES objects/rough_mesh.cpp objects/object_capture.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::scene soi::core
  PRIVATE_LIBS soi::sim_render soi::camera soi::image nlohmann_json::nlohmann_json fmt::fmt)
add_library(soi::sim_objects ALIAS soi_hw_sim_objects)
set_source_files_properties(objects/object_capture.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

# dynamic: a dynamic scene filmed by a rig of unsynchronised video cameras with audio
# (spacetime-tetrahedra; soi-sim multi-video).
soi_library(hw_sim_dynamic
  SOURCES dynamic/multi_video.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::sim_render soi::scene soi::camera soi::image soi::core
  PRIVATE_LIBS soi::sim_objects soi::media nlohmann_json::nlohmann_json fmt::fmt)
add_library(soi::sim_dynamic ALIAS soi_hw_sim_dynamic)
set_source_files_properties(dynamic/multi_video.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

# truth: the true image from any pose, for scoring (host evaluation commands link only this).
soi_library(hw_sim_truth
  SOURCES truth/truth_renderer.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::camera soi::scene soi::image soi::geometry soi::core
  PRIVATE_LIBS soi::sim_render)
add_library(soi::sim_truth ALIAS soi_hw_sim_truth)

# world: the scene, the cart (drive, physics, GPIO, gamepad, battery), faults and the truth log.
soi_library(hw_sim_world
  SOURCES world/world.cpp world/motion_script.cpp world/survey.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::scene soi::fiducial soi::sim_drive soi::sim_physics soi::sim_devices
              soi::sim_faults)
add_library(soi::sim_world ALIAS soi_hw_sim_world)

# control: soi-sim's control socket (proto/soi/v1/sim.proto) served against the world.
soi_library(hw_sim_control
  SOURCES control/control_server.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::sim_world soi::sim_client soi::proto
  PRIVATE_LIBS soi::sim_render soi::camera)
add_library(soi::sim_control ALIAS soi_hw_sim_control)

# client: the whole control socket (truth, RenderAt, faults, stepping) for the simulator's tools
# and the tests; the device side it derives from is proto's sim_link, which the cart links.
soi_library(hw_sim_client
  SOURCES control/sim_client.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::sim_link soi::proto soi::core soi::camera soi::geometry soi::image)
add_library(soi::sim_client ALIAS soi_hw_sim_client)

# soi-sim: the simulator process.
add_executable(soi-sim tools/soi_sim_main.cpp)
target_link_libraries(soi-sim PRIVATE soi::sim_control soi::sim_render soi::sim_objects soi::sim_dynamic CLI11::CLI11)
soi_project_target(soi-sim)
# GCC 12 at -O2 reports -Wnull-dereference inside libstdc++'s std::string as inlined into CLI11's
# option parsing (a false positive; host/cli does the same).
target_compile_options(soi-sim PRIVATE -Wno-null-dereference)

# frames: the camera frame stream (frames from the true pose into a shared-memory ring, whose
# layout is proto's sim_link, shared with the cart's `sim` camera backend).
soi_library(hw_sim_frames
  SOURCES frames/frame_stream.cpp frames/frame_cache.cpp frames/camera_assembly.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::sim_world soi::sim_render soi::sim_client soi::camera)
add_library(soi::sim_frames ALIAS soi_hw_sim_frames)
target_link_libraries(soi_hw_sim_control PUBLIC soi::sim_frames)

# The cart's `sim` backends (camera, GPIO, gamepad over the control socket) are cart code:
# cart/backends/sim, on proto's sim_link.

# v4l2_shim: an LD_PRELOAD library that answers a UVC camera's V4L2 ioctls and mmap streaming
# with simulator frames, so the cart's real V4L2 backend runs against soi-sim.
include(${CMAKE_CURRENT_SOURCE_DIR}/v4l2_shim/v4l2_shim.cmake OPTIONAL)

# soi-sim-capture: a capture dataset rendered directly along the cart's zigzag (common's planner)
# with its truth log, for the host stages after capture.
add_executable(soi-sim-capture tools/soi_sim_capture.cpp)
target_link_libraries(soi-sim-capture PRIVATE soi::sim_frames soi::sim_render soi::sim_physics soi::sim_world soi::fiducial
  soi::coverage soi::dataset soi::camera soi::scene soi::image soi::core CLI11::CLI11 nlohmann_json::nlohmann_json)
soi_project_target(soi-sim-capture)
target_compile_options(soi-sim-capture PRIVATE -Wno-null-dereference)

# Both programs find the built-in scenes at run time (soi/common/scene/find.hpp), so the installed
# ones need nothing from the build tree.
install(TARGETS soi-sim soi-sim-capture RUNTIME DESTINATION bin COMPONENT host)
