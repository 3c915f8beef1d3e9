// Real-time fiducial tracking: predicts the visible tags from the pose prior (floor plan,
// fiducial map, camera model), rectifies a small perspective patch around each predicted
// bearing, runs libapriltag there and maps the corners back to full-frame pixels; every
// `full_frame_every` frames, or when lock is lost, it also detects on the whole (left-right
// flipped) frame and adds the tags the patches did not find; with a vague prior it detects on
// the whole frame only.
//
// Bound to one thread: it owns the AprilTag detectors and scratch buffers, and Track mutates
// them. Buffers grow on the first frames and are reused afterwards.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "soi/common/dataset/record.hpp"
#include "soi/common/fiducial/fiducial_map.hpp"
#include "soi/common/fiducial/patch_rectifier.hpp"
#include "soi/common/fiducial/visibility.hpp"
#include "soi/common/image/image.hpp"

namespace soi::fiducial {

struct TrackerOptions {
  VisibilityOptions visibility;
  // Patches are views parallel to the tag's plane (the tag appears square however obliquely it
  // is seen) with the tag's edge tag_fill * patch_size pixels long; each patch covers the tag,
  // its quiet zone and margin_sigmas of the prior's error as it moves the tag across the plane,
  // so it is rectangular and grows for vague priors and oblique tags, up to max_patch_scale *
  // patch_size on a side (beyond that the tag shrinks in the patch, down to 16 px).
  int patch_size = 64;         // nominal patch edge, pixels
  double tag_fill = 0.4;       // the tag's edge as a fraction of the nominal patch edge
  double margin_sigmas = 3.0;  // the patch also covers this many sigmas of the prior's error
  double max_patch_scale = 3.0;
  int full_frame_every = 30;  // periodic re-acquisition (frames); 0 = never
  double full_frame_decimation = 2.0;
  int min_tags_for_lock = 2;       // fewer found than this (with more predicted): lost
  double max_prior_sigma_m = 0.5;  // a vaguer prior triggers full-frame detection
  float min_decision_margin = 25.0f;
  double bearing_sigma_px = 0.4;  // detector centre noise, source pixels
  // Detector corner noise, source pixels: tracking_bench's BM_CornerAccuracy measures 0.2-0.3
  // px RMS against the true corners on tags up to 45 px, 0.55 px above (docs/tracking-offline.md).
  double corner_sigma_px = 0.4;
  // How far the camera model itself may be off, source pixels (1 sigma): about a calibration's
  // RMS, several pixels for a mirror's nominal spec. Added in quadrature to the detector noise,
  // so a cart that has not been calibrated still accepts its bearings.
  double intrinsics_sigma_px = 0.0;
  // How far a mapped tag may be from where the map puts it (1 sigma, metres: the survey's
  // stated sigma). Seen from range r it turns the bearing by up to sigma / r, which at a metre is
  // ten times a pixel's noise; added in quadrature, so near tags of a real survey are not gated
  // away. The range comes from the tag's apparent size.
  double map_sigma_m = 0.0;
  int detector_threads = 1;
  // The paraboloidal mirror's image is mirror-reversed, so DetectFullFrame flips it left-right
  // for the detector (and flips the corners back). False for images seen directly, through a
  // lens only (a peer's photographs); corners are then the detector's own.
  bool mirrored = true;
  // libapriltag's edge refinement of each quad (better corners on blurred tags); off reproduces
  // the reference detections of libapriltag's own tests.
  bool refine_edges = true;
  // Ok, or kInvalidArgument naming the field and its accepted range.
  Status Validate() const;
};

struct PosePrior {
  geom::SE3d T_world_camera;
  double position_sigma_m = 0.05;  // 1-sigma, horizontal
  double heading_sigma_rad = 0.02;
};

// One point of a tag seen: the unit ray to its centre (corner -1) or to one of its corners
// (0..3, fiducial::CornerInTag's order) in the camera frame, with its 1-sigma angular noise.
struct Bearing {
  int map_index = -1;
  int corner = -1;
  geom::Vec3d direction = geom::Vec3d::Zero();
  double sigma_rad = 1e-3;
};

struct TrackStats {
  double ms = 0;      // wall time of Track
  int predicted = 0;  // tags predicted visible (0 when only the full frame was searched)
  int found = 0;      // tags detected and in the map
  int unknown = 0;    // detections of tags not in the map (ignored)
  bool full_frame = false;
};

// What TrackPredicted tried for one predicted tag (for logs and diagnostics): the patch it
// rectified and what the detector made of it.
struct PatchAttempt {
  int map_index = -1;
  PatchGeometry patch;
  double tag_px = 0;          // the tag's expected edge in the patch, pixels
  int detections = 0;         // detections of any tag in the patch
  float best_margin = -1.0f;  // best decision margin of the wanted tag; -1 when not decoded
  bool accepted = false;
};

struct TrackResult {
  // Full-frame pixels; corners in the detector's order for the tag seen the right way round.
  std::vector<dataset::FiducialDetection> detections;
  std::vector<Bearing> bearings;  // to the tag centres: one per detection, same order
  // To the corners: four per detection (none for a detection whose corner does not unproject).
  std::vector<Bearing> corner_bearings;
  std::vector<PredictedTag> predicted;
  std::vector<PatchAttempt> attempts;  // one per patch tried (TrackPredicted only)
  TrackStats stats;
};

class FiducialTracker {
 public:
  // The map, walls and occluders (scene::FloorPlan's) feed the predictor; the camera is cloned.
  // kInvalidArgument for bad options; kInternal when libapriltag cannot create a detector.
  static Result<std::unique_ptr<FiducialTracker>> Create(
      const FiducialMap& map, std::vector<scene::Segment> walls, const camera::CameraModel& camera,
      TrackerOptions options = {}, std::vector<scene::Occluder> occluders = {});
  ~FiducialTracker();
  FiducialTracker(const FiducialTracker&) = delete;
  FiducialTracker& operator=(const FiducialTracker&) = delete;

