#include "soi/host/spacetime/capture.hpp"

#include <fmt/format.h>

#include <chrono>
#include <opencv2/imgproc.hpp>

#include "soi/common/media/video_file.hpp"

namespace soi::spacetime {
namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

Result<std::unique_ptr<SpacetimeCapture>> SpacetimeCapture::Load(
    const std::filesystem::path& dir, const CaptureOptions& o,
    const std::function<void(const std::string&, int, int)>& on_progress) {
  auto c = std::unique_ptr<SpacetimeCapture>(new SpacetimeCapture);
  SOI_ASSIGN_OR_RETURN(c->rig_, LoadRig(dir));
  const std::size_t n = c->rig_.cameras.size();
  // Decode every video; all must share one size (the frames are warped into each other).
  auto t0 = std::chrono::steady_clock::now();
  std::vector<std::vector<image::Image>> videos(n);
  std::vector<media::AudioTrack> tracks(n);
  std::vector<int> counts(n);
  std::vector<double> fps(n);
  for (std::size_t i = 0; i < n; ++i) {
    const RigCameraEntry& cam = c->rig_.cameras[i];
    SOI_ASSIGN_OR_RETURN(media::VideoInfo info, media::ProbeVideo(cam.video));
    Result<std::vector<image::Image>> v = media::ReadVideoFrames(cam.video);
    if (!v.ok()) return v.status().WithContext("camera " + cam.name);
    if (v->empty()) return Corrupt(cam.video.string() + ": holds no frames");
    if (o.max_frames > 0 && static_cast<int>(v->size()) > o.max_frames)
      v->resize(static_cast<std::size_t>(o.max_frames));
    if (i > 0 &&
        ((*v)[0].width() != videos[0][0].width() || (*v)[0].height() != videos[0][0].height()))
      return InvalidArgument(
          fmt::format("{}: {} x {} frames, but {} has {} x {}; the cameras must "
                      "share one image size",
                      cam.video.string(), (*v)[0].width(), (*v)[0].height(),
                      c->rig_.cameras[0].name, videos[0][0].width(), videos[0][0].height()));
    videos[i] = std::move(*v);
    counts[i] = static_cast<int>(videos[i].size());
    fps[i] = info.fps;
    if (!o.offsets) {
      if (!info.has_audio)
        return FailedPrecondition(
            cam.video.string() +
            ": has no audio track, so its time offset cannot be measured from a clap (the "
            "trajectory method of [MSMP08] is not implemented); give the offsets instead");
      Result<media::AudioTrack> a = media::ReadAudio(cam.video);
      if (!a.ok()) return a.status().WithContext("camera " + cam.name);
      tracks[i] = std::move(*a);
    }
    if (on_progress) on_progress("decode", static_cast<int>(i + 1), static_cast<int>(n));
  }
  c->fps_ = fps[0];
  c->times_.decode_s = Since(t0);
  t0 = std::chrono::steady_clock::now();
  if (o.offsets) {
    if (o.offsets->size() != n)
      return InvalidArgument(fmt::format("{} offsets given for {} cameras", o.offsets->size(), n));
    for (std::size_t i = 0; i < n; ++i) {
      TimeOffset t;
      t.camera = c->rig_.cameras[i].name;
      t.offset_s = (*o.offsets)[i];
      c->sync_.offsets.push_back(t);
    }
    c->sync_.travel_time_corrected = true;
  } else {
    SOI_ASSIGN_OR_RETURN(c->sync_, EstimateTimeOffsets(tracks, c->rig_, o.sync));
  }
  c->times_.sync_s = Since(t0);
  t0 = std::chrono::steady_clock::now();
  SOI_ASSIGN_OR_RETURN(NavigationSpace space,
                       NavigationSpace::Build(c->rig_, counts, fps, c->sync_, o.navigation));
  c->space_.emplace(std::move(space));
  c->frames_.resize(c->space_->frame_count());
  for (nav::SampleId id = 0; id < c->frames_.size(); ++id) {
    const FrameRef& f = c->space_->frame(id);
    c->frames_[id] =
        videos[static_cast<std::size_t>(f.camera)][static_cast<std::size_t>(f.index)].AsMat();
  }
  c->times_.navigation_s = Since(t0);
  t0 = std::chrono::steady_clock::now();
  SOI_ASSIGN_OR_RETURN(
      CorrespondenceFields fields,
      CorrespondenceFields::Compute(*c->space_, c->frames(), c->space_->spacing_deg(), o.flow,
                                    [&](int d, int t) {
                                      if (on_progress) on_progress("correspondence fields", d, t);
                                    }));
  c->fields_.emplace(std::move(fields));
  c->times_.flow_s = Since(t0);
  t0 = std::chrono::steady_clock::now();
  if (o.colour_correction) {
    SOI_ASSIGN_OR_RETURN(ColourCorrection cc,
                         EstimateColourCorrection(*c->space_, c->frames(), *c->fields_, o.colour));
    c->colours_.emplace(std::move(cc));
  }
  c->times_.colour_s = Since(t0);
  return c;
}

SpacetimeRenderer SpacetimeCapture::renderer() const {
  return SpacetimeRenderer(*space_, frames(), &*fields_, colours());
}

Result<NavPoint> SpacetimeCapture::PointBetween(const std::vector<std::string>& cameras,
                                                const std::vector<double>& weights,
                                                double time_s) const {
  if (cameras.empty() || cameras.size() != weights.size())
    return InvalidArgument("a place between cameras needs one weight per camera");
  NavPoint p;
  p.time_s = time_s;
  for (std::size_t k = 0; k < cameras.size(); ++k) {
    int found = -1;
    for (std::size_t c = 0; c < rig_.cameras.size(); ++c)
      if (rig_.cameras[c].name == cameras[k]) found = static_cast<int>(c);
    if (found < 0) return NotFound("no camera '" + cameras[k] + "' in the rig");
    const geom::Vec2d uv = space_->camera_coords(found);
    p.u += weights[k] * uv.x();
    p.v += weights[k] * uv.y();
  }
  return p;
}

std::string SpacetimeCapture::Summary() const {
  std::string s =
      fmt::format("{} cameras ({}), {} frames at {:g} Hz, {} x {}\n", rig_.cameras.size(),
                  rig_.layout, frames_.size(), fps_, frames_[0].cols, frames_[0].rows);
  s += sync_.ToString();
  s += space_->Describe() + "\n";
  s += fields_->Summary() + "\n";
  if (colours_) s += colours_->ToString();
  s += fmt::format(
      "times: decode {:.1f} s, offsets {:.2f} s, navigation space {:.2f} s, fields {:.1f} s, "
      "colour "
      "{:.2f} s\n",
      times_.decode_s, times_.sync_s, times_.navigation_s, times_.flow_s, times_.colour_s);
  return s;
}

}  // namespace soi::spacetime
