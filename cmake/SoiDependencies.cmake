# Required libraries: Debian 12 packages listed in scripts/debian-packages.txt.
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CGAL 5.5 REQUIRED)
find_package(Boost 1.74 REQUIRED)
# TLS for the cart console (Boost.Beast over boost::asio::ssl); also its token compare.
find_package(OpenSSL REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 QUIET CONFIG)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Protobuf REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc)
find_package(Ceres 2.1 REQUIRED)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
# Modbus: the cart's drive client and the simulator's drive server both use libmodbus.
pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET libmodbus)
# AprilTag: common's fiducial detector and the simulator's tag drawing (its code tables).
pkg_check_modules(APRILTAG REQUIRED IMPORTED_TARGET apriltag)
# Embree 3: common's ray casting (raytrace), used by the simulator's camera and the proxy warp.
find_package(embree 3 REQUIRED)

# CLI11 on Debian 12 ships a header and a CMake config; fall back to the header alone.
if(NOT TARGET CLI11::CLI11)
  find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
  add_library(CLI11::CLI11 INTERFACE IMPORTED)
  target_include_directories(CLI11::CLI11 INTERFACE ${CLI11_INCLUDE_DIR})
endif()

# OpenCV's CMake config gives include dirs and plain library names; wrap them as one target.
add_library(soi_opencv INTERFACE)
target_include_directories(soi_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(soi_opencv INTERFACE ${OpenCV_LIBS})
add_library(soi::opencv ALIAS soi_opencv)

if(SOI_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(SOI_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