  // One frame (gray8 or rgb8, the camera's size). Chooses prediction or full-frame detection.
  Status Track(const image::ConstImageView& frame, const PosePrior& prior, TrackResult* out);
  // Only predicted patches (no re-acquisition logic).
  Status TrackPredicted(const image::ConstImageView& frame, const PosePrior& prior,
                        TrackResult* out);
  // The whole frame at `decimation` (flipped left-right for the detector when options.mirrored).
  Status DetectFullFrame(const image::ConstImageView& frame, double decimation, TrackResult* out);
  // The next Track detects on the full frame.
  void ForceReacquisition() { reacquire_ = true; }

  const VisibilityPredictor& predictor() const { return predictor_; }
  const TrackerOptions& options() const { return options_; }

  struct Detectors;  // libapriltag handles (RAII), defined in the source

 private:
  FiducialTracker(const FiducialMap& map, std::vector<scene::Segment> walls,
                  std::vector<scene::Occluder> occluders, const camera::CameraModel& camera,
                  TrackerOptions options, std::unique_ptr<Detectors> detectors);
  Status CheckFrame(const image::ConstImageView& frame) const;
  // `corners`: the detection's corners (full-frame pixels), for the tag's range.
  void AddBearing(int map_index, const geom::Vec3d& ray, const dataset::FiducialDetection& det,
                  TrackResult* out) const;
  // The patch for one predicted tag (tag-plane view covering the prior's error); false when no
  // patch can be aimed.
  bool PlanPatch(const MappedFiducial& f, const PredictedTag& p, const geom::SE3d& T_camera_world,
                 const geom::Vec3d& up, double pos_sigma, double head_sigma,
                 PatchGeometry* patch) const;

  VisibilityPredictor predictor_;
  PatchRectifier rectifier_;
  TrackerOptions options_;
  std::unique_ptr<Detectors> detectors_;
  std::vector<std::uint8_t> patch_;
  std::vector<std::uint8_t> flipped_;
  TrackResult full_;  // the full-frame pass of a re-acquiring Track, merged into its result
  std::uint64_t frame_count_ = 0;
  bool reacquire_ = true;
};

}  // namespace soi::fiducial
