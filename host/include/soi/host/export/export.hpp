// Exports of a capture run for other tools (docs/export.md):
//   nerfstudio  transforms.json with the EQUIRECTANGULAR camera type, and the frames resampled
//               to equirectangular images;
//   COLMAP      a text model (cameras.txt, images.txt, points3D.txt) of six 90-degree pinhole
//               cube faces per frame (COLMAP has no catadioptric model), with the fiducials as
//               3-D points and their detections as observations.
// Poses are the dataset's live poses, or a bundle adjustment's (`soi bundle`'s bundle.json).
// The readers parse what the writers write back into poses in this project's conventions, for
// round-trip tests and for tools that go the other way.
//
// Conventions: T_world_camera in the camera frame of camera_model.hpp (z up the mirror axis,
// x forward). nerfstudio's camera frame is OpenGL's (x right, y up, z back); COLMAP's is
// OpenCV's (x right, y down, z forward) and stores world-to-camera.
//
// Not thread-safe; each export uses the threads it is given.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/run/run.hpp"

namespace soi::exports {

using geom::SE3d;
using geom::Vec3d;

// Poses come from common's run reader (run::LivePoses, run::BundlePoses).
using run::FramePose;

// Progress of a long export: frames done of total.
using ProgressFn = std::function<void(std::size_t done, std::size_t total)>;

struct NerfstudioOptions {
  int width = 2048;  // the equirectangular image is width x width / 2
  int jpeg_quality = 92;
  int threads = 2;
  Status Validate() const;
};
struct ExportSummary {
  std::size_t frames = 0;
  std::size_t images = 0;
  std::size_t points = 0;            // COLMAP: 3-D points written
  std::size_t observations = 0;      // COLMAP: 2-D observations written
  std::vector<std::string> skipped;  // what was left out, and why
};

// Writes OUT/transforms.json and OUT/images/<frame_number>.jpg.
Result<ExportSummary> ExportNerfstudio(const dataset::DatasetReader& reader,
                                       const camera::CameraModel& camera,
                                       const std::vector<FramePose>& poses,
                                       const NerfstudioOptions& options,
                                       const std::filesystem::path& out,
                                       const ProgressFn& progress = {});

struct ColmapOptions {
  int face_size = 512;
  int jpeg_quality = 92;
  int threads = 2;
  // A face whose pixels the camera sees less of than this is left out (the catadioptric camera
  // sees little straight down or straight up); the summary names it.
  double min_face_coverage = 0.05;
  Status Validate() const;
};
struct Fiducial3d {
  int id = 0;
  Vec3d position;  // the tag's centre, world frame
};

// Writes OUT/sparse/0/{cameras,images,points3D}.txt and OUT/images/<frame_number>_<face>.jpg.
Result<ExportSummary> ExportColmap(const dataset::DatasetReader& reader,
                                   const camera::CameraModel& camera,
                                   const std::vector<FramePose>& poses,
                                   const std::vector<Fiducial3d>& fiducials,
                                   const ColmapOptions& options, const std::filesystem::path& out,
                                   const ProgressFn& progress = {});

// The faces of the cube, in this order; each face's frame in the camera frame (OpenCV axes:
// x right, y down, z forward) and its name in file names.
inline constexpr int kCubeFaces = 6;
const char* CubeFaceName(int face);          // front left back right up down
Eigen::Matrix3d CubeFaceRotation(int face);  // R_camera_face

// Readers: image name (as written, relative to the images folder) -> T_world_camera of that
// image (for COLMAP: of the cube face, in its OpenCV axes; for nerfstudio: of the frame, in
// this project's camera frame).
Result<std::map<std::string, SE3d>> ReadNerfstudioTransforms(const std::filesystem::path& json);
Result<std::map<std::string, SE3d>> ReadColmapImages(const std::filesystem::path& images_txt);

}  // namespace soi::exports
