soi_library(common_config
  SOURCES yaml.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::core yaml-cpp
  PRIVATE_LIBS fmt::fmt)
add_library(soi::config ALIAS soi_common_config)
