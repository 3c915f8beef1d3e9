#include "calibration_synthetic.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <random>

#include "camera_specs.hpp"
#include "soi/common/dataset/writer.hpp"

namespace soi::calib::testing {

namespace {

SE3d PlanarPose(double x, double y, double yaw, double z) {
  return geom::LiftToSE3(SE2d{x, y, yaw}, z);
}

Vec3d RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  Vec3d v(n(rng), n(rng), n(rng));
  return v.norm() > 1e-12 ? Vec3d(v.normalized()) : Vec3d(Vec3d::UnitX());
}

// Zigzag passes over the walkable floor, alternating x and y lines, until `count` points.
std::vector<SE2d> Walk(const scene::FloorPlan& floor, int count, double spacing, double step) {
  const Eigen::AlignedBox3d b = floor.Bounds();
  std::vector<SE2d> out;
  for (int pass = 0; static_cast<int>(out.size()) < count && pass < 64; ++pass) {
    const bool along_x = pass % 2 == 0;
    const double offset = ((pass / 2) % 2 == 0 ? 0.5 : 0.0) * spacing + 0.13 * (pass / 4);
    const double lo = along_x ? b.min().y() : b.min().x();
    const double hi = along_x ? b.max().y() : b.max().x();
    const double a0 = along_x ? b.min().x() : b.min().y();
    const double a1 = along_x ? b.max().x() : b.max().y();
    int line = 0;
    for (double c = lo + offset; c <= hi && static_cast<int>(out.size()) < count; c += spacing) {
      const bool forward = line++ % 2 == 0;
      const int n = static_cast<int>((a1 - a0) / step);
      for (int i = 0; i <= n && static_cast<int>(out.size()) < count; ++i) {
        const double a = forward ? a0 + i * step : a1 - i * step;
        const Vec2d p = along_x ? Vec2d(a, c) : Vec2d(c, a);
        if (!floor.IsWalkable(p)) continue;
        double yaw = along_x ? (forward ? 0.0 : M_PI) : (forward ? M_PI_2 : -M_PI_2);
        yaw += 0.15 * std::sin(0.7 * a);  // the cart weaves a little
        out.push_back({p.x(), p.y(), SE2d::WrapAngle(yaw)});
      }
    }
  }
  return out;
}

}  // namespace

camera::CameraSpec TrueNonTelecentricCamera() {
  // The test camera, less its mirror offsets: the intrinsic fit holds them (they are exactly a
  // shift of every pose), so the truth it is compared with has none.
  camera::CameraSpec spec = camera::testing::NonTelecentricSpec();
  for (const char* k : {"offset_x", "offset_y", "offset_z"}) spec.parameters[k] = 0.0;
  return spec;
}

