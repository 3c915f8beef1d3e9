#include "soi/common/media/video_file.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

extern char** environ;

namespace soi::media {
namespace {

// The last lines a child wrote to its log: what ffmpeg said went wrong.
std::string LogTail(const std::filesystem::path& log) {
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  if (s.size() > 600) s = "..." + s.substr(s.size() - 600);
  return s.empty() ? "" : ": " + s;
}

std::filesystem::path LogPath(const char* what) {
  static std::atomic<int> counter{0};
  return std::filesystem::temp_directory_path() /
         ("soi-" + std::string(what) + "-" + std::to_string(getpid()) + "-" +
          std::to_string(counter++) + ".log");
}

// A child on one end of a pipe: `child_fd` (0: it reads what we write, 1: we read what it
// writes) is the pipe; its stderr goes to `log`.
struct Child {
  pid_t pid = -1;
  int fd = -1;  // our end
};

Result<Child> Spawn(const std::vector<std::string>& args, int child_fd,
                    const std::filesystem::path& log) {
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) return IoError("pipe: " + ErrnoText(errno));
  const int theirs = child_fd == 0 ? fds[0] : fds[1];
  const int ours = child_fd == 0 ? fds[1] : fds[0];
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, theirs, child_fd);
  posix_spawn_file_actions_addopen(&fa, 2, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (child_fd == 1) posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  close(theirs);
  if (rc != 0) {
    close(ours);
    if (rc == ENOENT) return Unavailable(args[0] + ": not found on PATH (Debian package ffmpeg)");
    return IoError("starting " + args[0] + ": " + ErrnoText(rc));
  }
  return Child{pid, ours};
}

// Waits for the child; ok on exit status 0, else the log's tail.
Status Wait(pid_t pid, const std::string& what, const std::filesystem::path& log) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  const std::string tail = LogTail(log);
  std::error_code ec;
  std::filesystem::remove(log, ec);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return Status::Ok();
  if (WIFEXITED(status) && WEXITSTATUS(status) == 127)
    return Unavailable(what + ": ffmpeg not found on PATH (Debian package ffmpeg)");
  return IoError(what + " failed (" +
                 (WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                    : std::string("killed by a signal")) +
                 ")" + tail);
}

Status WriteAll(int fd, const std::uint8_t* p, std::size_t n, const std::string& what) {
  while (n > 0) {
    const ssize_t k = ::write(fd, p, n);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return IoError(what + ": " + ErrnoText(errno));
    p += k;
    n -= static_cast<std::size_t>(k);
  }
  return Status::Ok();
}

// Reads the child's whole output.
Result<std::string> ReadAll(int fd, const std::string& what) {
  std::string out;
  std::array<char, 1 << 16> buf{};
  for (;;) {
    const ssize_t k = ::read(fd, buf.data(), buf.size());
    if (k < 0 && errno == EINTR) continue;
    if (k < 0) return IoError(what + ": " + ErrnoText(errno));
    if (k == 0) break;
    out.append(buf.data(), static_cast<std::size_t>(k));
  }
  return out;
}

// Runs a child that writes to us and returns all it wrote.
Result<std::string> RunAndRead(const std::vector<std::string>& args, const std::string& what) {
  const std::filesystem::path log = LogPath("media");
  SOI_ASSIGN_OR_RETURN(Child c, Spawn(args, 1, log));
  Result<std::string> out = ReadAll(c.fd, what);
  close(c.fd);
  SOI_RETURN_IF_ERROR(Wait(c.pid, what, log));
  return out;
}

double ParseRate(const std::string& r) {
  const auto slash = r.find('/');
  if (slash == std::string::npos) return std::atof(r.c_str());
  const double den = std::atof(r.c_str() + slash + 1);
  return den > 0 ? std::atof(r.substr(0, slash).c_str()) / den : 0;
}

std::string RateText(double fps) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", fps);
  return b;
}

void PutLe(std::string& s, std::uint32_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

}  // namespace

