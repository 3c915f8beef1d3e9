// Novel views along a path (`soi render`, docs/reconstruction.md): numbered PNGs, frames.json and
// an HTML page showing them, from a container (.soi, read through the prefetcher's cut over a
// bandwidth-limited reader, each frame waiting for the cut unless in real time;
// docs/prefetching.md) or a capture dataset read directly. With a true-image source (the
// simulator's truth renderer, passed in: this library links no simulator), also the true image
// of every frame and the reconstruction's masked PSNR and SSIM against it.
//
// The command line parses into RenderRunOptions and prints the summary; the work, its progress
// and its files are here. Not thread-safe; one run renders with `threads` threads.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::novel_view {

// The true image at a viewpoint and which of its pixels see a surface.
struct TrueImage {
  image::Image rgb;                // kRgb8, sRGB-encoded
  std::vector<std::uint8_t> seen;  // width * height, row-major: 1 where a surface is seen

  bool Seen(int x, int y) const {
    return seen[static_cast<std::size_t>(y) * static_cast<std::size_t>(rgb.width()) +
                static_cast<std::size_t>(x)] != 0;
  }
};
// Renders the true image seen by `camera` at `T_world_camera` into `out`.
using TrueImageFn = std::function<Status(const camera::CameraModel& camera,
                                         const geom::SE3d& T_world_camera, TrueImage* out)>;

// A planar pose from the truth (world x, y in metres, yaw in radians).
struct TruePose {
  double x = 0, y = 0, yaw = 0;
};

struct RenderRunOptions {
  std::string input;  // a container (.soi) or a capture dataset directory
  std::string path;   // a scene (name or file, its walk_path) or a path file (.csv, .yaml)
  std::string out;    // output directory (created)
  std::string method = "proxy";  // nearest, blend, proxy or feature
  // A features file (soi features) of the dataset: method feature's features; every method then
  // renders from the images the features were found in.
  std::string features;
  std::string view = "omni";           // omni, cylindrical or planar
  std::string size = "512x512";        // WxH
  std::string poses;                   // dataset: poses from a bundle.json; empty: live poses
  std::string scene;                   // the scene whose proxy to use when `path` is a path file
  double fov_deg = 60, pitch_deg = 0;  // planar view
  double step_m = 0.05;                // between frames along the path
  int threads = 2;
  // Container: walk at `speed_m_s` in real time and use what the cut holds when a frame is due;
  // otherwise every frame waits for the cut.
  bool real_time = false;
  double budget_mb = 256, reader_mb_s = 40, speed_m_s = 0.5;
  // Dataset: the source images' planar poses from the truth at a capture time in seconds
  // (height as recorded); empty: the live or bundle poses.
  std::function<TruePose(double t_s)> true_pose;
  // Given the scene, the true-image function to score every frame against; empty: no scoring.
  std::function<Result<TrueImageFn>(const scene::Scene& scene)> true_images;
  // Scoring in the map's frame: where the run's map frame lies in the world (its datum, which the
  // survey's priors leave free: `soi eval poses`'s map_to_truth). The true image of a view at map
  // pose T is then rendered at truth_from_map * T, and the world-frame score is kept beside it.
  // Empty: the world frame (the datum's offset counted as reconstruction error).
  std::optional<geom::SE3d> truth_from_map;
  ProgressOutput progress = ProgressOutput::Stderr();

  Status Validate() const;  // Ok, or InvalidArgument naming the field
};

struct RenderRunSummary {
  std::size_t frames = 0;
  std::size_t outside_hull = 0;         // clamped to the capture hull
  std::size_t without_images = 0;       // frames the renderer could not make
  std::string first_failure;            // why the first of them failed
  bool scored = false;                  // true images rendered
  std::size_t truth_frames_scored = 0;  // inside the hull, with a finite PSNR
  double mean_psnr_db = 0, mean_ssim = 0;
  double mean_psnr_db_world_frame = 0;  // with truth_from_map: the same views in the world frame
  bool through_cut = false;             // the input was a container
  std::string frames_json_path, html_path;
};

Result<RenderRunSummary> RunRender(const RenderRunOptions& options);

}  // namespace soi::novel_view