SyntheticData MakeSyntheticFromPoses(const std::vector<SE3d>& true_poses,
                                     const std::vector<scene::Fiducial>& tags,
                                     const SyntheticOptions& o, const scene::FloorPlan* floor) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u01(0, 1);
  std::mt19937_64 out_rng(o.seed ^ 0x9e3779b97f4a7c15ULL);
  std::uniform_real_distribution<double> out_u(0, 1);
  auto cam_or = camera::CreateCameraModel(o.true_camera);
  if (!cam_or.ok()) throw std::invalid_argument(cam_or.status().message());
  const camera::CameraModel& cam = *cam_or.value();

  SyntheticData d;
  CalibrationProblem& p = d.problem;
  p.camera = o.start_camera.model.empty() ? o.true_camera : o.start_camera;
  for (const scene::Fiducial& f : tags) {
    FiducialPrior prior;
    prior.family = std::string(scene::TagFamilyName(f.family));
    prior.id = f.id;
    prior.size = f.size;
    const Vec3d dp = RandomUnit(rng) * (o.prior_error_max_m * u01(rng));
    const Vec3d dr = RandomUnit(rng) * (o.prior_rotation_error_rad * n01(rng));
    prior.T_world_tag = SE3d(f.pose.rotation() * SE3d::ExpSO3(dr), f.pose.translation() + dp);
    prior.sigma_position_m = o.prior_sigma_position_m;
    prior.sigma_rotation_rad = o.prior_sigma_rotation_rad;
    p.fiducials.push_back(prior);
    d.true_tags.push_back(f.pose);
  }
  d.true_poses = true_poses;
  SE2d odo = geom::ProjectToSE2(true_poses.empty() ? SE3d() : true_poses[0]);
  const double cos_view = std::cos(o.max_view_angle_deg * M_PI / 180.0);
  for (size_t i = 0; i < true_poses.size(); ++i) {
    const SE3d& T = true_poses[i];
    if (i > 0) {
      const SE2d delta =
          geom::ProjectToSE2(true_poses[i - 1]).inverse() * geom::ProjectToSE2(true_poses[i]);
      const double dist = std::hypot(delta.x, delta.y);
      const SE2d noisy{delta.x + o.odometry_fraction * dist * n01(rng),
                       delta.y + o.odometry_fraction * dist * n01(rng),
                       delta.theta + o.odometry_rad_per_m * dist * n01(rng)};
      odo = odo * noisy;
    }
    Frame f;
    f.frame_number = i;
    f.has_odometry = true;
    f.odometry = odo;
    if (o.initial == InitialPose::kOdometry) {
      f.T_world_camera = geom::LiftToSE3(odo, T.translation().z());
    } else {
      const Vec3d dt(o.live_pose_sigma_m * n01(rng), o.live_pose_sigma_m * n01(rng),
                     0.2 * o.live_pose_sigma_m * n01(rng));
      const Vec3d dr(0.1 * o.live_pose_sigma_rad * n01(rng), 0.1 * o.live_pose_sigma_rad * n01(rng),
                     o.live_pose_sigma_rad * n01(rng));
      f.T_world_camera = SE3d(SE3d::ExpSO3(dr) * T.rotation(), T.translation() + dt);
    }
    p.frames.push_back(f);
    const SE3d T_cw = T.inverse();
    const Vec3d& eye = T.translation();
    for (size_t j = 0; j < tags.size(); ++j) {
      const scene::Fiducial& tag = tags[j];
      const Vec3d to_eye = eye - tag.pose.translation();
      const double range = to_eye.norm();
      if (!(range > 1e-9 && range <= o.max_range_m)) continue;
      if (tag.normal().dot(to_eye) < cos_view * range) continue;
      if (floor != nullptr &&
          !floor->Visible(eye.head<2>(), Vec3d(tag.pose.translation()).head<2>())) {
        continue;
      }
      std::array<Vec2d, kCornersPerTag> px;
      bool ok = true;
      for (int k = 0; k < kCornersPerTag && ok; ++k) {
        ok = cam.Project(T_cw * (tag.pose * CornerInTag(k, tag.size)),
                         &px[static_cast<size_t>(k)]) &&
             cam.InImage(px[static_cast<size_t>(k)]);
      }
      if (!ok) continue;
      double shortest = 1e300;
      for (size_t k = 0; k < 4; ++k)
        shortest = std::min(shortest, (px[k] - px[(k + 1) % 4]).norm());
      if (shortest < o.min_footprint_px) continue;
      Vec2d outlier = Vec2d::Zero();
      if (o.outlier_fraction > 0 && out_u(out_rng) < o.outlier_fraction) {
        const double len =
            o.outlier_min_px + (o.outlier_max_px - o.outlier_min_px) * out_u(out_rng);
        const double dir = 2 * M_PI * out_u(out_rng);
        outlier = len * Vec2d(std::cos(dir), std::sin(dir));
        ++d.outliers_added;
      }
      for (int k = 0; k < kCornersPerTag; ++k) {
        Observation ob;
        ob.frame = static_cast<int>(i);
        ob.fiducial = static_cast<int>(j);
        ob.corner = k;
        ob.pixel = px[static_cast<size_t>(k)] + o.pixel_sigma * Vec2d(n01(rng), n01(rng)) + outlier;
        ob.sigma_px = o.pixel_sigma > 0 ? o.pixel_sigma : 0.1;
        p.AddObservation(ob);
      }
    }
  }
  for (int k = 0; k < o.non_finite_detections && !p.frames.empty(); ++k) {
    Observation ob;
    ob.frame = k % static_cast<int>(p.frames.size());
    ob.fiducial = 0;
    ob.corner = k % kCornersPerTag;
    ob.pixel = k % 2 == 0 ? Vec2d(std::nan(""), 10.0) : Vec2d(10.0, INFINITY);
    ob.sigma_px = 0.5;
    p.AddObservation(ob);
    ++d.non_finite_added;
  }
  return d;
}

Result<SyntheticData> MakeSynthetic(const SyntheticOptions& o) {
  SOI_ASSIGN_OR_RETURN(const scene::Scene scene, scene::LoadScene(o.scene_file));
  const scene::FloorPlan floor(scene);
  const std::vector<SE2d> walk = Walk(floor, o.frames, o.line_spacing_m, o.step_m);
  if (walk.empty()) return InvalidArgument(o.scene_file.string() + ": no walkable point");
  std::vector<SE3d> poses;
  poses.reserve(walk.size());
  for (const SE2d& w : walk) poses.push_back(PlanarPose(w.x, w.y, w.theta, o.camera_height_m));
  return MakeSyntheticFromPoses(poses, scene.fiducials, o, &floor);
}

