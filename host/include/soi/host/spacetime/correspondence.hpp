// Dense correspondence fields for every edge of the navigation space (Section 4.4): for an edge
// between frames i and j, m_ij maps every pixel of frame i to where it is in frame j (and m_ji
// back). They are estimated with OpenCV's DIS optical flow at a reduced resolution (the seed
// downsamples to 480 x 270 first), in both directions, and a forward-backward check marks the
// pixels whose two fields disagree (occluded in the other frame, or a wrong match).
//
// The seed's limits are checked and reported per edge: cameras more than 15 degrees apart, or
// correspondences longer than 10 % of the image's linear size, interpolate poorly.
//
// Storage: 16-bit fixed point (1/16 pixel at the flow's resolution) and one byte of
// reliability per pixel: about 5 bytes a pixel per directed field, in memory or in a file that
// is mapped back (FlowOptions::store; what a minute of video needs).
//
// Thread-safety: Compute fills the set; afterwards it is read-only and safe to share.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <unordered_map>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/host/spacetime/navigation.hpp"

namespace soi::spacetime {

struct FlowOptions {
  // DIS preset: ultrafast, fast or medium (cv::DISOpticalFlow's).
  std::string preset = "medium";
  // Flow resolution over the frames' (0, 1]; 0: the seed's choice, frames reduced to at most
  // 480 pixels wide.
  double scale = 0;
  // Forward-backward disagreement (flow pixels) above which a pixel is unreliable.
  double fb_tolerance = 1.0;
  double max_angle_deg = 15;      // the seed's limit between cameras
  double max_motion_frac = 0.10;  // the seed's limit on correspondence length
  // Where the fields are kept: "" in memory; otherwise this file, written as the fields are
  // computed and then mapped read-only (memory then holds only what rendering touches).
  std::filesystem::path store;
  Status Validate() const;
};

// One directed field at the flow resolution.
struct Field {
  cv::Mat flow;          // CV_16SC2, 1/16 pixel
  cv::Mat reliable;      // CV_8U, 255 where forward and backward agree
  float max_motion = 0;  // longest reliable correspondence, flow pixels
};

struct EdgeReport {
  nav::Edge edge;
  double angle_deg = 0;      // between the two frames' cameras (0 for a time edge)
  double motion_frac = 0;    // longest reliable correspondence over the image's larger side
  double reliable_frac = 0;  // pixels passing the forward-backward check (both directions)
  bool beyond_limits = false;
};

class CorrespondenceFields {
 public:
  // Frames by navigation-space id (kRgb8 or gray cv::Mat, any size: resized to the flow's).
  using FrameSource = std::function<const cv::Mat&(nav::SampleId)>;
  static Result<CorrespondenceFields> Compute(const NavigationSpace& space,
                                              const FrameSource& frames, double camera_spacing_deg,
                                              const FlowOptions& options,
                                              const std::function<void(int, int)>& on_edge = {});

  // m_ij; nullptr when i and j share no edge (or are one vertex).
  const Field* Get(nav::SampleId i, nav::SampleId j) const;
  int width() const { return width_; }
  int height() const { return height_; }
  double seconds_per_edge() const { return seconds_per_edge_; }
  const std::vector<EdgeReport>& reports() const { return reports_; }
  std::size_t bytes() const;
  const std::filesystem::path& store() const { return store_; }  // "" in memory
  std::string Summary() const;

 private:
  Status Map(const std::filesystem::path& file,
             const std::vector<std::pair<std::uint64_t, std::size_t>>& offsets,
             const std::vector<float>& max_motion, std::size_t flow_bytes);
  static std::uint64_t Key(nav::SampleId i, nav::SampleId j) { return i << 32 | j; }
  std::unordered_map<std::uint64_t, Field> fields_;
  std::shared_ptr<void> mapping_;  // the store's pages, when the fields live in a file
  std::filesystem::path store_;
  std::vector<EdgeReport> reports_;
  int width_ = 0, height_ = 0;
  double seconds_per_edge_ = 0;
};

}  // namespace soi::spacetime
