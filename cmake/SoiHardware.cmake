# Optional hardware backends. Each is detected here and listed in the configure summary; the
# default build and every test use only the simulator backends, so none is ever required.
include(CheckIncludeFileCXX)

pkg_check_modules(LIBCAMERA QUIET IMPORTED_TARGET libcamera)
pkg_check_modules(LIBGPIOD QUIET IMPORTED_TARGET libgpiod)
pkg_check_modules(LIBUSB QUIET IMPORTED_TARGET libusb-1.0)
pkg_check_modules(LIBSYSTEMD QUIET IMPORTED_TARGET libsystemd)
check_include_file_cxx(linux/videodev2.h SOI_HAVE_V4L2_HEADER)

# libgpiod: the cart is written against the 1.6 API (Debian 12); 2.x changed every call.
if(LIBGPIOD_FOUND AND LIBGPIOD_VERSION VERSION_GREATER_EQUAL 2.0)
  message(STATUS "libgpiod ${LIBGPIOD_VERSION} found, but the GPIO backend needs the 1.6 API: off")
  set(LIBGPIOD_FOUND FALSE)
endif()

option(SOI_WITH_LIBCAMERA "Build the libcamera camera backend" ${LIBCAMERA_FOUND})
option(SOI_WITH_V4L2 "Build the V4L2 camera backend" ${SOI_HAVE_V4L2_HEADER})
option(SOI_WITH_GPIOD "Build the libgpiod GPIO backend" ${LIBGPIOD_FOUND})
option(SOI_WITH_LIBUSB "Build the libusb gamepad backend" ${LIBUSB_FOUND})
option(SOI_WITH_SYSTEMD "Use sd_notify and the journald log sink" ${LIBSYSTEMD_FOUND})

foreach(dep LIBCAMERA:SOI_WITH_LIBCAMERA LIBGPIOD:SOI_WITH_GPIOD LIBUSB:SOI_WITH_LIBUSB
            LIBSYSTEMD:SOI_WITH_SYSTEMD)
  string(REPLACE ":" ";" pair ${dep})
  list(GET pair 0 pkg)
  list(GET pair 1 opt)
  if(${opt} AND NOT ${pkg}_FOUND)
    message(FATAL_ERROR "${opt}=ON but ${pkg} was not found (install its -dev package or set OFF)")
  endif()
endforeach()
