# demo: the controller of `soi demo` (the main job on a simulated scene, end to end) and the
# processes it runs. soi-sim, soi-cartd and every host stage run as programs, so this links no
# simulator; the cart only through its API client.
soi_library(host_demo
  SOURCES controller.cpp process.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::core
  PRIVATE_LIBS soi::cart_api soi::dataset soi::scene soi::camera soi::report
               nlohmann_json::nlohmann_json)
add_library(soi::demo ALIAS soi_host_demo)