Status WriteWav(const std::filesystem::path& path, const AudioTrack& track) {
  if (track.rate <= 0) return InvalidArgument("WriteWav: sample rate must be positive");
  const auto n = static_cast<std::uint32_t>(track.samples.size());
  std::string h = "RIFF";
  PutLe(h, 36 + 2 * n, 4);
  h += "WAVEfmt ";
  PutLe(h, 16, 4);
  PutLe(h, 1, 2);  // PCM
  PutLe(h, 1, 2);  // mono
  PutLe(h, static_cast<std::uint32_t>(track.rate), 4);
  PutLe(h, static_cast<std::uint32_t>(track.rate) * 2, 4);
  PutLe(h, 2, 2);
  PutLe(h, 16, 2);
  h += "data";
  PutLe(h, 2 * n, 4);
  for (float s : track.samples) {
    const double c = std::clamp(static_cast<double>(s), -1.0, 1.0);
    PutLe(h, static_cast<std::uint16_t>(static_cast<std::int16_t>(std::lround(c * 32767))), 2);
  }
  std::ofstream out(path, std::ios::binary);
  out.write(h.data(), static_cast<std::streamsize>(h.size()));
  if (!out) return IoError(path.string() + ": cannot write");
  return Status::Ok();
}

VideoWriter::VideoWriter(pid_t pid, int fd, std::filesystem::path out, std::filesystem::path log,
                         int w, int h)
    : pid_(pid), fd_(fd), out_(std::move(out)), log_(std::move(log)), width_(w), height_(h) {}

VideoWriter::VideoWriter(VideoWriter&& o) noexcept
    : pid_(o.pid_),
      fd_(o.fd_),
      out_(std::move(o.out_)),
      log_(std::move(o.log_)),
      width_(o.width_),
      height_(o.height_) {
  o.pid_ = -1;
  o.fd_ = -1;
}

VideoWriter::~VideoWriter() {
  (void)Finish();
}

Result<VideoWriter> VideoWriter::Open(const std::filesystem::path& out, int width, int height,
                                      double fps, const VideoWriterOptions& o) {
  if (width < 2 || height < 2 || !(fps > 0))
    return InvalidArgument("video writer: size must be at least 2 x 2 and fps positive");
  // A closed pipe must fail the write, not kill the process.
  static_cast<void>(std::signal(SIGPIPE, SIG_IGN));
  std::vector<std::string> args = {"ffmpeg",
                                   "-y",
                                   "-nostdin",
                                   "-loglevel",
                                   "error",
                                   "-f",
                                   "rawvideo",
                                   "-pix_fmt",
                                   "rgb24",
                                   "-s",
                                   std::to_string(width) + "x" + std::to_string(height),
                                   "-r",
                                   RateText(fps),
                                   "-i",
                                   "-"};
  if (!o.audio_wav.empty()) {
    args.insert(args.end(), {"-i", o.audio_wav.string(), "-c:a", "pcm_s16le"});
  }
  args.insert(args.end(),
              {"-c:v", o.codec, "-pix_fmt", "yuv420p", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"});
  if (o.codec == "libx264" || o.codec == "libx265") {
    args.insert(args.end(), {"-crf", std::to_string(o.crf), "-preset", o.preset});
  }
  args.push_back(out.string());
  const std::filesystem::path log = LogPath("video-writer");
  SOI_ASSIGN_OR_RETURN(Child c, Spawn(args, 0, log));
  return VideoWriter(c.pid, c.fd, out, log, width, height);
}

Status VideoWriter::Write(const image::Image& rgb) {
  if (fd_ < 0) return FailedPrecondition("video writer: " + out_.string() + " is finished");
  if (rgb.format() != image::PixelFormat::kRgb8 || rgb.width() != width_ ||
      rgb.height() != height_) {
    return InvalidArgument("video writer: " + out_.string() + " takes RGB8 frames of " +
                           std::to_string(width_) + " x " + std::to_string(height_));
  }
  for (int y = 0; y < rgb.height(); ++y) {
    Status s =
        WriteAll(fd_, rgb.row(y), static_cast<std::size_t>(width_) * 3, "writing " + out_.string());
    if (!s.ok()) {
      Status f = Finish();
      return f.ok() ? s : f;
    }
  }
  return Status::Ok();
}

Status VideoWriter::Finish() {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
  if (pid_ < 0) return Status::Ok();
  const pid_t pid = pid_;
  pid_ = -1;
  return Wait(pid, "encoding " + out_.string(), log_);
}

Result<VideoInfo> ProbeVideo(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) return NotFound(path.string() + ": no such video file");
  SOI_ASSIGN_OR_RETURN(std::string text,
                       RunAndRead({"ffprobe", "-v", "error", "-print_format", "json",
                                   "-show_streams", "-count_packets", path.string()},
                                  "probing " + path.string()));
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.contains("streams") || !j["streams"].is_array())
    return Corrupt(path.string() + ": ffprobe's answer is not the JSON expected");
  VideoInfo info;
  bool video = false;
  for (const nlohmann::json& s : j["streams"]) {
    const std::string type = s.value("codec_type", "");
    if (type == "video" && !video) {
      video = true;
      info.width = s.value("width", 0);
      info.height = s.value("height", 0);
      info.fps = ParseRate(s.value("r_frame_rate", "0/1"));
      info.video_codec = s.value("codec_name", "");
      info.frames = std::atoll(s.value("nb_read_packets", "0").c_str());
    } else if (type == "audio" && !info.has_audio) {
      info.has_audio = true;
      info.audio_rate = std::atoi(s.value("sample_rate", "0").c_str());
      info.audio_codec = s.value("codec_name", "");
    }
  }
  if (!video) return InvalidArgument(path.string() + ": has no video stream");
  if (info.width <= 0 || info.height <= 0 || !(info.fps > 0))
    return Corrupt(path.string() + ": the video stream has no size or frame rate");
  return info;
}

