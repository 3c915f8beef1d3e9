# The demo controller (`soi demo`'s work, host/demo): its options, finding its programs, and a
# failing stage reported by name (a whole demo is the browser test's, tests/browser.cmake).
if(TARGET soi::demo AND TARGET soi-sim)
  soi_gtest(demo_controller_tests LABEL unit TIMEOUT 300
    SOURCES unit/host/demo_controller_test.cpp
    LIBS soi::demo)
  target_compile_definitions(demo_controller_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes"
                                                           SOI_EXE="$<TARGET_FILE:soi>"
                                                           SOI_SIM_EXE="$<TARGET_FILE:soi-sim>")
  add_dependencies(demo_controller_tests soi soi-sim)
endif()

# The whole demo on the hard built-in scenes (tests/hil/hard_scenes_test.cpp): the CI sample
# (hil) runs the quickest (facing_own_tags, which must stop with a clear word in about 12 s; a
# scene that captures takes minutes of real time, and browser_demo_report already runs a whole
# demo), `scripts/hard-scenes` all of them (label hard-scenes, about 50 minutes).
if(TARGET soi::demo AND TARGET soi AND TARGET soi-sim AND TARGET soi-cartd)
  foreach(kind sample all)
    if(kind STREQUAL "sample")
      set(scenes "facing_own_tags")
      set(label hil)
      set(timeout 900)
    else()
      set(scenes "l_room,l_room_own_tags,corridor,collinear_own_tags,collinear,facing_own_tags,facing,alcove")
      set(label hard-scenes)
      set(timeout 1800)
    endif()
    soi_gtest(hard_scenes_${kind}_tests LABEL ${label} TIMEOUT ${timeout} SERIAL
      SOURCES hil/hard_scenes_test.cpp
      LIBS soi::demo nlohmann_json::nlohmann_json)
    target_compile_definitions(hard_scenes_${kind}_tests PRIVATE
      SOI_HARD_SCENES="${scenes}" SOI_EXE="$<TARGET_FILE:soi>"
      SOI_SIM_EXE="$<TARGET_FILE:soi-sim>" SOI_CARTD_EXE="$<TARGET_FILE:soi-cartd>")
    add_dependencies(hard_scenes_${kind}_tests soi soi-sim soi-cartd)
  endforeach()
endif()
