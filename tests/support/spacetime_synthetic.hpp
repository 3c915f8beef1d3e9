// Synthetic inputs for the spacetime tests: rigs built in code (an arc or a grid of cameras
// aimed at a target, as soi-sim multi-video lays them out), offsets as EstimateTimeOffsets
// returns them, and textured RGB frames (cv::Mat, CV_8UC3) that DIS optical flow can follow.
#pragma once

#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "soi/host/spacetime/rig.hpp"
#include "soi/host/spacetime/sync.hpp"

namespace soi::spacetime::testing {

inline constexpr double kDeg = M_PI / 180;

// Where a camera `azimuth_deg` (about the target, from the rig's middle) and `elevation_deg` from
// the target stands, the rig looking along +y from `distance` metres.
inline geom::Vec3d RigPosition(const geom::Vec3d& target, double distance, double azimuth_deg,
                               double elevation_deg) {
  const double a = (270 + azimuth_deg) * kDeg, e = elevation_deg * kDeg;
  return target +
         distance * geom::Vec3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
}

inline std::string CameraName(int k) {
  return (k < 10 ? "cam_0" : "cam_") + std::to_string(k);
}

// An arc of `n` cameras `spacing_deg` apart, in increasing azimuth (cam_00 at the smallest).
inline Rig ArcRig(int n, double spacing_deg = 10, double distance = 3.5) {
  Rig rig;
  rig.dir = "/capture";
  rig.layout = "arc";
  rig.rows = 1;
  rig.columns = n;
  rig.target = geom::Vec3d(0, 0, 1.1);
  for (int c = 0; c < n; ++c) {
    RigCameraEntry e;
    e.name = CameraName(c);
    e.video = "/capture/videos/" + e.name + ".mkv";
    e.column = c;
    e.position = RigPosition(rig.target, distance, (c - (n - 1) / 2.0) * spacing_deg, 0);
    rig.cameras.push_back(e);
  }
  return rig;
}

// A grid of rows x cols cameras, `spacing_deg` apart in azimuth and elevation (row 0 on top).
inline Rig GridRig(int rows, int cols, double spacing_deg = 10, double distance = 3.5) {
  Rig rig;
  rig.dir = "/capture";
  rig.layout = "grid";
  rig.rows = rows;
  rig.columns = cols;
  rig.target = geom::Vec3d(0, 0, 1.1);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      RigCameraEntry e;
      e.name = CameraName(static_cast<int>(rig.cameras.size()));
      e.video = "/capture/videos/" + e.name + ".mkv";
      e.row = r;
      e.column = c;
      e.position = RigPosition(rig.target, distance, (c - (cols - 1) / 2.0) * spacing_deg,
                               ((rows - 1) / 2.0 - r) * spacing_deg);
      rig.cameras.push_back(e);
    }
  return rig;
}

// Offsets as EstimateTimeOffsets reports them (the reference's first, 0).
inline SyncResult Offsets(const Rig& rig, const std::vector<double>& offsets_s) {
  SyncResult s;
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    TimeOffset t;
    t.camera = rig.cameras[i].name;
    t.offset_s = i < offsets_s.size() ? offsets_s[i] : 0.0;
    s.offsets.push_back(t);
  }
  s.travel_time_corrected = true;
  return s;
}

// Smooth random texture (blurred noise: structure at several scales), 8-bit RGB in about
// [40, 215], deterministic in the seed.
inline cv::Mat TexturedFrame(int width, int height, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0, 1);
  cv::Mat acc(height, width, CV_32FC3, cv::Scalar(0, 0, 0));
  for (int level = 0; level < 3; ++level) {
    const int step = 2 << level;
    cv::Mat small((height + step - 1) / step + 1, (width + step - 1) / step + 1, CV_32FC3);
    for (int y = 0; y < small.rows; ++y)
      for (int x = 0; x < small.cols; ++x) small.at<cv::Vec3f>(y, x) = {u(rng), u(rng), u(rng)};
    cv::Mat big;
    cv::resize(small, big, cv::Size(small.cols * step, small.rows * step), 0, 0, cv::INTER_CUBIC);
    acc += big(cv::Rect(0, 0, width, height)) * (1.0 / 3);
  }
  cv::Mat out;
  acc.convertTo(out, CV_8UC3, 175, 40);
  return out;
}

// The `width` x `height` window of `wide` starting at column x0 (a camera panned by x0 pixels).
inline cv::Mat Window(const cv::Mat& wide, int x0, int width, int height) {
  return wide(cv::Rect(x0, 0, width, height)).clone();
}

}  // namespace soi::spacetime::testing
