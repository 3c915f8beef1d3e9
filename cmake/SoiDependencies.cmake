# Required libraries: Debian 12 packages listed in scripts/debian-packages.txt (for the cart
# on arm64: scripts/debian-packages-arm64.txt). SOI_PARTS=cart looks for the cart's only.
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CGAL 5.5 REQUIRED)
find_package(Boost 1.74 REQUIRED)
# TLS for the cart console (Boost.Beast over boost::asio::ssl); also its token compare.
find_package(OpenSSL REQUIRED)
find_package(yaml-cpp QUIET)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 QUIET CONFIG)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Protobuf REQUIRED)
find_package(OpenCV 4.6 QUIET COMPONENTS core imgproc)
if(SOI_PART_HOST)
  find_package(Ceres 2.1 REQUIRED)
endif()
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
# Modbus: the cart's drive client and the simulator's drive server both use libmodbus.
pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET libmodbus)
# AprilTag: common's fiducial detector and the simulator's tag drawing (its code tables), as
# soi::apriltag (below).
pkg_check_modules(APRILTAG QUIET IMPORTED_TARGET apriltag)
# Embree 3: common's ray casting (raytrace), used by the simulator's camera and the proxy warp;
# the cart has no use for it.
if(SOI_PART_SIM OR SOI_PART_HOST)
  find_package(embree 3 REQUIRED)
endif()

# CLI11 on Debian 12 ships a header and a CMake config; fall back to the header alone.
if(NOT TARGET CLI11::CLI11)
  find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
  add_library(CLI11::CLI11 INTERFACE IMPORTED)
  target_include_directories(CLI11::CLI11 INTERFACE ${CLI11_INCLUDE_DIR})
endif()

# yaml-cpp's CMake config is in libyaml-cpp-dev, which Debian 12 does not make Multi-Arch: same
# (it cannot be installed for a second architecture beside the first): without the config, the
# headers (the same for every architecture) and the shared library of libyaml-cpp0.7.
if(NOT TARGET yaml-cpp)
  find_path(SOI_YAML_CPP_INCLUDE_DIR yaml-cpp/yaml.h)
  find_library(SOI_YAML_CPP_LIBRARY NAMES yaml-cpp libyaml-cpp.so.0.7)
  if(NOT SOI_YAML_CPP_INCLUDE_DIR OR NOT SOI_YAML_CPP_LIBRARY)
    message(FATAL_ERROR "yaml-cpp not found: no yaml-cpp CMake config, and headers "
                        "'${SOI_YAML_CPP_INCLUDE_DIR}', library '${SOI_YAML_CPP_LIBRARY}' "
                        "(install libyaml-cpp-dev, or libyaml-cpp0.7 for the target architecture)")
  endif()
  add_library(yaml-cpp UNKNOWN IMPORTED)
  set_target_properties(yaml-cpp PROPERTIES IMPORTED_LOCATION ${SOI_YAML_CPP_LIBRARY}
                                            INTERFACE_INCLUDE_DIRECTORIES ${SOI_YAML_CPP_INCLUDE_DIR})
endif()

# AprilTag through its pkg-config file, from libapriltag-dev. Debian 12's libapriltag-dev is
# marked Multi-Arch: same but its CMake files differ between architectures, so dpkg refuses it
# for a second one: without the .pc file, the headers (the same for every architecture) and the
# shared library of libapriltag3.
add_library(soi_apriltag INTERFACE)
if(APRILTAG_FOUND)
  target_link_libraries(soi_apriltag INTERFACE PkgConfig::APRILTAG)
