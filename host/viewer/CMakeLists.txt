# viewer: the walkthrough viewer (`soi walk`): the walk state machine, the view sources (a
# capture dataset, or a compressed sea through the prefetcher's cut), the headless path renderer
# (PNG frames or ffmpeg video) and the SDL2/OpenGL/ImGui shell.
find_package(SDL2 REQUIRED)
find_package(OpenGL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
soi_library(host_viewer
  SOURCES walk_state.cpp planar_view.cpp capture_source.cpp sea_source.cpp headless.cpp shell.cpp
    spacetime_view.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::spacetime soi::scene soi::navspace soi::image soi::camera soi::geometry soi::core
  PRIVATE_LIBS soi::media soi::prefetch soi::serve soi::sea soi::render soi::features soi::dataset yaml-cpp PkgConfig::IMGUI SDL2::SDL2
    OpenGL::GL Threads::Threads)
add_library(soi::viewer ALIAS soi_host_viewer)
# ImGui's headers are third-party: keep their warnings out of the build's errors.
target_include_directories(soi_host_viewer SYSTEM PRIVATE ${IMGUI_INCLUDE_DIRS})
set_source_files_properties(capture_source.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
