// The capture pipeline's plug-in points: the tracker stage (FrameAnalyzer) and the source of
// wheel odometry and live pose at a frame's stamp (PoseProvider). The daemon implements both
// (the real tracker, soi::cart_tracking, through a small adapter).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "soi/common/dataset/record.hpp"
#include "soi/common/hal/camera_source.hpp"
#include "soi/common/image/image.hpp"

namespace soi::cart::capture {

// One frame as the tracker sees it: 8-bit gray pixels (decoded once from MJPEG, converted from
// RGB or taken from YUYV's luma) plus the camera's metadata. The pixels are valid only during
// Analyze.
struct FrameView {
  image::ConstImageView gray;
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;
  hal::Exposure exposure;
};

// What the tracker found in a frame; goes into the frame's dataset record.
struct FrameAnnotations {
  std::vector<dataset::FiducialDetection> detections;
  bool has_pose = false;  // position/orientation/covariance are the tracker's live pose
  std::array<double, 3> position{};
  std::array<double, 4> orientation{1.0, 0.0, 0.0, 0.0};  // w, x, y, z
  std::array<double, 36> covariance{};
  std::uint32_t flags = 0;  // dataset::FrameFlags the tracker sets (few fiducials, ...)

  void Clear() {
    detections.clear();
    has_pose = false;
    position = {};
    orientation = {1.0, 0.0, 0.0, 0.0};
    covariance = {};
    flags = 0;
  }
};

// The tracker stage. Called from the pipeline's single analyzer thread, frame after frame in
// capture order (so an implementation may keep state from frame to frame); it need not be
// thread-safe. `out` comes cleared. A failed Status is counted (analyze_errors) and the frame
// is still written, flagged kFlagPoseInvalid unless the pose provider has a pose.
class FrameAnalyzer {
 public:
  virtual ~FrameAnalyzer() = default;
  virtual Status Analyze(const FrameView& frame, FrameAnnotations* out) = 0;
};

// Wheel odometry, and a live pose when the daemon has one, at a frame's stamp.
struct PoseSample {
  std::int64_t encoder_left = 0;
  std::int64_t encoder_right = 0;
  double odom_x = 0, odom_y = 0, odom_theta = 0;
  bool has_live_pose = false;  // used when the analyzer gave no pose
  std::array<double, 3> position{};
  std::array<double, 4> orientation{1.0, 0.0, 0.0, 0.0};
  std::array<double, 36> covariance{};
};

// Implemented by the daemon from the drive feedback and the tracker's state. Called from the
// pipeline's writer thread, so it must be thread-safe with respect to the control loop that
// feeds it. Returns false when it has nothing for that stamp (the record then carries zeros
// and kFlagPoseInvalid unless the analyzer gave a pose).
class PoseProvider {
 public:
  virtual ~PoseProvider() = default;
  virtual bool At(std::int64_t stamp_ns, PoseSample* out) = 0;
};

}  // namespace soi::cart::capture