else()
  find_path(SOI_APRILTAG_INCLUDE_DIR apriltag/apriltag.h)
  find_library(SOI_APRILTAG_LIBRARY NAMES apriltag libapriltag.so.3)
  if(NOT SOI_APRILTAG_INCLUDE_DIR OR NOT SOI_APRILTAG_LIBRARY)
    message(FATAL_ERROR "AprilTag not found: no apriltag.pc, and headers "
                        "'${SOI_APRILTAG_INCLUDE_DIR}', library '${SOI_APRILTAG_LIBRARY}' "
                        "(install libapriltag-dev, or libapriltag3 for the target architecture)")
  endif()
  target_include_directories(soi_apriltag SYSTEM INTERFACE ${SOI_APRILTAG_INCLUDE_DIR})
  target_link_libraries(soi_apriltag INTERFACE ${SOI_APRILTAG_LIBRARY})
endif()
add_library(soi::apriltag ALIAS soi_apriltag)

# OpenCV's CMake config gives include dirs and plain library names; wrap them as one target.
# The config is in libopencv-dev, which pulls every OpenCV module and is not Multi-Arch: same;
# without it, the two modules the project uses from libopencv-core-dev and libopencv-imgproc-dev.
add_library(soi_opencv INTERFACE)
if(OpenCV_FOUND)
  target_include_directories(soi_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(soi_opencv INTERFACE ${OpenCV_LIBS})
else()
  find_path(SOI_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4)
  find_path(SOI_OPENCV_CONFIG_INCLUDE_DIR opencv2/cvconfig.h PATH_SUFFIXES opencv4)
  find_library(SOI_OPENCV_CORE_LIBRARY opencv_core)
  find_library(SOI_OPENCV_IMGPROC_LIBRARY opencv_imgproc)
  foreach(var SOI_OPENCV_INCLUDE_DIR SOI_OPENCV_CONFIG_INCLUDE_DIR SOI_OPENCV_CORE_LIBRARY
              SOI_OPENCV_IMGPROC_LIBRARY)
    if(NOT ${var})
      message(FATAL_ERROR "OpenCV not found: no OpenCV CMake config, and ${var} is "
                          "'${${var}}' (install libopencv-dev, or libopencv-core-dev and "
                          "libopencv-imgproc-dev for the target architecture)")
    endif()
  endforeach()
  target_include_directories(soi_opencv SYSTEM INTERFACE ${SOI_OPENCV_INCLUDE_DIR}
                                                         ${SOI_OPENCV_CONFIG_INCLUDE_DIR})
  target_link_libraries(soi_opencv INTERFACE ${SOI_OPENCV_IMGPROC_LIBRARY}
                                             ${SOI_OPENCV_CORE_LIBRARY})
endif()
add_library(soi::opencv ALIAS soi_opencv)
# The host's feature globalization also tracks with OpenCV's video module (pyramidal
# Lucas-Kanade), in libopencv-video-dev (pulled by libopencv-dev on the host).
if(SOI_PART_HOST)
  find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc video)
  add_library(soi_opencv_video INTERFACE)
  target_include_directories(soi_opencv_video SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(soi_opencv_video INTERFACE opencv_video soi_opencv)
  add_library(soi::opencv_video ALIAS soi_opencv_video)
endif()

# Ceres: common's fiducial pose and the cart's pose filter use only its header-only parts
# (ceres/tiny_solver.h, ceres/jet.h), so they link these headers, not the library, which the
# host's solvers link (Ceres::ceres). The cart needs neither libceres nor glog and gflags, whose
# -dev packages are not Multi-Arch: same: the headers of the build machine's libceres-dev serve
# every architecture.
find_path(SOI_CERES_INCLUDE_DIR ceres/tiny_solver.h)
if(NOT SOI_CERES_INCLUDE_DIR)
  message(FATAL_ERROR "Ceres headers (ceres/tiny_solver.h) not found (install libceres-dev)")
endif()
add_library(soi_ceres_headers INTERFACE)
target_include_directories(soi_ceres_headers SYSTEM INTERFACE ${SOI_CERES_INCLUDE_DIR})
target_link_libraries(soi_ceres_headers INTERFACE Eigen3::Eigen)
add_library(soi::ceres_headers ALIAS soi_ceres_headers)

if(SOI_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(SOI_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
