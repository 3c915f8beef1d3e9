# Build switches and the project's compile settings.
# Which parts of the project to build: all (the default), or cart: common, proto, cart (soi-cartd)
# and the tests that need neither the simulator nor the host, without the host-only libraries
# (Embree, JPEG XL, SDL2, OpenGL, Dear ImGui, the Ceres library). The cart computer's build,
# native or cross (scripts/cross, cmake/toolchains/).
set(SOI_PARTS "all" CACHE STRING "all | cart")
set_property(CACHE SOI_PARTS PROPERTY STRINGS all cart)
if(SOI_PARTS STREQUAL "all")
  set(SOI_PART_SIM ON)
  set(SOI_PART_HOST ON)
elseif(SOI_PARTS STREQUAL "cart")
  set(SOI_PART_SIM OFF)
  set(SOI_PART_HOST OFF)
else()
  message(FATAL_ERROR "SOI_PARTS: '${SOI_PARTS}'; expected all or cart")
endif()
option(SOI_BUILD_TESTS "Build unit, stability, hil and fuzz tests" ON)
option(SOI_BUILD_BENCHMARKS "Build Google Benchmark programs in tests/bench" ON)
option(SOI_WERROR "Treat warnings on the project's own code as errors" ON)
option(SOI_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(SOI_SANITIZE_THREAD "Build with ThreadSanitizer (not with SOI_SANITIZE or libFuzzer)" OFF)
# libFuzzer needs clang; with another compiler the harnesses build as plain replay programs.
set(SOI_FUZZ_ENGINE "auto" CACHE STRING "auto | libfuzzer | replay")
# Debug information where the build type asks for it: full (-g), lines (line tables only: every
# backtrace and sanitizer report still names file:line, for about a fifth less compile time; what
# CI builds with), none. Added after the build type's flags, so the last -g option wins.
set(SOI_DEBUG_INFO "full" CACHE STRING "full | lines | none")
set_property(CACHE SOI_DEBUG_INFO PROPERTY STRINGS full lines none)
if(SOI_DEBUG_INFO STREQUAL "lines")
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    add_compile_options(-gline-tables-only)
  else()
    add_compile_options(-g1)
  endif()
elseif(SOI_DEBUG_INFO STREQUAL "none")
  add_compile_options(-g0)
elseif(NOT SOI_DEBUG_INFO STREQUAL "full")
  message(FATAL_ERROR "SOI_DEBUG_INFO: '${SOI_DEBUG_INFO}'; expected full, lines or none")
endif()

find_program(SOI_CCACHE ccache)
if(SOI_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${SOI_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${SOI_CCACHE})
endif()

# Resolve the fuzz engine here, before any library is declared: under libFuzzer every target of
# the project is built with coverage instrumentation (fuzzer-no-link) and sanitizers, so the
# fuzzers see inside the parsers they drive, not just the harness.
if(SOI_FUZZ_ENGINE STREQUAL "auto")
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    set(SOI_FUZZ_ENGINE_RESOLVED libfuzzer)
  else()
    set(SOI_FUZZ_ENGINE_RESOLVED replay)
  endif()
else()
  set(SOI_FUZZ_ENGINE_RESOLVED ${SOI_FUZZ_ENGINE})
endif()
if(SOI_FUZZ_ENGINE_RESOLVED STREQUAL "libfuzzer")
  # -O1, ASan's and libFuzzer's suggested level, after the build type's -O2 (the last wins): the
  # instrumented build compiles about a sixth faster, and its programs only run tests.
  add_compile_options(-O1 -fsanitize=fuzzer-no-link,address,undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(SOI_SANITIZE_THREAD)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
if(SOI_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# soi_project_target(<target>): warnings (as errors) for code this project owns.
# Third-party headers are included as SYSTEM so their warnings never fail our build.
function(soi_project_target target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wold-style-cast -Wcast-align -Wnull-dereference
                                           -Wimplicit-fallthrough -Wformat=2)
  if(SOI_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# soi_library(<name> SOURCES ... [INCLUDE dir] [PUBLIC_LIBS ...] [PRIVATE_LIBS ...])
# Declares one component library soi_<name> (alias soi::<name>) of a module.
function(soi_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS;INCLUDE" ${ARGN})
  add_library(soi_${name} ${ARG_SOURCES})
  add_library(soi::${name} ALIAS soi_${name})
  if(ARG_INCLUDE)
    target_include_directories(soi_${name} PUBLIC ${ARG_INCLUDE})
  endif()
  target_link_libraries(soi_${name} PUBLIC ${ARG_PUBLIC_LIBS} PRIVATE ${ARG_PRIVATE_LIBS})
  soi_project_target(soi_${name})
endfunction()
