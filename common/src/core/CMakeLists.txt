soi_library(common_core
  SOURCES status.cpp clock.cpp log.cpp progress.cpp packet_socket.cpp text.cpp stats.cpp
          parallel.cpp atomic_file.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS spdlog::spdlog fmt::fmt Threads::Threads)
add_library(soi::core ALIAS soi_common_core)