Result<std::vector<image::Image>> ReadVideoFrames(const std::filesystem::path& path, int width,
                                                  int height) {
  SOI_ASSIGN_OR_RETURN(VideoInfo info, ProbeVideo(path));
  return ReadVideoFrames(path, info, width, height);
}

Result<std::vector<image::Image>> ReadVideoFrames(const std::filesystem::path& path,
                                                  const VideoInfo& info, int width, int height) {
  const int w = width > 0 ? width : info.width;
  const int h = height > 0 ? height : info.height;
  std::vector<std::string> args = {"ffmpeg", "-nostdin",    "-loglevel", "error",
                                   "-i",     path.string(), "-map",      "0:v:0"};
  if (w != info.width || h != info.height) {
    args.insert(args.end(),
                {"-vf", "scale=" + std::to_string(w) + ":" + std::to_string(h) + ":flags=area"});
  }
  args.insert(args.end(), {"-f", "rawvideo", "-pix_fmt", "rgb24", "-"});
  const std::string what = "decoding " + path.string();
  const std::filesystem::path log = LogPath("media");
  SOI_ASSIGN_OR_RETURN(Child c, Spawn(args, 1, log));
  // Frames are read from the pipe straight into their images (no copy of the whole video).
  const std::size_t frame_bytes = static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3;
  std::vector<image::Image> frames;
  std::size_t partial = 0;
  Status read_status = Status::Ok();
  for (;;) {
    image::Image f(w, h, image::PixelFormat::kRgb8);
    std::size_t got = 0;
    for (int y = 0; y < h && read_status.ok(); ++y) {
      std::size_t row = 0;
      while (row < static_cast<std::size_t>(w) * 3) {
        const ssize_t k = ::read(c.fd, f.row(y) + row, static_cast<std::size_t>(w) * 3 - row);
        if (k < 0 && errno == EINTR) continue;
        if (k < 0) read_status = IoError(what + ": " + ErrnoText(errno));
        if (k <= 0) break;
        row += static_cast<std::size_t>(k);
      }
      got += row;
      if (row < static_cast<std::size_t>(w) * 3) break;
    }
    if (got == frame_bytes) {
      frames.push_back(std::move(f));
      continue;
    }
    partial = got;
    break;
  }
  close(c.fd);
  SOI_RETURN_IF_ERROR(Wait(c.pid, what, log));
  SOI_RETURN_IF_ERROR(read_status);
  if (partial != 0) {
    return Corrupt(path.string() + ": decoded " +
                   std::to_string(frames.size() * frame_bytes + partial) +
                   " bytes, not a whole number of " + std::to_string(w) + " x " +
                   std::to_string(h) + " RGB frames");
  }
  return frames;
}

Result<AudioTrack> ReadAudio(const std::filesystem::path& path, int rate) {
  SOI_ASSIGN_OR_RETURN(VideoInfo info, ProbeVideo(path));
  return ReadAudio(path, info, rate);
}

Result<AudioTrack> ReadAudio(const std::filesystem::path& path, const VideoInfo& info, int rate) {
  if (!info.has_audio) return NotFound(path.string() + ": has no audio stream");
  SOI_ASSIGN_OR_RETURN(
      std::string raw,
      RunAndRead({"ffmpeg", "-nostdin", "-loglevel", "error", "-i", path.string(), "-map", "0:a:0",
                  "-ac", "1", "-ar", std::to_string(rate), "-f", "f32le", "-"},
                 "decoding the audio of " + path.string()));
  AudioTrack t;
  t.rate = rate;
  t.samples.resize(raw.size() / sizeof(float));
  std::memcpy(t.samples.data(), raw.data(), t.samples.size() * sizeof(float));
  return t;
}

}  // namespace soi::media
