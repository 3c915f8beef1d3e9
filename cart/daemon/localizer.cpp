#include "soi/cart/daemon/localizer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "soi/common/core/log.hpp"

namespace soi::cart::daemon {

namespace {
constexpr std::int64_t kStaleFrameNs = 500'000'000;
constexpr int kGatedFramesToReset = 3;
constexpr int kLostFrames = 5;  // frames without a fix before searching the whole frame

using fiducial::kReliableFootprintPx;

// Shortest edge of a detection's quad, pixels.
double Footprint(const dataset::FiducialDetection& d) {
  std::array<geom::Vec2d, 4> q;
  for (std::size_t k = 0; k < 4; ++k) q[k] = {d.corners[2 * k], d.corners[2 * k + 1]};
  return fiducial::QuadFootprint(q);
}

}  // namespace

std::string NoFixDiagnosis(const fiducial::TrackResult& r, const Status& why,
                           const std::optional<fiducial::PlanarPoseEstimate>& rough,
                           const fiducial::VisibilityPredictor& predictor,
                           const geom::SE3d& T_cart_camera) {
  std::string s = std::to_string(r.detections.size()) + " tag(s) found";
  for (std::size_t i = 0; i < r.detections.size(); ++i) {
    const dataset::FiducialDetection& d = r.detections[i];
    s += fmt::format("{}id {} ({:.0f} px, margin {:.0f})", i == 0 ? ": " : ", ", d.tag_id,
                     Footprint(d), d.decision_margin);
  }
  s += "; pose solve: " + why.message();
  if (rough) {
    // Where the refused fit puts the cart is rough but near: what the floor plan shows from
    // there says whether the tags are missing, too small or hidden.
    std::vector<fiducial::PredictedTag> tags;
    fiducial::VisibilityOptions all = predictor.options();
    all.min_footprint_px = 0;
    fiducial::VisibilityPredictor wide(predictor.map(), predictor.walls(), predictor.camera(), all,
                                       predictor.occluders());
    wide.Predict(geom::LiftToSE3(rough->pose, 0.0) * T_cart_camera, &tags);
    s += fmt::format("; from about ({:.2f}, {:.2f}, {:.0f} deg) the floor plan predicts ",
                     rough->pose.x, rough->pose.y, rough->pose.theta * 180 / M_PI);
    if (tags.empty()) s += "no tag in view";
    for (std::size_t i = 0; i < tags.size(); ++i) {
      const fiducial::MappedFiducial& f =
          predictor.map()[static_cast<std::size_t>(tags[i].map_index)];
      const bool found = std::any_of(r.detections.begin(), r.detections.end(), [&](const auto& d) {
        return static_cast<int>(d.tag_id) == f.id;
      });
      s += fmt::format("{}id {} ({:.0f} px{})", i == 0 ? "" : ", ", f.id, tags[i].footprint_px,
                       found ? ""
                       : tags[i].footprint_px < kReliableFootprintPx
                           ? fmt::format(", not found: below the {:.0f} px the tracker finds",
                                         kReliableFootprintPx)
                           : ", not found");
    }
  }
  return s +
         "; a fix needs one tag near enough for its corners to fix the pose (the fit's sigma "
         "under 5 % of its range) or two tags at distinct bearings, above or below the camera";
}

geom::SE2d RollWheels(const geom::SE2d& pose, double left_rad, double right_rad,
                      double wheel_diameter_m, double track_width_m) {
  const double r = 0.5 * wheel_diameter_m;
  const double ds = 0.5 * r * (left_rad + right_rad);
  const double dtheta = r * (right_rad - left_rad) / track_width_m;
  // Exact arc: the chord has length 2 R sin(dtheta / 2) at half the turn; sinc keeps it finite
  // for straight motion.
  const double half = 0.5 * dtheta;
  const double chord = std::abs(half) < 1e-9 ? ds : ds * std::sin(half) / half;
  geom::SE2d out = pose;
  out.x += chord * std::cos(pose.theta + half);
  out.y += chord * std::sin(pose.theta + half);
  out.theta = geom::SE2d::WrapAngle(pose.theta + dtheta);
  return out;
}

Localizer::Localizer(fiducial::FiducialMap map, const LocalizerOptions& options,
                     const OdometryHistory& odometry)
    : map_(std::move(map)), options_(options), odometry_(odometry) {}

Result<std::unique_ptr<Localizer>> Localizer::Create(const scene::Scene& scene,
                                                     fiducial::FiducialMap map,
                                                     const camera::CameraModel& camera,
                                                     const LocalizerOptions& options,
                                                     const OdometryHistory& odometry) {
  const std::size_t needed = options.corner_bearings ? 1 : 2;
  if (map.size() < needed) {
    return FailedPrecondition("the fiducial map of scene '" + scene.name + "' has " +
                              std::to_string(map.size()) +
                              " fiducials; the live pose needs at least " + std::to_string(needed) +
                              (options.corner_bearings ? "" : " (tracking.bearings: centres)"));
  }
  std::unique_ptr<Localizer> l(new Localizer(std::move(map), options, odometry));
  const scene::FloorPlan plan(scene);
  SOI_ASSIGN_OR_RETURN(
      l->tracker_, fiducial::FiducialTracker::Create(l->map_, plan.walls(), camera, options.tracker,
                                                     plan.occluders()));
  SOI_RETURN_IF_ERROR(options.filter.Validate());
  l->filter_ = std::make_unique<tracking::PoseFilter>(l->map_, options.filter);
  l->initializer_ =
      std::make_unique<fiducial::PoseFromBearings>(l->map_, options.filter.T_cart_camera);
  return l;
}

Status Localizer::Reset(const geom::SE2d& pose, const Eigen::Matrix3d& covariance) {
  if (!std::isfinite(pose.x) || !std::isfinite(pose.y) || !std::isfinite(pose.theta) ||
      !covariance.allFinite())
    return InvalidArgument("pose reset: pose and covariance must be finite");
  std::lock_guard lock(mu_);
  reset_pending_ = true;
  reset_pose_ = pose;
  reset_cov_ = covariance;
  return Status::Ok();
}

Status Localizer::Analyze(const capture::FrameView& frame, capture::FrameAnnotations* out) {
  const WheelAngles w = odometry_.At(frame.stamp_ns).value_or(WheelAngles{frame.stamp_ns});
  bool initialised = false;
  {
    std::lock_guard lock(mu_);
    if (reset_pending_) {
      SOI_RETURN_IF_ERROR(filter_->Reset(reset_pose_, reset_cov_));
      reset_pending_ = false;
      initialised_ = true;
      have_wheels_ = false;
    }
    initialised = initialised_;
  }
  if (initialised && have_wheels_) {
    SOI_RETURN_IF_ERROR(filter_->PredictWheels(w.left_rad - last_wheels_.left_rad,
                                               w.right_rad - last_wheels_.right_rad));
  }
  fiducial::PosePrior prior;
  if (initialised) {
    prior = filter_->Prior();
  } else {
    // No idea where the cart is: a prior vague enough that the tracker searches the frame.
    prior.position_sigma_m = 1e3;
    prior.heading_sigma_rad = 10.0;
  }
  if (!initialised || frames_without_fix_ >= kLostFrames) {
    // Lost or never found: the whole frame at full resolution (decimation 2 misses small tags),
    // every frame until the pose is back.
    SOI_RETURN_IF_ERROR(tracker_->DetectFullFrame(frame.gray, 1.0, &result_));
  } else {
    SOI_RETURN_IF_ERROR(tracker_->Track(frame.gray, prior, &result_));
  }

  const std::vector<fiducial::Bearing>& bearings =
      options_.corner_bearings ? result_.corner_bearings : result_.bearings;
  const int tags_for_fix = options_.corner_bearings ? 1 : options_.filter.min_fiducials;
  bool fresh_init = false;
  tracking::FilterUpdateStats stats;
  std::string no_fix_reason;
  if (!initialised) {
    Result<fiducial::PlanarPoseEstimate> est = initializer_->Estimate(bearings);
    if (!est.ok()) {
      no_fix_reason = NoFixDiagnosis(result_, est.status(), initializer_->last_refused(),
                                     tracker_->predictor(), options_.filter.T_cart_camera);
    } else {
      // The fit's covariance is honest but can be tiny; a floor keeps the first updates from
      // being gated away by a slightly optimistic start.
      Eigen::Matrix3d cov = est->covariance;
      cov.diagonal() += Eigen::Vector3d(1e-4, 1e-4, 1e-4);
      SOI_RETURN_IF_ERROR(filter_->Reset(est->pose, cov));
      initialised = fresh_init = true;
      GetLogger("cart.pose")
          ->info("first fix from {} tag(s), {} bearings: ({:.3f}, {:.3f}, {:.1f} deg)",
                 result_.detections.size(), est->inliers, est->pose.x, est->pose.y,
                 est->pose.theta * 180 / M_PI);
    }
  }
  if (initialised && !fresh_init) {
    const std::size_t distrusted_before = filter_->distrusted_tags().size();
    stats = filter_->Update(bearings);
    for (std::size_t k = distrusted_before; k < filter_->distrusted_tags().size(); ++k) {
      const fiducial::MappedFiducial& f =
          map_[static_cast<std::size_t>(filter_->distrusted_tags()[k])];
      GetLogger("cart.pose")
          ->warn(
              "fiducial {} contradicted by the tags seen with it: not used for the live pose "
              "any more (its surveyed position may be a blunder; the bundle adjustment "
              "re-estimates it)",
              f.id);
    }
    // Every bearing of a frame gated away while no frame has given a fix for a while: the
    // filter is sure of a wrong pose (wheel slip beyond its odometry model). Start again from
    // the bearings alone, less those of tags the filter no longer trusts.
    frames_without_fix_ = stats.tags >= tags_for_fix ? 0 : frames_without_fix_ + 1;
    gated_frames_ =
        (stats.accepted == 0 && stats.gated - stats.distrusted >= 2) ? gated_frames_ + 1 : 0;
    if (gated_frames_ >= 1 && frames_without_fix_ >= kGatedFramesToReset) {
      std::vector<fiducial::Bearing> trusted;
      const std::vector<int>& gone = filter_->distrusted_tags();
      for (const fiducial::Bearing& b : bearings)
        if (std::find(gone.begin(), gone.end(), b.map_index) == gone.end()) trusted.push_back(b);
      Result<fiducial::PlanarPoseEstimate> est = initializer_->Estimate(trusted);
      if (est.ok()) {
        Eigen::Matrix3d cov = est->covariance;
        cov.diagonal() += Eigen::Vector3d(1e-4, 1e-4, 1e-4);
        SOI_RETURN_IF_ERROR(filter_->Reset(est->pose, cov));
        GetLogger("cart.pose")
            ->warn("pose re-initialised from {} bearings after {} frames of rejected bearings",
                   est->inliers, gated_frames_);
        stats = {};
        stats.accepted = est->inliers;
        stats.tags = static_cast<int>(result_.detections.size());
        ++reinitialisations_;
        frames_without_fix_ = 0;
      }
      gated_frames_ = 0;
    }
  }
  if (fresh_init) {
    stats.accepted = static_cast<int>(bearings.size());
    stats.tags = static_cast<int>(result_.detections.size());
  }

  out->detections = result_.detections;
  if (initialised) {
    dataset::FrameRecord rec;
    filter_->FillRecord(stats, &rec);
    out->has_pose = true;
    out->position = rec.position;
    out->orientation = rec.orientation;
    out->covariance = rec.covariance;
    out->flags = rec.flags;
  } else {
    out->flags |= dataset::kFlagPoseInvalid | dataset::kFlagFewFiducials;
  }

  std::lock_guard lock(mu_);
  initialised_ = initialised;
  last_wheels_ = w;
  have_wheels_ = true;
  ++live_.frames;
  live_.valid = initialised;
  live_.stamp_ns = frame.stamp_ns;
  if (initialised) {
    live_.pose = filter_->pose();
    live_.covariance = filter_->covariance();
    odom_pose_ = filter_->odometry_pose();
  }
  const bool fix = stats.tags >= tags_for_fix;
  if (fix) ++live_.fixes;
  live_.source = !initialised ? LivePoseSource::kNone
                 : fix        ? LivePoseSource::kFiducials
                              : LivePoseSource::kOdometry;
  live_.visible_ids.clear();
  for (const dataset::FiducialDetection& d : result_.detections)
    live_.visible_ids.push_back(d.tag_id);
  live_.predicted = result_.stats.predicted;
  live_.tracking_ms = result_.stats.ms;
  if (no_fix_reason != live_.no_fix_reason && !no_fix_reason.empty())
    GetLogger("cart.pose")->info("no fix yet: {}", no_fix_reason);
  live_.no_fix_reason = std::move(no_fix_reason);
  return Status::Ok();
}

bool Localizer::At(std::int64_t stamp_ns, capture::PoseSample* out) {
  const std::optional<WheelAngles> w = odometry_.At(stamp_ns);
  if (!w) return false;
  out->encoder_left = w->left_counts;
  out->encoder_right = w->right_counts;
  const geom::SE2d odom = Odometry(*w);
  out->odom_x = odom.x;
  out->odom_y = odom.y;
  out->odom_theta = odom.theta;
  const LivePose live = Live();
  if (!live.valid) return true;
  // The analyzer's pose is the frame's; this one backs it up only when the analyzer failed.
  const geom::SE3d T = geom::LiftToSE3(live.pose, 0.0) * options_.filter.T_cart_camera;
  out->has_live_pose = true;
  out->position = {T.translation().x(), T.translation().y(), T.translation().z()};
  out->orientation = {T.rotation().w(), T.rotation().x(), T.rotation().y(), T.rotation().z()};
  return true;
}

geom::SE2d Localizer::Odometry(const WheelAngles& w) const {
  // Dead reckoning from the wheels' start as one arc: what the record's odom_* fields are
  // documented to hold is the integrated pose, which the filter keeps; this straight-from-start
  // version is only the fallback of At() before the filter has run.
  std::lock_guard lock(mu_);
  if (have_wheels_ && initialised_) {
    return RollWheels(odom_pose_, w.left_rad - last_wheels_.left_rad,
                      w.right_rad - last_wheels_.right_rad, options_.wheel_diameter_m,
                      options_.track_width_m);
  }
  return RollWheels({}, w.left_rad, w.right_rad, options_.wheel_diameter_m, options_.track_width_m);
}

LivePose Localizer::Live() const {
  const std::optional<WheelAngles> now = odometry_.Latest();
  std::lock_guard lock(mu_);
  LivePose l = live_;
  // Without frames for a while (a stalled camera) the pose is dead reckoning, whatever the last
  // frame had.
  if (l.valid && now && now->stamp_ns - l.stamp_ns > kStaleFrameNs)
    l.source = LivePoseSource::kOdometry;
  if (l.valid && now && have_wheels_ && now->stamp_ns > l.stamp_ns) {
    l.pose = RollWheels(l.pose, now->left_rad - last_wheels_.left_rad,
                        now->right_rad - last_wheels_.right_rad, options_.wheel_diameter_m,
                        options_.track_width_m);
    l.stamp_ns = now->stamp_ns;
  }
  return l;
}

}  // namespace soi::cart::daemon
