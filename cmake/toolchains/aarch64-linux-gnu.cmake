# Cross-building for 64-bit ARM Linux (the cart computer) with Debian's cross toolchain
# (crossbuild-essential-arm64) and the multiarch -dev packages of arm64
# (scripts/debian-packages-arm64.txt; scripts/cross installs them, configures and builds):
#   cmake -S . -B build-arm64 -G Ninja --toolchain cmake/toolchains/aarch64-linux-gnu.cmake \
#         -DSOI_PARTS=cart
# The programs run here through qemu-user (CMAKE_CROSSCOMPILING_EMULATOR), so ctest runs the
# tests and gtest_discover_tests lists them.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(SOI_CROSS_TRIPLET aarch64-linux-gnu)

set(CMAKE_C_COMPILER ${SOI_CROSS_TRIPLET}-gcc)
set(CMAKE_CXX_COMPILER ${SOI_CROSS_TRIPLET}-g++)
# GCC's notes that the passing of some structs changed in GCC 10.1 (-Wpsabi) concern mixing code
# built by older compilers; everything here is built by one, so they are only noise.
set(CMAKE_C_FLAGS_INIT -Wno-psabi)
set(CMAKE_CXX_FLAGS_INIT -Wno-psabi)

# Multiarch: the target's libraries and CMake configs are in /usr/lib/aarch64-linux-gnu (found
# through CMAKE_LIBRARY_ARCHITECTURE), architecture-independent headers in /usr/include, and the
# cross toolchain's own C and C++ libraries in /usr/aarch64-linux-gnu. Programs (protoc, the
# compilers) are the build machine's.
set(CMAKE_LIBRARY_ARCHITECTURE ${SOI_CROSS_TRIPLET})
set(CMAKE_FIND_ROOT_PATH /usr/${SOI_CROSS_TRIPLET})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)

# pkg-config reads only the target's .pc files (and the architecture-independent ones).
set(ENV{PKG_CONFIG_LIBDIR} /usr/lib/${SOI_CROSS_TRIPLET}/pkgconfig:/usr/share/pkgconfig)
unset(ENV{PKG_CONFIG_PATH})

# The target's programs run under qemu-user with the multiarch loader (/lib/ld-linux-aarch64.so.1
# of libc6:arm64), which finds every library in /usr/lib/aarch64-linux-gnu, libc.so.6 included.
# Not with -L /usr/aarch64-linux-gnu: that takes the cross toolchain's older ld.so
# (libc6-arm64-cross) but still libc6:arm64's libc.so.6, and the two disagree on ld.so's private
# data (Debian 12: _rtld_global is 4512 bytes in 2.36-8cross1, 4520 in 2.36-9+deb12u15), so
# e.g. the first pthread_create walks a bogus stack cache list forever.
find_program(SOI_QEMU_AARCH64 NAMES qemu-aarch64 qemu-aarch64-static)
if(SOI_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${SOI_QEMU_AARCH64};-L;/)
  if(NOT EXISTS /lib/ld-linux-aarch64.so.1)
    message(WARNING "no /lib/ld-linux-aarch64.so.1 (libc6:arm64): the tests build but cannot run")
  endif()
else()
  message(WARNING "qemu-aarch64 not found (Debian's qemu-user): the tests build but cannot run here")
endif()
