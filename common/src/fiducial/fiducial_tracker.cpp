#include "soi/common/fiducial/fiducial_tracker.hpp"

#include <apriltag/apriltag.h>
#include <apriltag/common/zarray.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagStandard41h12.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <string>

namespace soi::fiducial {

// libapriltag handles: one detector with every family of the map. Destroyed in reverse order.
struct FiducialTracker::Detectors {
  apriltag_detector_t* detector = nullptr;
  apriltag_family_t* tag36h11 = nullptr;
  apriltag_family_t* tag41h12 = nullptr;
  Detectors() = default;
  Detectors(const Detectors&) = delete;
  Detectors& operator=(const Detectors&) = delete;
  ~Detectors() {
    if (detector != nullptr) apriltag_detector_destroy(detector);
    if (tag36h11 != nullptr) tag36h11_destroy(tag36h11);
    if (tag41h12 != nullptr) tagStandard41h12_destroy(tag41h12);
  }
  // The scene family of a detection, or false for a family the map does not use.
  bool FamilyOf(const apriltag_family_t* f, scene::TagFamily* out) const {
    if (f == tag36h11 && f != nullptr) {
      *out = scene::TagFamily::kTag36h11;
      return true;
    }
    if (f == tag41h12 && f != nullptr) {
      *out = scene::TagFamily::kTagStandard41h12;
      return true;
    }
    return false;
  }
};

namespace {

// libapriltag puts pixel centres at half-integers (pixel (0, 0) covers [0, 1) x [0, 1)); the
// camera models and the rectified patches put them at integers. Without this the detections are
// half a pixel off in both axes (measured on rendered frames against the true projections).
geom::Vec2d FromAprilTag(const double p[2]) {
  return {p[0] - 0.5, p[1] - 0.5};
}

// Owns one zarray of detections.
class DetectionList {
 public:
  explicit DetectionList(zarray_t* z) : z_(z) {}
  ~DetectionList() {
    if (z_ != nullptr) apriltag_detections_destroy(z_);
  }
  DetectionList(const DetectionList&) = delete;
  DetectionList& operator=(const DetectionList&) = delete;
  int size() const { return z_ == nullptr ? 0 : zarray_size(z_); }
  apriltag_detection_t* at(int i) const {
    apriltag_detection_t* d = nullptr;
    zarray_get(z_, i, &d);
    return d;
  }

