# media: video files with audio (ffmpeg as a child process on pipes) and WAV writing.
soi_library(common_media
  SOURCES video_file.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::image
  PRIVATE_LIBS nlohmann_json::nlohmann_json)
add_library(soi::media ALIAS soi_common_media)
