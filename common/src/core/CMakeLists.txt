soi_library(common_core
  SOURCES status.cpp
  INCLUDE ${SOI_COMMON_INCLUDE})
add_library(soi::core ALIAS soi_common_core)
