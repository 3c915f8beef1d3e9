soi_library(common_scene
  SOURCES floor.cpp stages.cpp scene.cpp load.cpp find.cpp object_mesh.cpp motion.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::config soi::geometry
  PRIVATE_LIBS fmt::fmt)
add_library(soi::scene ALIAS soi_common_scene)
