# Installation components and the Debian packages (README.md, "Install and packages").
#
#   component  package   what
#   cart       soi-cart  soi-cartd, its systemd unit, the example configs, the console's web files
#   host       soi-host  soi, soi-sim, soi-sim-capture, the built-in scenes
#
# The install rules sit next to what they install (host/cli, hw_sim, cart/daemon, cart/console;
# the scenes in the top CMakeLists.txt); this file packages them, so it is included after them.
# The programs link the project's libraries statically and find their data relative to their own
# executable (soi/common/scene/find.hpp), so an install needs nothing from the build tree and no
# RPATH: CMAKE_INSTALL_RPATH stays empty. tests/install.sh checks both on an installed tree.

set(SOI_PACKAGE_MAINTAINER "Sea of Images maintainers <maintainers@sea-of-images.invalid>"
    CACHE STRING "Maintainer field of the Debian packages (Name <email>)")

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME soi)
set(CPACK_PACKAGE_VENDOR "Sea of Images")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
# The debug information names the build's source files (by the build directory's absolute path);
# the packages carry none of it.
set(CPACK_STRIP_FILES ON)
# One package per component, and only these two (not the Unspecified component).
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL cart host)
if(NOT SOI_PART_HOST)
  set(CPACK_COMPONENTS_ALL cart)  # SOI_PARTS=cart
endif()

set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${SOI_PACKAGE_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
# Depends: from dpkg-shlibdeps over the ELF files of each package (dpkg-dev).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # soi-cart_0.1.0-1_amd64.deb
# Architecture: cpack asks dpkg, which names the build machine's; a cross build packages the
# target's (Debian's names for the processors the toolchain files give), unless the cache sets it.
if(CMAKE_CROSSCOMPILING AND NOT CPACK_DEBIAN_PACKAGE_ARCHITECTURE)
  string(TOLOWER "${CMAKE_SYSTEM_PROCESSOR}" soi_processor)
  if(soi_processor MATCHES "^(aarch64|arm64)$")
    set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
  elseif(soi_processor MATCHES "^armv?7")
    set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE armhf)
  elseif(soi_processor MATCHES "^(x86_64|amd64)$")
    set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE amd64)
  elseif(soi_processor MATCHES "^i[3-6]86$")
    set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE i386)
  elseif(soi_processor STREQUAL "riscv64")
    set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE riscv64)
  else()
    message(WARNING "No Debian architecture known for CMAKE_SYSTEM_PROCESSOR "
                    "'${CMAKE_SYSTEM_PROCESSOR}': the packages would name the build machine's; "
                    "set CPACK_DEBIAN_PACKAGE_ARCHITECTURE")
  endif()
endif()

set(CPACK_DEBIAN_CART_PACKAGE_NAME soi-cart)
set(CPACK_DEBIAN_CART_PACKAGE_SECTION misc)
# Descriptions: the first line is the synopsis; cpack indents the rest as Debian wants it.
set(CPACK_DEBIAN_CART_DESCRIPTION
    "Sea of Images capture cart daemon
soi-cartd drives the capture cart of the Sea of Images project: the wheel
motors (ZLAC8015D over Modbus), the e-stop, bumpers and lights (GPIO), the
camera (V4L2 or libcamera), real-time fiducial tracking, automated zigzag
runs and a crash-safe capture dataset, with a browser console. Ships the
systemd unit soi-cartd.service (config in /etc/soi/cart.yaml) and example
configs in /usr/share/soi/examples.")

set(CPACK_DEBIAN_HOST_PACKAGE_NAME soi-host)
set(CPACK_DEBIAN_HOST_DESCRIPTION
    "Sea of Images host tools and hardware simulator
soi turns a capture run into a sea of images: bundle-adjusted poses, error
bounds and fiducial plans, a compressed multiresolution tree and interactive
walkthroughs (soi walk, soi render, soi demo). soi-sim simulates the cart's
devices over their real protocols with ground truth; soi-sim-capture renders
a capture dataset directly. Ships the built-in scenes in /usr/share/soi/scenes.")

include(CPack)