Errors Compare(const std::vector<SE3d>& poses, const std::vector<SE3d>& tags,
               const std::vector<SE3d>& true_poses, const std::vector<SE3d>& true_tags,
               bool align) {
  SE3d A;  // maps the estimate onto the truth
  if (align && tags.size() >= 3) {
    Eigen::Matrix3Xd src(3, tags.size()), dst(3, tags.size());
    for (size_t j = 0; j < tags.size(); ++j) {
      src.col(static_cast<Eigen::Index>(j)) = tags[j].translation();
      dst.col(static_cast<Eigen::Index>(j)) = true_tags[j].translation();
    }
    const Eigen::Matrix4d m = Eigen::umeyama(src, dst, false);
    A = SE3d(geom::Mat3d(m.topLeftCorner<3, 3>()), Vec3d(m.topRightCorner<3, 1>()));
  }
  Errors e;
  double sp = 0, sr = 0, sf = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    const SE3d est = A * poses[i];
    sp += (est.translation() - true_poses[i].translation()).squaredNorm();
    const double ang =
        Eigen::AngleAxisd(est.rotation().conjugate() * true_poses[i].rotation()).angle();
    sr += ang * ang;
  }
  for (size_t j = 0; j < tags.size(); ++j) {
    sf += ((A * tags[j]).translation() - true_tags[j].translation()).squaredNorm();
  }
  e.position_rms_m = poses.empty() ? 0 : std::sqrt(sp / static_cast<double>(poses.size()));
  e.rotation_rms_deg =
      poses.empty() ? 0 : std::sqrt(sr / static_cast<double>(poses.size())) * 180.0 / M_PI;
  e.fiducial_rms_m = tags.empty() ? 0 : std::sqrt(sf / static_cast<double>(tags.size()));
  return e;
}

}  // namespace soi::calib::testing

namespace soi::calib::testing {

Status WriteSyntheticDataset(const std::filesystem::path& dir, const CalibrationProblem& p,
                             bool drop_orientation) {
  dataset::Metadata m;
  m.software_version = "calibration synthetic";
  m.camera_intrinsics = {{"model", p.camera.model},
                         {"width", p.camera.width},
                         {"height", p.camera.height},
                         {"parameters", p.camera.parameters}};
  std::vector<std::string> families;
  nlohmann::json fids = nlohmann::json::array();
  for (const FiducialPrior& f : p.fiducials) {
    if (std::find(families.begin(), families.end(), f.family) == families.end()) {
      families.push_back(f.family);
    }
    const Vec3d t = f.T_world_tag.translation();
    const auto& q = f.T_world_tag.rotation();
    nlohmann::json j = {{"family", f.family},
                        {"id", f.id},
                        {"size", f.size},
                        {"position", {t.x(), t.y(), t.z()}},
                        {"sigma_position_m", f.sigma_position_m}};
    if (!drop_orientation) {
      j["quaternion"] = {q.w(), q.x(), q.y(), q.z()};
      j["sigma_rotation_rad"] = f.sigma_rotation_rad;
    }
    fids.push_back(j);
  }
  m.fiducials = fids;
  SOI_ASSIGN_OR_RETURN(auto writer, dataset::DatasetWriter::Create(dir, m));
  const std::vector<uint8_t> jpeg = {0xFF, 0xD8, 0xFF, 0xD9};
  std::vector<std::vector<const Observation*>> by_frame(p.frames.size());
  for (const Observation& o : p.observations) by_frame[static_cast<size_t>(o.frame)].push_back(&o);
  for (size_t i = 0; i < p.frames.size(); ++i) {
    const Frame& f = p.frames[i];
    dataset::FrameRecord r;
    r.frame_number = f.frame_number;
    r.capture_time_ns = static_cast<int64_t>(i) * 100'000'000;
    r.odom_x = f.odometry.x;
    r.odom_y = f.odometry.y;
    r.odom_theta = f.odometry.theta;
    const Vec3d t = f.T_world_camera.translation();
    const auto& q = f.T_world_camera.rotation();
    r.position = {t.x(), t.y(), t.z()};
    r.orientation = {q.w(), q.x(), q.y(), q.z()};
    // One detection per (frame, fiducial) with its four corners.
    std::map<int, dataset::FiducialDetection> dets;
    for (const Observation* o : by_frame[i]) {
      const FiducialPrior& fp = p.fiducials[static_cast<size_t>(o->fiducial)];
      dataset::FiducialDetection& d = dets[o->fiducial];
      d.family_id = static_cast<uint16_t>(std::find(families.begin(), families.end(), fp.family) -
                                          families.begin());
      d.tag_id = static_cast<uint32_t>(fp.id);
      d.corners[static_cast<size_t>(2 * o->corner)] = static_cast<float>(o->pixel.x());
      d.corners[static_cast<size_t>(2 * o->corner + 1)] = static_cast<float>(o->pixel.y());
    }
    for (auto& [id, d] : dets) {
      // The centre as the detector reports it: where the diagonals cross (the projected centre
      // of a planar square seen through a locally projective image).
      const Eigen::Vector2d a(d.corners[0], d.corners[1]), b(d.corners[2], d.corners[3]),
          c(d.corners[4], d.corners[5]), e(d.corners[6], d.corners[7]);
      const Eigen::Vector2d u = c - a, v = e - b;
      const double den = u.x() * v.y() - u.y() * v.x();
      const Eigen::Vector2d mid =
          std::abs(den) > 1e-12
              ? Eigen::Vector2d(a + u * (((b - a).x() * v.y() - (b - a).y() * v.x()) / den))
              : Eigen::Vector2d(0.25 * (a + b + c + e));
      d.centre = {static_cast<float>(mid.x()), static_cast<float>(mid.y())};
      r.detections.push_back(d);
    }
    SOI_RETURN_IF_ERROR(writer->Append(r, jpeg));
  }
  return writer->Close();
}

}  // namespace soi::calib::testing
