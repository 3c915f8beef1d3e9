#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>

#include "soi/common/core/progress.hpp"
#include "soi/common/image/png.hpp"
#include "soi/host/viewer/walk.hpp"

namespace soi::viewer {
namespace {

bool IsVideo(const std::filesystem::path& p) {
  const std::string e = p.extension().string();
  return e == ".mp4" || e == ".mkv" || e == ".webm";
}

// ffmpeg reading raw RGB frames from a pipe. Owns the child and the pipe's write end.
class FfmpegPipe {
 public:
  static Result<FfmpegPipe> Start(const std::filesystem::path& out, int w, int h, double fps) {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) return IoError("pipe: " + ErrnoText(errno));
    const std::string size = std::to_string(w) + "x" + std::to_string(h);
    const std::string rate = std::to_string(fps);
    const std::string file = out.string();
    const pid_t pid = fork();
    if (pid < 0) {
      close(fds[0]);
      close(fds[1]);
      return IoError("fork: " + ErrnoText(errno));
    }
    if (pid == 0) {
      dup2(fds[0], STDIN_FILENO);
      const char* argv[] = {
          "ffmpeg",     "-y",    "-loglevel", "error",      "-f",  "rawvideo",
          "-pix_fmt",   "rgb24", "-s",        size.c_str(), "-r",  rate.c_str(),
          "-i",         "-",     "-pix_fmt",  "yuv420p",    "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2",
          file.c_str(), nullptr};
      execvp("ffmpeg", const_cast<char* const*>(argv));
      _exit(127);
    }
    close(fds[0]);
    return FfmpegPipe(pid, fds[1]);
  }
  FfmpegPipe(FfmpegPipe&& o) noexcept : pid_(o.pid_), fd_(o.fd_) { o.pid_ = -1, o.fd_ = -1; }
  FfmpegPipe& operator=(FfmpegPipe&&) = delete;
  ~FfmpegPipe() { (void)Finish(); }

  Status Write(const image::Image& rgb) {
    for (int y = 0; y < rgb.height(); ++y) {
      const std::uint8_t* p = rgb.row(y);
      std::size_t left = static_cast<std::size_t>(rgb.width()) * 3;
      while (left > 0) {
        const ssize_t n = ::write(fd_, p, left);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return IoError("ffmpeg pipe: " + ErrnoText(errno));
        p += n;
        left -= static_cast<std::size_t>(n);
      }
    }
    return Status::Ok();
  }
  Status Finish() {
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
    if (pid_ < 0) return Status::Ok();
    int status = 0;
    while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    pid_ = -1;
    if (WIFEXITED(status) && WEXITSTATUS(status) == 127)
      return Unavailable("ffmpeg: not found on PATH (Debian package ffmpeg)");
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
      return IoError("ffmpeg failed (exit status " + std::to_string(WEXITSTATUS(status)) + ")");
    return Status::Ok();
  }

 private:
  FfmpegPipe(pid_t pid, int fd) : pid_(pid), fd_(fd) {}
  pid_t pid_;
  int fd_;
};

}  // namespace

Result<HeadlessSummary> RenderPath(ViewSource& source, const std::vector<PathSample>& path,
                                   const HeadlessOptions& options,
                                   const std::filesystem::path& out) {
  if (path.empty()) return InvalidArgument("headless walk: the path has no samples");
  std::optional<FfmpegPipe> video;
  if (IsVideo(out)) {
    // A closed pipe must fail the write, not kill the process.
    static_cast<void>(std::signal(SIGPIPE, SIG_IGN));  // the old disposition is not restored
    SOI_ASSIGN_OR_RETURN(FfmpegPipe p,
                         FfmpegPipe::Start(out, options.width, options.height, options.fps));
    video.emplace(std::move(p));
  } else {
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) return IoError("creating " + out.string() + ": " + ec.message());
  }
  HeadlessSummary summary;
  ProgressOptions po;
  po.unit = "frames";
  std::optional<ProgressReporter> progress;
  if (options.progress) {
    progress.emplace("walk", static_cast<std::int64_t>(path.size()), ProgressOutput::Stderr(),
                     SteadyClock::Instance(), po);
  }
  for (std::size_t i = 0; i < path.size(); ++i) {
    // The walking velocity between samples, for a source that prefetches ahead of the viewer.
    geom::Vec2d velocity = geom::Vec2d::Zero();
    if (path.size() > 1) {
      const std::size_t a = i + 1 < path.size() ? i : i - 1;
      const double dt = path[a + 1].t_s - path[a].t_s;
      if (dt > 0) {
        velocity =
            geom::Vec2d(path[a + 1].pose.x - path[a].pose.x, path[a + 1].pose.y - path[a].pose.y) /
            dt;
      }
    }
    Result<RenderedView> view =
        source.Render(path[i].pose, options.width, options.height, velocity);
    if (!view.ok()) {
      return Status(view.status().code(),
                    "path sample " + std::to_string(i) + ": " + view.status().message());
    }
    summary.clamped += view->clamped;
    summary.degraded += view->missing > 0;
    summary.mean_covered += view->covered;
    if (video) {
      SOI_RETURN_IF_ERROR(video->Write(view->rgb));
    } else {
      char name[32];
      std::snprintf(name, sizeof name, "frame_%05zu.png", i);
      SOI_RETURN_IF_ERROR(image::WritePng(out / name, view->rgb));
    }
    ++summary.frames;
    if (progress) progress->Add();
  }
  if (video) SOI_RETURN_IF_ERROR(video->Finish());
  if (progress) progress->Finish();
  summary.mean_covered /= static_cast<double>(summary.frames);
  summary.prefetch = source.Prefetch();
  return summary;
}

}  // namespace soi::viewer
