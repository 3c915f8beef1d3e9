# common media: video files with audio through ffmpeg on pipes (writer, probe, frame and audio
# readers) and WAV writing. The tests run ffmpeg and ffprobe (Debian package ffmpeg).
soi_gtest(media_unit_tests LABEL unit
  SOURCES unit/common/media_video_file_test.cpp
  LIBS soi::media soi::image soi::opencv)
