#include <cstdio>
#include <optional>

#include "soi/common/core/progress.hpp"
#include "soi/common/image/png.hpp"
#include "soi/common/media/video_file.hpp"
#include "soi/host/viewer/walk.hpp"

namespace soi::viewer {
namespace {

bool IsVideo(const std::filesystem::path& p) {
  const std::string e = p.extension().string();
  return e == ".mp4" || e == ".mkv" || e == ".webm";
}

}  // namespace

Result<HeadlessSummary> RenderPath(ViewSource& source, const std::vector<PathSample>& path,
                                   const HeadlessOptions& options,
                                   const std::filesystem::path& out) {
  if (path.empty()) return InvalidArgument("headless walk: the path has no samples");
  std::optional<media::VideoWriter> video;
  if (IsVideo(out)) {
    media::VideoWriterOptions vo;
    vo.crf = 20;
    if (out.extension() == ".webm") vo.codec = "libvpx-vp9";
    SOI_ASSIGN_OR_RETURN(
        media::VideoWriter w,
        media::VideoWriter::Open(out, options.width, options.height, options.fps, vo));
    video.emplace(std::move(w));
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
