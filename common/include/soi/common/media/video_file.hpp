// Video files with an audio track: what the dynamic-scene cameras write and the spacetime
// pipeline reads (docs/spacetime.md). Debian's ffmpeg does the coding (H.264 in Matroska with
// 16-bit PCM audio by default); this component runs it as a child process on pipes, so no
// program links libav* and a missing ffmpeg is one clear error. WAV files are written by hand
// (a 44-byte header before PCM samples needs no library).
//
// Not synchronised: one writer or reader per thread.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/image/image.hpp"

namespace soi::media {

// Mono audio: samples in [-1, 1] at `rate` per second.
struct AudioTrack {
  int rate = 48000;
  std::vector<float> samples;
  double duration() const { return rate > 0 ? static_cast<double>(samples.size()) / rate : 0; }
};

// 16-bit PCM WAV (mono). Samples outside [-1, 1] are clipped.
Status WriteWav(const std::filesystem::path& path, const AudioTrack& track);

struct VideoWriterOptions {
  std::string codec = "libx264";  // an ffmpeg encoder name
  int crf = 14;                   // quality (lower is better); x264/x265 scale
  std::string preset = "fast";
  // A WAV file muxed as the audio track ("" = no audio); kept as 16-bit PCM, not re-encoded, so
  // that markers keep their sample positions exactly.
  std::filesystem::path audio_wav;
};

// Raw RGB frames piped into ffmpeg. Odd sizes are padded to even (yuv420p needs it).
class VideoWriter {
 public:
  static Result<VideoWriter> Open(const std::filesystem::path& out, int width, int height,
                                  double fps, const VideoWriterOptions& options = {});
  VideoWriter(VideoWriter&& o) noexcept;
  VideoWriter& operator=(VideoWriter&&) = delete;
  VideoWriter(const VideoWriter&) = delete;
  ~VideoWriter();

  // `rgb` must be kRgb8 of the opened size.
  Status Write(const image::Image& rgb);
  // Closes the pipe and waits for ffmpeg; errors say what ffmpeg reported (its stderr's tail).
  Status Finish();

 private:
  VideoWriter(pid_t pid, int fd, std::filesystem::path out, std::filesystem::path log, int w,
              int h);
  pid_t pid_ = -1;
  int fd_ = -1;
  std::filesystem::path out_, log_;
  int width_ = 0, height_ = 0;
};

struct VideoInfo {
  int width = 0, height = 0;
  double fps = 0;           // the stream's frame rate (r_frame_rate)
  std::int64_t frames = 0;  // counted by decoding when the container does not say
  bool has_audio = false;
  int audio_rate = 0;
  std::string video_codec, audio_codec;
};

// ffprobe's account of the file's first video and audio streams. Errors name the file.
Result<VideoInfo> ProbeVideo(const std::filesystem::path& path);

// Every frame (kRgb8), optionally scaled to width x height (0 = as stored). Errors name the file.
Result<std::vector<image::Image>> ReadVideoFrames(const std::filesystem::path& path, int width = 0,
                                                  int height = 0);
// The same with the file already probed (ProbeVideo reads every packet: once is enough).
Result<std::vector<image::Image>> ReadVideoFrames(const std::filesystem::path& path,
                                                  const VideoInfo& info, int width = 0,
                                                  int height = 0);

// The first audio stream, downmixed to mono at `rate`. kNotFound when the file has no audio.
Result<AudioTrack> ReadAudio(const std::filesystem::path& path, int rate = 48000);
Result<AudioTrack> ReadAudio(const std::filesystem::path& path, const VideoInfo& info,
                             int rate = 48000);

}  // namespace soi::media
