// A multi-video capture made ready to render (docs/spacetime.md): rig.json read, the videos
// decoded, the time offsets from the audio (or given), the navigation space, the correspondence
// fields of every edge and the colour correction. Each step's wall time is kept for the reports
// (error against run time).
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/host/spacetime/colour.hpp"
#include "soi/host/spacetime/correspondence.hpp"
#include "soi/host/spacetime/navigation.hpp"
#include "soi/host/spacetime/render.hpp"
#include "soi/host/spacetime/rig.hpp"
#include "soi/host/spacetime/sync.hpp"

namespace soi::spacetime {

struct CaptureOptions {
  SyncOptions sync;
  // Offsets given instead of measured (seconds, one per camera, reference 0): cameras without
  // audio, or a test's synchronised rig.
  std::optional<std::vector<double>> offsets;
  NavigationOptions navigation;
  FlowOptions flow;
  bool colour_correction = true;
  ColourOptions colour;
  // Spatial alignment (Section 4.5): a point of the reference camera's image (pixels, at the
  // middle of the common time span) that every camera's images are panned to coincide on.
  std::optional<geom::Vec2d> align_point;
  int max_frames = 0;  // per camera; 0 = all
};

struct StageTimes {
  double decode_s = 0, sync_s = 0, navigation_s = 0, flow_s = 0, colour_s = 0;
};

class SpacetimeCapture {
 public:
  // `on_progress(stage, done, total)`.
  static Result<std::unique_ptr<SpacetimeCapture>> Load(
      const std::filesystem::path& dir, const CaptureOptions& options,
      const std::function<void(const std::string&, int, int)>& on_progress = {});

  const Rig& rig() const { return rig_; }
  const SyncResult& sync() const { return sync_; }
  const NavigationSpace& space() const { return *space_; }
  const CorrespondenceFields& fields() const { return *fields_; }
  const ColourCorrection* colours() const { return colours_ ? &*colours_ : nullptr; }
  const cv::Mat& frame(nav::SampleId id) const { return frames_.at(id); }
  FrameSource frames() const {
    return [this](nav::SampleId id) -> const cv::Mat& { return frames_.at(id); };
  }
  SpacetimeRenderer renderer() const;
  // Per-camera panning offsets (pixels; all zero without an align_point).
  const std::vector<geom::Vec2d>& pans() const { return pans_; }
  const StageTimes& times() const { return times_; }
  double fps() const { return fps_; }
  std::string Summary() const;

  // The navigation point of a place between cameras (by name, with weights) at a time.
  Result<NavPoint> PointBetween(const std::vector<std::string>& cameras,
                                const std::vector<double>& weights, double time_s) const;

 private:
  Status Align(const geom::Vec2d& point);
  Rig rig_;
  SyncResult sync_;
  std::optional<NavigationSpace> space_;
  std::optional<CorrespondenceFields> fields_;
  std::optional<ColourCorrection> colours_;
  std::vector<cv::Mat> frames_;  // by navigation-space id
  std::vector<geom::Vec2d> pans_;
  StageTimes times_;
  double fps_ = 0;
};

}  // namespace soi::spacetime
