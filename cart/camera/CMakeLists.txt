# camera: the cart's real camera backends behind hal::CameraSource (V4L2, libcamera), each built
# only when its option (cmake/SoiHardware.cmake) is on; option parsing and the factories always.
set(soi_camera_sources options.cpp camera_backend.cpp)
if(SOI_WITH_V4L2)
  list(APPEND soi_camera_sources v4l2_camera.cpp)
endif()
if(SOI_WITH_LIBCAMERA)
  list(APPEND soi_camera_sources libcamera_camera.cpp)
endif()
soi_library(cart_camera
  SOURCES ${soi_camera_sources}
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::hal soi::config soi::core)
if(SOI_WITH_LIBCAMERA)
  target_link_libraries(soi_cart_camera PRIVATE PkgConfig::LIBCAMERA Threads::Threads)
endif()
target_compile_definitions(soi_cart_camera
  PUBLIC SOI_CART_CAMERA_V4L2=$<BOOL:${SOI_WITH_V4L2}>
         SOI_CART_CAMERA_LIBCAMERA=$<BOOL:${SOI_WITH_LIBCAMERA}>)
