// `soi-sim multi-video`: a dynamic scene (scene::Motion) filmed by a rig of static,
// unsynchronised pinhole video cameras, as the spacetime pipeline reads it (docs/spacetime.md,
// "Multi-video capture directory"):
//
//   rig.json             what the crew wrote down: the layout (arc, row or grid), each camera's
//                        video file and its position as measured with a tape (survey_sigma_m),
//                        the point the cameras were aimed at, where the clap was made
//   videos/cam_NN.mkv    H.264 video (fps, each camera started at its own time) with a 48 kHz
//                        PCM audio track: room noise, the camera's hum and the clap, heard after
//                        the sound's travel time from the clap to the camera
//   truth/truth.json     for scoring only: every camera's true start time (scene time of its
//                        first frame), pose, colour gain and offset, audio delay; the probes
//   truth/probe_NNN.png  the true image at novel (view, time) points between the cameras, in the
//                        reference camera's colours, without noise
//
// Each camera has its own start time, colour gain and offset per channel, a small misalignment
// and sensor noise that changes every frame. The reference camera (cam_00) has gain 1, offset 0.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::sim {

enum class RigLayout { kArc, kRow, kGrid };
const char* RigLayoutName(RigLayout layout);
Result<RigLayout> RigLayoutFromName(const std::string& name);

struct MultiVideoOptions {
  RigLayout layout = RigLayout::kArc;
  int cameras = 6;  // arc, row; a grid has grid_rows x grid_cols
  int grid_rows = 3, grid_cols = 5;
  double spacing_deg = 10;  // between neighbours, seen from the target
  double distance_m = 3.5;  // from the target
  scene::Vec3d target{0, 0, 1.1};
  double facing_deg = 90;  // the rig looks along this azimuth (90: toward +y)
  int width = 480, height = 288;
  double focal_px = 0;  // 0: a 60 degree horizontal field
  double fps = 25;
  double duration_s = 3;                          // of every video
  double max_start_offset_s = 0.4;                // starts drawn in [0, this] seconds of scene time
  bool synchronized = false;                      // every camera starts at 0 (exact time planes)
  double gain_sigma = 0.06, offset_sigma = 0.02;  // per channel; offset in full scale
  double misalign_deg = 0.5;
  double read_noise = 0.004, shot_noise = 0.002;
  // Antialiasing: a real sensor integrates over its pixels (and its lens blurs), so one sample
  // would alias fine textures into moire no camera records.
  int samples_per_pixel = 4;
  // Audio.
  bool audio = true;
  int audio_rate = 48000;
  double clap_time_s = -1;  // scene time; < 0: 0.15 s after the last camera started
  double audio_noise = 0.01;
  bool travel_time = true;                  // the clap reaches each camera after distance / 343 m/s
  scene::Vec3d sound_source{0, -0.6, 1.4};  // where the clap is made
  double survey_sigma_m = 0.02;             // tape-measured camera positions in rig.json
  int probes = 8;                           // novel (view, time) truth images
  int crf = 14;
  std::uint64_t seed = 1;

  int CameraCount() const { return layout == RigLayout::kGrid ? grid_rows * grid_cols : cameras; }
  Status Validate() const;  // kInvalidArgument naming the field
};

// One camera of the rig as simulated (truth).
struct RigCamera {
  std::string name;
  int row = 0, col = 0;       // place in the layout (row 0 for an arc or a row)
  double azimuth_deg = 0;     // arc, grid: about the target; row: 0
  double elevation_deg = 0;   // grid
  double lateral_m = 0;       // row: along the line
  geom::SE3d T_world_camera;  // true, misalignment included
  double start_s = 0;         // scene time of frame 0
  scene::Vec3d gain{1, 1, 1}, offset{0, 0, 0};
  double audio_delay_s = 0;  // the clap's travel time
};

// The rig a capture with these options films (deterministic in the seed).
std::vector<RigCamera> MakeRig(const MultiVideoOptions& options);

// The camera's image of the dynamic scene at scene time t from a pose: every frame and every
// truth image.
Status RenderDynamic(const scene::Scene& scene, const camera::CameraModel& camera,
                     const geom::SE3d& T_world_camera, double t, const RenderOptions& options,
                     image::Image* rgb);

// Films the scene; errors name the field, the file or the render that failed. `on_frame(done,
// total)` reports progress.
Status CaptureMultiVideo(const scene::Scene& scene, const MultiVideoOptions& options,
                         const std::filesystem::path& dir,
                         const std::function<void(int, int)>& on_frame = {});

}  // namespace soi::sim