 private:
  zarray_t* z_;
};

double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

Status TrackerOptions::Validate() const {
  auto bad = [](const char* field, const char* range) {
    return InvalidArgument(std::string("tracker options: ") + field + " must be " + range);
  };
  if (patch_size < 16 || patch_size > 512) return bad("patch_size", "in 16..512");
  if (!(tag_fill > 0.05 && tag_fill <= 0.9)) return bad("tag_fill", "in (0.05, 0.9]");
  if (!(margin_sigmas >= 0 && margin_sigmas <= 10)) return bad("margin_sigmas", "in [0, 10]");
  if (!(max_patch_scale >= 1 && max_patch_scale <= 8)) return bad("max_patch_scale", "in [1, 8]");
  if (full_frame_every < 0) return bad("full_frame_every", ">= 0");
  if (!(full_frame_decimation >= 1 && full_frame_decimation <= 8)) {
    return bad("full_frame_decimation", "in [1, 8]");
  }
  if (min_tags_for_lock < 0) return bad("min_tags_for_lock", ">= 0");
  if (!(max_prior_sigma_m > 0)) return bad("max_prior_sigma_m", "> 0");
  if (!(bearing_sigma_px > 0)) return bad("bearing_sigma_px", "> 0");
  if (!(corner_sigma_px > 0) || !std::isfinite(corner_sigma_px))
    return bad("corner_sigma_px", "> 0");
  if (!(intrinsics_sigma_px >= 0) || !std::isfinite(intrinsics_sigma_px))
    return bad("intrinsics_sigma_px", ">= 0");
  if (!(map_sigma_m >= 0) || !std::isfinite(map_sigma_m)) return bad("map_sigma_m", ">= 0 m");
  if (detector_threads < 1 || detector_threads > 64) return bad("detector_threads", "in 1..64");
  return Status::Ok();
}

Result<std::unique_ptr<FiducialTracker>> FiducialTracker::Create(
    const FiducialMap& map, std::vector<scene::Segment> walls, const camera::CameraModel& camera,
    TrackerOptions options, std::vector<scene::Occluder> occluders) {
  SOI_RETURN_IF_ERROR(options.Validate());
  if (camera.width() < 2 || camera.height() < 2) {
    return InvalidArgument("tracker: camera image must be at least 2 x 2 pixels");
  }
  auto d = std::make_unique<Detectors>();
  d->detector = apriltag_detector_create();
  if (d->detector == nullptr) return Internal("libapriltag: apriltag_detector_create failed");
  for (scene::TagFamily fam : map.families()) {
    apriltag_family_t* f = nullptr;
    if (fam == scene::TagFamily::kTag36h11) {
      f = d->tag36h11 = tag36h11_create();
    } else {
      f = d->tag41h12 = tagStandard41h12_create();
    }
    if (f == nullptr) {
      return Internal("libapriltag: cannot create family " +
                      std::string(scene::TagFamilyName(fam)));
    }
    apriltag_detector_add_family(d->detector, f);
  }
  d->detector->nthreads = options.detector_threads;
  d->detector->quad_sigma = 0.0f;
  d->detector->refine_edges = options.refine_edges;
  return std::unique_ptr<FiducialTracker>(new FiducialTracker(
      map, std::move(walls), std::move(occluders), camera, options, std::move(d)));
}

FiducialTracker::FiducialTracker(const FiducialMap& map, std::vector<scene::Segment> walls,
                                 std::vector<scene::Occluder> occluders,
                                 const camera::CameraModel& camera, TrackerOptions options,
                                 std::unique_ptr<Detectors> detectors)
    : predictor_(map, std::move(walls), camera, options.visibility, std::move(occluders)),
      rectifier_(predictor_.camera()),
      options_(options),
      detectors_(std::move(detectors)) {
  patch_.resize(static_cast<std::size_t>(options_.patch_size * options_.patch_size));  // grows
  flipped_.resize(static_cast<std::size_t>(camera.width()) *
                  static_cast<std::size_t>(camera.height()));
}

FiducialTracker::~FiducialTracker() = default;

Status FiducialTracker::CheckFrame(const image::ConstImageView& frame) const {
  const camera::CameraModel& cam = predictor_.camera();
  if (frame.data == nullptr || frame.width != cam.width() || frame.height != cam.height()) {
    return InvalidArgument("tracker: frame is " + std::to_string(frame.width) + " x " +
                           std::to_string(frame.height) + ", the camera model expects " +
                           std::to_string(cam.width()) + " x " + std::to_string(cam.height()));
  }
  if (frame.format != image::PixelFormat::kGray8 && frame.format != image::PixelFormat::kRgb8) {
    return InvalidArgument(std::string("tracker: frame format ") +
                           image::PixelFormatName(frame.format) + ", expected gray8 or rgb8");
  }
  return Status::Ok();
}

void FiducialTracker::AddBearing(int map_index, const geom::Vec3d& ray,
                                 const dataset::FiducialDetection& det, TrackResult* out) const {
  // Angular size of one source pixel at a point, so the noise follows the mirror's resolution.
  const camera::CameraModel& cam = predictor_.camera();
  const auto pixel_angle = [&](const geom::Vec3d& dir) {
    geom::Vec2d px;
    camera::Ray r1;
    if (cam.Project(dir, &px) && cam.Unproject(px + geom::Vec2d(1, 0), &r1))
      return std::max(1e-6, std::acos(std::clamp(r1.direction.dot(dir), -1.0, 1.0)));
    return 1e-3;
  };
  std::array<camera::Ray, kCornersPerTag> corner_rays;
  bool corners_ok = true;
  for (int k = 0; k < kCornersPerTag; ++k) {
    corners_ok = corners_ok && cam.Unproject({det.corners[static_cast<std::size_t>(2 * k)],
                                              det.corners[static_cast<std::size_t>(2 * k + 1)]},
                                             &corner_rays[static_cast<std::size_t>(k)]);
  }
  const auto angle = [&](int i, int j) {
    return std::acos(std::clamp(corner_rays[static_cast<std::size_t>(i)].direction.dot(
                                    corner_rays[static_cast<std::size_t>(j)].direction),
                                -1.0, 1.0));
  };
  double map_sigma = 0;
  if (options_.map_sigma_m > 0 && corners_ok) {
    // The range from the angle the tag's diagonals subtend (edge * sqrt 2 across).
    const double across = 0.5 * (angle(0, 2) + angle(1, 3));
    const double size = predictor_.map()[static_cast<std::size_t>(map_index)].size;
    if (across > 1e-6) map_sigma = options_.map_sigma_m / (size * std::sqrt(2.0) / across);
  }
  const double centre_px = std::hypot(options_.bearing_sigma_px, options_.intrinsics_sigma_px);
  out->bearings.push_back(
      {map_index, -1, ray, std::hypot(centre_px * pixel_angle(ray), map_sigma)});
  if (!corners_ok) return;
  // The four corners share the tag's survey error: each carries twice its sigma, so together
  // they hold no more of the map's information than the centre alone.
  const double corner_px = std::hypot(options_.corner_sigma_px, options_.intrinsics_sigma_px);
  for (int k = 0; k < kCornersPerTag; ++k) {
    const geom::Vec3d& d = corner_rays[static_cast<std::size_t>(k)].direction;
    out->corner_bearings.push_back(
        {map_index, k, d.normalized(), std::hypot(corner_px * pixel_angle(d), 2.0 * map_sigma)});
  }
}

Status FiducialTracker::Track(const image::ConstImageView& frame, const PosePrior& prior,
                              TrackResult* out) {
  const bool periodic = options_.full_frame_every > 0 &&
                        frame_count_ % static_cast<std::uint64_t>(options_.full_frame_every) == 0;
  const bool vague = !(prior.position_sigma_m <= options_.max_prior_sigma_m);
  ++frame_count_;
  if (vague) {
    reacquire_ = false;
    return DetectFullFrame(frame, options_.full_frame_decimation, out);
  }
  SOI_RETURN_IF_ERROR(TrackPredicted(frame, prior, out));
  if (reacquire_ || periodic) {
    // Re-acquisition with a prior still worth having: the whole frame finds what the prediction
    // missed (a tag the map has wrong, one the walls were thought to hide), and the patches keep
    // the small tags that decimation loses.
    reacquire_ = false;
    const double patches_ms = out->stats.ms;
    SOI_RETURN_IF_ERROR(DetectFullFrame(frame, options_.full_frame_decimation, &full_));
    for (std::size_t d = 0; d < full_.detections.size(); ++d) {
      const int index = full_.bearings[d].map_index;
      const bool known = std::any_of(out->bearings.begin(), out->bearings.end(),
                                     [&](const Bearing& b) { return b.map_index == index; });
      if (known) continue;
      out->detections.push_back(full_.detections[d]);
      out->bearings.push_back(full_.bearings[d]);
      for (const Bearing& b : full_.corner_bearings)
        if (b.map_index == index) out->corner_bearings.push_back(b);
    }
    out->stats.found = static_cast<int>(out->detections.size());
    out->stats.unknown += full_.stats.unknown;
    out->stats.full_frame = true;
    out->stats.ms = patches_ms + full_.stats.ms;
  }
  if (out->stats.found < options_.min_tags_for_lock &&
      out->stats.predicted >= options_.min_tags_for_lock) {
    reacquire_ = true;
  }
  return Status::Ok();
}

bool FiducialTracker::PlanPatch(const MappedFiducial& f, const PredictedTag& p,
                                const geom::SE3d& T_camera_world, const geom::Vec3d& up,
                                double pos_sigma, double head_sigma, PatchGeometry* patch) const {
  const geom::Vec3d centre = T_camera_world * f.centre();
  // Patch axes: u along the tag's x, v down the tag (its -y), so the tag reads the right way.
  const geom::Vec3d right = T_camera_world.rotate(f.pose.rotate(geom::Vec3d::UnitX()));
  const geom::Vec3d down = -T_camera_world.rotate(f.pose.rotate(geom::Vec3d::UnitY()));
  const geom::Vec3d normal = right.cross(down);
  const double side = centre.dot(normal);
  // Where the tag's centre lands on its plane (as the prior camera sees the plane) when the
  // true camera is off by `shift` (camera frame) and turned by `yaw` about the vertical.
  auto moved = [&](const geom::Vec3d& shift, double yaw) {
    const geom::Vec3d d = Eigen::AngleAxisd(yaw, up) * (centre - shift);
    const double dn = d.dot(normal);
    return std::abs(dn) > 1e-9 ? geom::Vec3d(d * (side / dn) - centre) : geom::Vec3d(1e3, 1e3, 0);
  };
  geom::Vec3d along = centre - centre.dot(up) * up;
  if (along.norm() < 1e-9) along = up.unitOrthogonal();
  along.normalize();
  const geom::Vec3d across = up.cross(along);
  const double k = options_.margin_sigmas;
  const geom::Vec3d shifts[3] = {moved(k * pos_sigma * along, 0), moved(k * pos_sigma * across, 0),
                                 moved(geom::Vec3d::Zero(), k * head_sigma)};
  // Floor unevenness tilts the camera a few mrad: a small share everywhere.
  const double tilt = k * 0.0035 * p.range_m;
  double mx = tilt, my = tilt;
  for (const geom::Vec3d& s : shifts) {
    mx += std::abs(s.dot(right));
    my += std::abs(s.dot(down));
  }
  // The tag and its quiet zone (the family's full printed width around the detected square).
  const apriltag_family_t* fam =
      f.family == scene::TagFamily::kTag36h11 ? detectors_->tag36h11 : detectors_->tag41h12;
  const double quiet = fam != nullptr && fam->width_at_border > 0
                           ? static_cast<double>(fam->total_width) / fam->width_at_border
                           : 1.25;
  const double half = 0.5 * f.size * (quiet + 0.1);
  double m = f.size / (options_.tag_fill * options_.patch_size);  // metres per patch pixel
  const double cap = options_.max_patch_scale * options_.patch_size;
  const double need = 2.0 * std::max(half + mx, half + my) / m;
  if (need > cap) m = std::min(m * need / cap, f.size / 16.0);
  const int w = static_cast<int>(std::ceil(std::min(cap, 2.0 * (half + mx) / m)));
  const int h = static_cast<int>(std::ceil(std::min(cap, 2.0 * (half + my) / m)));
  if (PatchRectifier::AimAtPlane(centre, right, down, m, w, h, patch)) return true;
  // Fallback: a square view along the bearing.
  const double tag_angle = f.size / p.range_m;
  const int n = options_.patch_size;
  const double fov = std::min(tag_angle / options_.tag_fill, 2.5);
  return PatchRectifier::Aim(p.direction, -down, fov, n, patch) ||
         PatchRectifier::Aim(p.direction, up, fov, n, patch);
}

Status FiducialTracker::TrackPredicted(const image::ConstImageView& frame, const PosePrior& prior,
                                       TrackResult* out) {
  const auto t0 = std::chrono::steady_clock::now();
  SOI_RETURN_IF_ERROR(CheckFrame(frame));
  out->detections.clear();
  out->bearings.clear();
  out->corner_bearings.clear();
  out->attempts.clear();
  out->stats = {};
  if (!prior.T_world_camera.translation().allFinite() ||
      !prior.T_world_camera.rotation().coeffs().allFinite()) {
    return InvalidArgument("tracker: pose prior is not finite");
  }
  predictor_.Predict(prior.T_world_camera, &out->predicted);
  out->stats.predicted = static_cast<int>(out->predicted.size());
  const geom::SE3d T_camera_world = prior.T_world_camera.inverse();
  const double pos_sigma = std::isfinite(prior.position_sigma_m) ? prior.position_sigma_m : 1.0;
  const double head_sigma = std::isfinite(prior.heading_sigma_rad) ? prior.heading_sigma_rad : 1.0;
  const geom::Vec3d up = T_camera_world.rotate(geom::Vec3d::UnitZ());  // world up, camera frame
  apriltag_detector_t* td = detectors_->detector;
  td->quad_decimate = 1.0f;
  for (const PredictedTag& p : out->predicted) {
    const MappedFiducial& f = predictor_.map()[static_cast<std::size_t>(p.map_index)];
    PatchGeometry patch;
    if (!PlanPatch(f, p, T_camera_world, up, pos_sigma, head_sigma, &patch)) continue;
    const std::size_t bytes =
        static_cast<std::size_t>(patch.width) * static_cast<std::size_t>(patch.height);
    if (patch_.size() < bytes) patch_.resize(bytes);
    SOI_RETURN_IF_ERROR(rectifier_.Rectify(frame, patch, patch_.data()));
    image_u8_t im{patch.width, patch.height, patch.width, patch_.data()};
    DetectionList dets(apriltag_detector_detect(td, &im));
    PatchAttempt& attempt = out->attempts.emplace_back();
    attempt.map_index = p.map_index;
    attempt.patch = patch;
    // Metres per pixel at the tag (plane patches) or radians per pixel (bearing patches).
    attempt.tag_px =
        f.size *
        (patch.ray_from_px * geom::Vec3d(patch.centre_px.x(), patch.centre_px.y(), 1)).norm() /
        (p.range_m * patch.ray_from_px.col(0).norm());
    attempt.detections = dets.size();
    const apriltag_detection_t* best = nullptr;
    double best_d2 = 1e300;
    for (int i = 0; i < dets.size(); ++i) {
      const apriltag_detection_t* d = dets.at(i);
      scene::TagFamily fam = scene::TagFamily::kTag36h11;  // set by FamilyOf
      if (!detectors_->FamilyOf(d->family, &fam) || fam != f.family || d->id != f.id) continue;
      attempt.best_margin = std::max(attempt.best_margin, d->decision_margin);
      if (d->decision_margin < options_.min_decision_margin) continue;
      const double d2 = (FromAprilTag(d->c) - patch.centre_px).squaredNorm();
      if (d2 < best_d2) {
        best_d2 = d2;
        best = d;
      }
    }
    if (best == nullptr) continue;
    dataset::FiducialDetection det;
    det.family_id = f.family_index;
    det.tag_id = static_cast<std::uint32_t>(f.id);
    det.decision_margin = best->decision_margin;
    bool mapped = true;
    for (int k = 0; k < 4 && mapped; ++k) {
      geom::Vec2d px;
      mapped = rectifier_.PatchToImage(patch, FromAprilTag(best->p[k]), &px);
      det.corners[static_cast<std::size_t>(2 * k)] = static_cast<float>(px.x());
      det.corners[static_cast<std::size_t>(2 * k + 1)] = static_cast<float>(px.y());
    }
    geom::Vec2d centre;
    if (!mapped || !rectifier_.PatchToImage(patch, FromAprilTag(best->c), &centre)) continue;
    det.centre = {static_cast<float>(centre.x()), static_cast<float>(centre.y())};
    attempt.accepted = true;
    out->detections.push_back(det);
    AddBearing(p.map_index, PatchRectifier::PatchRay(patch, FromAprilTag(best->c)), det, out);
  }
  out->stats.found = static_cast<int>(out->detections.size());
  out->stats.ms = Ms(t0);
  return Status::Ok();
}

Status FiducialTracker::DetectFullFrame(const image::ConstImageView& frame, double decimation,
                                        TrackResult* out) {
  const auto t0 = std::chrono::steady_clock::now();
  SOI_RETURN_IF_ERROR(CheckFrame(frame));
  if (!(decimation >= 1 && decimation <= 8)) {
    return InvalidArgument("tracker: full-frame decimation must be in [1, 8]");
  }
  out->detections.clear();
  out->bearings.clear();
  out->corner_bearings.clear();
  out->predicted.clear();
  out->attempts.clear();
  out->stats = {};
  out->stats.full_frame = true;
  const int w = frame.width, h = frame.height;
  // The catadioptric image is mirror-reversed: flip left-right so tags read (options.mirrored).
  const bool flip = options_.mirrored;
  auto column = [&](double x) { return flip ? w - 1 - x : x; };
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* src = frame.row(y);
    std::uint8_t* dst = flipped_.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    for (int x = 0; x < w; ++x) {
      const int to = flip ? w - 1 - x : x;
      if (frame.format == image::PixelFormat::kGray8) {
        dst[to] = src[x];
      } else {
        const std::uint8_t* p = src + std::ptrdiff_t{3} * x;
        dst[to] = static_cast<std::uint8_t>((p[0] + p[1] + p[2] + 1) / 3);
      }
    }
  }
  apriltag_detector_t* td = detectors_->detector;
  td->quad_decimate = static_cast<float>(decimation);
  image_u8_t im{w, h, w, flipped_.data()};
  DetectionList dets(apriltag_detector_detect(td, &im));
  const camera::CameraModel& cam = predictor_.camera();
  for (int i = 0; i < dets.size(); ++i) {
    const apriltag_detection_t* d = dets.at(i);
    scene::TagFamily fam = scene::TagFamily::kTag36h11;  // set by FamilyOf
    if (!detectors_->FamilyOf(d->family, &fam)) continue;
    const int index = predictor_.map().Find(fam, d->id);
    if (index < 0) {
      ++out->stats.unknown;
      continue;
    }
    if (d->decision_margin < options_.min_decision_margin) continue;
    // The detector ran on the left-right flipped image (when mirrored).
    const geom::Vec2d c = FromAprilTag(d->c);
    const geom::Vec2d centre(column(c.x()), c.y());
    camera::Ray ray;
    if (!cam.Unproject(centre, &ray)) continue;
    dataset::FiducialDetection det;
    det.family_id = predictor_.map()[static_cast<std::size_t>(index)].family_index;
    det.tag_id = static_cast<std::uint32_t>(d->id);
    det.decision_margin = d->decision_margin;
    for (std::size_t k = 0; k < 4; ++k) {
      const geom::Vec2d q = FromAprilTag(d->p[k]);
      det.corners[2 * k] = static_cast<float>(column(q.x()));
      det.corners[2 * k + 1] = static_cast<float>(q.y());
    }
    det.centre = {static_cast<float>(centre.x()), static_cast<float>(centre.y())};
    out->detections.push_back(det);
    AddBearing(index, ray.direction.normalized(), det, out);
  }
  out->stats.found = static_cast<int>(out->detections.size());
  out->stats.ms = Ms(t0);
  return Status::Ok();
}

}  // namespace soi::fiducial
