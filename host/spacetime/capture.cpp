#include "soi/host/spacetime/capture.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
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
    Result<std::vector<image::Image>> v = media::ReadVideoFrames(cam.video, info);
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
      Result<media::AudioTrack> a = media::ReadAudio(cam.video, info);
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
  c->pans_.assign(n, geom::Vec2d::Zero());
  if (o.align_point) SOI_RETURN_IF_ERROR(c->Align(*o.align_point));
  return c;
}

Status SpacetimeCapture::Align(const geom::Vec2d& point) {
  // The point carried from the reference camera's middle frame to every camera along edges
  // between frames near the middle time, one correspondence field a hop (breadth first).
  const NavigationSpace& s = *space_;
  const double mid = 0.5 * (s.common_begin_s() + s.common_end_s());
  const double tol = 1.5 / fps_;
  const std::size_t n = rig_.cameras.size();
  const cv::Mat& f0 = frames_.at(0);
  if (!(point.x() >= 0 && point.y() >= 0 && point.x() < f0.cols && point.y() < f0.rows))
    return InvalidArgument(fmt::format("align point ({}, {}) is outside the {} x {} image",
                                       point.x(), point.y(), f0.cols, f0.rows));
  std::vector<std::optional<std::pair<nav::SampleId, geom::Vec2d>>> at(n);
  nav::SampleId start =
      s.id_of(0, std::clamp(static_cast<int>(std::lround((mid - sync_.offsets[0].offset_s) * fps_)),
                            0, static_cast<int>(frames_.size()) - 1));
  at[0] = std::make_pair(start, point);
  std::vector<int> queue = {0};
  const std::vector<nav::Edge> edges = s.edges();
  const double kx = static_cast<double>(fields_->width()) / f0.cols,
               ky = static_cast<double>(fields_->height()) / f0.rows;
  for (std::size_t q = 0; q < queue.size(); ++q) {
    const int c = queue[q];
    const auto [from, p] = *at[static_cast<std::size_t>(c)];
    for (const nav::Edge& e : edges) {
      if (e.a != from && e.b != from) continue;
      const nav::SampleId to = e.a == from ? e.b : e.a;
      const FrameRef& ft = s.frame(to);
      if (at[static_cast<std::size_t>(ft.camera)] || std::abs(ft.time_s - mid) > tol) continue;
      const Field* f = fields_->Get(from, to);
      const int fx = std::clamp(static_cast<int>(p.x() * kx), 0, fields_->width() - 1);
      const int fy = std::clamp(static_cast<int>(p.y() * ky), 0, fields_->height() - 1);
      const cv::Vec2s m = f->flow.at<cv::Vec2s>(fy, fx);
      at[static_cast<std::size_t>(ft.camera)] =
          std::make_pair(to, p + geom::Vec2d(m[0] / 16.0 / kx, m[1] / 16.0 / ky));
      queue.push_back(ft.camera);
    }
  }
  for (std::size_t c = 0; c < n; ++c) {
    if (!at[c])
      return FailedPrecondition("align: camera " + rig_.cameras[c].name +
                                " is not linked to the reference near the middle time");
    pans_[c] = at[c]->second - point;
  }
  return Status::Ok();
}

SpacetimeRenderer SpacetimeCapture::renderer() const {
  SpacetimeRenderer r(*space_, frames(), &*fields_, colours());
  r.SetPans(pans_);
  return r;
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
