#include "soi/common/fiducial/visibility.hpp"

#include <algorithm>
#include <cmath>

namespace soi::fiducial {

namespace {

// Whether the segment a-b passes through the prism: the part of it over the convex footprint
// (clipped edge by edge), whose height is linear along it, meets [bottom, top].
bool Crosses(const scene::Occluder& o, const geom::Vec3d& a, const geom::Vec3d& b) {
  const std::size_t n = o.footprint.size();
  if (n < 3) return false;
  double t0 = 0, t1 = 1;
  const geom::Vec2d d = (b - a).head<2>();
  for (std::size_t i = 0; i < n && t0 <= t1; ++i) {
    const geom::Vec2d p = o.footprint[i], q = o.footprint[(i + 1) % n];
    const geom::Vec2d e = q - p;
    // Inside is to the left of a counter-clockwise edge: cross(e, x - p) >= 0.
    const double num = e.x() * (a.y() - p.y()) - e.y() * (a.x() - p.x());
    const double den = e.x() * d.y() - e.y() * d.x();
    if (std::abs(den) < 1e-15) {
      if (num < 0) return false;  // parallel and outside this edge
      continue;
    }
    const double t = -num / den;
    if (den > 0) {
      t0 = std::max(t0, t);  // entering
    } else {
      t1 = std::min(t1, t);  // leaving
    }
  }
  if (t0 > t1) return false;
  const double z0 = a.z() + t0 * (b.z() - a.z()), z1 = a.z() + t1 * (b.z() - a.z());
  return std::min(z0, z1) <= o.top_z && std::max(z0, z1) >= o.bottom_z;
}

}  // namespace

double QuadFootprint(const std::array<geom::Vec2d, 4>& corners) {
  double shortest = 1e300;
  for (std::size_t k = 0; k < 4; ++k)
    shortest = std::min(shortest, (corners[k] - corners[(k + 1) % 4]).norm());
  return shortest;
}

VisibilityPredictor::VisibilityPredictor(const FiducialMap& map, std::vector<scene::Segment> walls,
                                         const camera::CameraModel& camera,
                                         VisibilityOptions options,
                                         std::vector<scene::Occluder> occluders)
    : map_(&map),
      walls_(std::move(walls)),
      occluders_(std::move(occluders)),
      camera_(camera.Clone()),
      options_(options) {}

bool VisibilityPredictor::SightLineClear(const geom::Vec3d& camera_position, int map_index) const {
  // The sight line ends a little in front of the tag: a surveyed tag is off its wall by the
  // survey's error, and one measured a few millimetres behind the wall must not be hidden by the
  // wall it hangs on (every such tag of a real survey would never be predicted).
  constexpr double kStandOff = 0.05;
  const MappedFiducial& f = (*map_)[static_cast<std::size_t>(map_index)];
  geom::Vec2d n = f.pose.rotate(geom::Vec3d::UnitZ()).head<2>();
  if (n.norm() > 1e-6) n.normalize();
  const geom::Vec3d end = f.centre() + kStandOff * geom::Vec3d(n.x(), n.y(), 0);
  if (!scene::SightLineClear(camera_position.head<2>(), end.head<2>(), walls_)) return false;
  for (const scene::Occluder& o : occluders_)
    if (Crosses(o, camera_position, end)) return false;
  return true;
}

void VisibilityPredictor::Predict(const geom::SE3d& T_world_camera,
                                  std::vector<PredictedTag>* out) const {
  out->clear();
  const geom::SE3d T_camera_world = T_world_camera.inverse();
  const geom::Vec3d& eye = T_world_camera.translation();
  const double cos_max_view = std::cos(options_.max_view_angle_rad);
  for (std::size_t i = 0; i < map_->size(); ++i) {
    const MappedFiducial& f = (*map_)[i];
    const geom::Vec3d to_eye = eye - f.centre();
    const double range = to_eye.norm();
    if (!(range >= options_.min_range_m && range <= options_.max_range_m)) continue;
    // The tag must face the camera.
    if (f.pose.rotate(geom::Vec3d::UnitZ()).dot(to_eye) < cos_max_view * range) continue;
    if (!SightLineClear(eye, static_cast<int>(i))) continue;
    PredictedTag t;
    t.map_index = static_cast<int>(i);
    t.range_m = range;
    const geom::Vec3d c_cam = T_camera_world * f.centre();
    t.direction = c_cam.normalized();
    if (!camera_->Project(c_cam, &t.centre_px) || !camera_->InImage(t.centre_px)) continue;
    bool ok = true;
    for (int k = 0; k < kCornersPerTag && ok; ++k) {
      ok = camera_->Project(T_camera_world * f.Point(k), &t.corners[static_cast<std::size_t>(k)]) &&
           camera_->InImage(t.corners[static_cast<std::size_t>(k)]);
    }
    if (!ok) continue;
    t.footprint_px = QuadFootprint(t.corners);
    if (t.footprint_px < options_.min_footprint_px) continue;
    out->push_back(t);
  }
}

}  // namespace soi::fiducial
