# Sea of Images: capture cart, host processing suite and hardware simulator.
cmake_minimum_required(VERSION 3.25)
project(SeaOfImages VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(SoiOptions)       # warnings-as-errors helper, ccache, sanitizer/fuzz switches
include(SoiDependencies)  # required Debian libraries
include(SoiHardware)      # optional hardware backends, detected, never required

# Layers (docs/architecture.md, "Layers"): common at the bottom, proto on it, then hw_sim and
# cart side by side (neither links the other), host on top (with the cart's API client and the
# simulator's truth renderer as its only ways across). scripts/module-graph checks the rules.
# SOI_PARTS=cart (cmake/SoiOptions.cmake) builds common, proto and cart only.
add_subdirectory(common)
add_subdirectory(proto)
if(SOI_PART_SIM)
  add_subdirectory(hw_sim)
endif()
add_subdirectory(cart)
if(SOI_PART_HOST)
  add_subdirectory(host)
endif()

# The built-in scenes. Programs look names up at run time in share/soi/scenes next to their bin/
# (soi/common/scene/find.hpp): installed, that is the installed copy; in the build tree, a link
# made here to the source's scenes/, so an edited scene needs no rebuild.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/soi)
file(CREATE_LINK ${CMAKE_SOURCE_DIR}/scenes ${CMAKE_BINARY_DIR}/share/soi/scenes SYMBOLIC)
if(SOI_PART_HOST)
  install(DIRECTORY scenes/ DESTINATION share/soi/scenes COMPONENT host FILES_MATCHING PATTERN "*.yaml")
endif()

if(SOI_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(SoiManPages)      # man pages (help2man) and bash completion of the programs
include(SoiPackaging)     # install components cart and host, the Debian packages (cpack)
include(SoiSummary)
