# cart camera: option parsing of the V4L2 and libcamera backends and their refusals of devices
# that are missing or not cameras (no camera is needed). The backends against a camera: the
# sim_v4l2_shim area.
soi_gtest(cart_camera_unit_tests LABEL unit
  SOURCES unit/cart/cart_camera_options_test.cpp
  LIBS soi::cart_camera)
