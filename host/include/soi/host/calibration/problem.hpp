// The observation model shared by intrinsic calibration and bundle adjustment: frames (cart
// positions, each with an initial pose T_world_camera and the wheel odometry), fiducials (tag
// pose, size and the operator's tape-measured prior) and corner observations in pixels.
//
// Corner order (the detector's, as FiducialDetection stores it): in the tag frame of
// scene::Fiducial (x right, y up, z out of the printed face), corner k is at
// (sx[k], sy[k]) * size / 2 with (sx, sy) = (-,-), (+,-), (+,+), (-,+).
//
// Plain value types; not synchronised.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/fiducial/fiducial_map.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/scene/fiducial_entry.hpp"

namespace soi::calib {

using geom::SE2d;
using geom::SE3d;
using geom::Vec2d;
using geom::Vec3d;

using fiducial::CornerInTag;
using fiducial::kCornersPerTag;

struct Frame {
  std::uint64_t frame_number = 0;
  SE3d T_world_camera;  // initial estimate (the live pose, or odometry)
  bool has_odometry = false;
  SE2d odometry;  // integrated wheel odometry of the cart (x, y, theta), any origin
};

struct FiducialPrior {
  std::string family = "tag36h11";
  int id = 0;
  double size = 0.16;  // black square edge, metres
  SE3d T_world_tag;    // the tape-measured pose (the prior's mean, and the initial estimate)
  double sigma_position_m = 0.05;
  double sigma_rotation_rad = 0.1;
  // False when the source gave no orientation and it was guessed from the frames that see the
  // tag (the rotation prior is then loose).
  bool orientation_known = true;
  // Corner k in the world frame at the prior pose.
  Vec3d Corner(int k) const { return T_world_tag * CornerInTag(k, size); }
};

struct Observation {
  int frame = 0;     // index into CalibrationProblem::frames
  int fiducial = 0;  // index into CalibrationProblem::fiducials
  int corner = 0;    // 0..3
  Vec2d pixel = Vec2d::Zero();
  double sigma_px = 1.0;
};

// What building a problem dropped, counted, never silently.
struct RejectedCounts {
  std::int64_t non_finite = 0;        // NaN or infinite pixel or sigma
  std::int64_t bad_sigma = 0;         // sigma not > 0
  std::int64_t unknown_fiducial = 0;  // a detection of a tag the fiducial list lacks
  std::int64_t bad_index = 0;         // frame, fiducial or corner index out of range
  std::int64_t total() const { return non_finite + bad_sigma + unknown_fiducial + bad_index; }
};

// One point of a solver's cost history.
struct CostSample {
  std::string stage;  // which solve ("joint", "poses", "fiducials", a model name)
  int iteration = 0;
  double time_s = 0;  // since the start of the whole run
  double cost = 0;    // Ceres cost (half the sum of squared normalised residuals)
};

struct CalibrationProblem {
  camera::CameraSpec camera;  // the initial (or calibrated) intrinsics
  std::vector<Frame> frames;
  std::vector<FiducialPrior> fiducials;
  std::vector<Observation> observations;
  RejectedCounts rejected;

  // Adds an observation after checking it; a rejected one is counted and false returned.
  bool AddObservation(const Observation& o);
  // Index of the fiducial (family, id), or -1.
  int FindFiducial(const std::string& family, int id) const;
  // Number of observations per frame / per fiducial.
  std::vector<int> ObservationsPerFrame() const;
  std::vector<int> ObservationsPerFiducial() const;
};

struct DatasetLoadOptions {
  double detection_sigma_px = 0.5;  // pixel noise assumed for every corner
  double default_sigma_position_m = 0.05;
  double default_sigma_rotation_rad = 0.1;
  double guessed_orientation_sigma_rad = 0.5;  // for tags whose metadata gives no orientation
  bool skip_pose_invalid = true;  // frames flagged kFlagPoseInvalid have no usable start pose
  // When set, each record's detections are replaced by these (by frame number: the merged
  // detections of `soi track`, host/track); a record whose frame is missing is an error (the
  // file belongs to another dataset). Not owned.
  const std::map<std::uint64_t, std::vector<dataset::FiducialDetection>>* detections = nullptr;
};

// Builds a problem from a dataset: metadata.camera_intrinsics ({model, width, height,
// parameters}) gives the camera, metadata.fiducials (a list of {family, id, size, position
// [x, y, z], and optionally quaternion [w, x, y, z] or normal [x, y, z], sigma_position_m,
// sigma_rotation_rad}) the tags, each record's live pose and odometry a frame and its
// detections the observations. A detection's family_id indexes the families in the order
// they first appear in metadata.fiducials. Errors name the field.
Result<CalibrationProblem> ProblemFromDataset(const dataset::DatasetReader& reader,
                                              const DatasetLoadOptions& options = {});
Result<CalibrationProblem> LoadProblem(const std::filesystem::path& dataset_dir,
                                       const DatasetLoadOptions& options = {});

// Several capture runs of one camera as one problem for the intrinsic fit: frames, fiducials
// and observations concatenated (each run keeps its own fiducials, even where ids repeat:
// tags are surveyed per run), the first run's camera. kInvalidArgument when the runs' cameras
// differ in model or image size (`names` label the runs in the message). Frames of different
// runs are not linked by odometry, so the result is for CalibrateIntrinsics, not BundleAdjust.
Result<CalibrationProblem> MergeRuns(const std::vector<CalibrationProblem>& runs,
                                     const std::vector<std::string>& names);

// Parses metadata.fiducials; `source` names the file in messages.
Result<std::vector<FiducialPrior>> FiducialsFromJson(const nlohmann::json& j,
                                                     const std::string& source,
                                                     const DatasetLoadOptions& options = {});
// The fiducial families in order of first appearance: what FiducialDetection::family_id
// indexes (docs/dataset-format.md).
std::vector<std::string> FiducialFamilies(const std::vector<FiducialPrior>& fiducials);

// Tag frame facing `normal`, as scene files define it (one definition: scene/scene.hpp).
using scene::TagPoseFromNormal;

}  // namespace soi::calib
