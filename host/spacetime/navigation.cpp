#include "soi/host/spacetime/navigation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "soi/common/core/stats.hpp"

namespace soi::spacetime {

Result<NavigationSpace> NavigationSpace::Build(const Rig& rig, const std::vector<int>& counts,
                                               const std::vector<double>& fps,
                                               const SyncResult& sync, const NavigationOptions& o) {
  const std::size_t n = rig.cameras.size();
  if (counts.size() != n || fps.size() != n || sync.offsets.size() != n)
    return InvalidArgument(
        "navigation space: frame counts, rates and offsets must cover every "
        "camera of the rig");
  if (!(o.frames_per_unit > 0)) return InvalidArgument("navigation space: frames_per_unit > 0");
  NavigationSpace s;
  s.dim_ = o.manifold_dimension != 0 ? o.manifold_dimension : (rig.rows > 1 ? 2 : 1);
  if (s.dim_ != 1 && s.dim_ != 2) return InvalidArgument("navigation space: dimension 1 or 2");
  // Cylindrical mapping about the aimed-at point: azimuth and elevation of every camera, the
  // azimuth measured from the rig's mean direction (no wrap-around inside a rig).
  geom::Vec3d mean = geom::Vec3d::Zero();
  for (const RigCameraEntry& c : rig.cameras) {
    const geom::Vec3d d = c.position - rig.target;
    if (d.norm() < 1e-6)
      return InvalidArgument("navigation space: camera " + c.name +
                             " stands on the target point; rig.json's target must be the point "
                             "the cameras look at");
    mean += d.normalized();
  }
  const double mean_az = std::atan2(mean.y(), mean.x());
  std::vector<geom::Vec2d> deg(n);
  for (std::size_t i = 0; i < n; ++i) {
    const geom::Vec3d d = rig.cameras[i].position - rig.target;
    double az = std::atan2(d.y(), d.x()) - mean_az;
    az = std::atan2(std::sin(az), std::cos(az));
    const double el = std::atan2(d.z(), std::hypot(d.x(), d.y()));
    // Seen from above (z up), a camera to the right of another (as they look at the target)
    // stands at a larger azimuth about the target: u grows to the right, v upwards. The
    // renderer's depth order relies on it (nearer points move left when the camera moves right).
    deg[i] = geom::Vec2d(az, el) * 180 / M_PI;
    if (s.dim_ == 1) deg[i].y() = 0;
  }
  // Median distance to the nearest other camera: one unit of the manifold.
  std::vector<double> nearest;
  for (std::size_t i = 0; i < n; ++i) {
    double best = 1e300;
    for (std::size_t j = 0; j < n; ++j)
      if (j != i && (deg[j] - deg[i]).norm() > 1e-9)
        best = std::min(best, (deg[j] - deg[i]).norm());
    if (best < 1e300) nearest.push_back(best);
  }
  if (nearest.empty())
    return InvalidArgument(
        "navigation space: every camera stands at one position; a camera "
        "manifold needs at least two distinct directions");
  s.spacing_deg_ = Percentile(nearest, 0.5);
  s.cams_.resize(n);
  for (std::size_t i = 0; i < n; ++i) s.cams_[i] = deg[i] / s.spacing_deg_;
  s.time_scale_ = fps[0] / o.frames_per_unit;
  s.common_begin_ = -1e300;
  s.common_end_ = 1e300;
  for (std::size_t c = 0; c < n; ++c) {
    if (counts[c] < 1 || !(fps[c] > 0))
      return InvalidArgument("navigation space: camera " + rig.cameras[c].name +
                             " has no frames or no frame rate");
    s.first_id_.push_back(s.frames_.size());
    s.counts_.push_back(counts[c]);
    for (int k = 0; k < counts[c]; ++k)
      s.frames_.push_back({static_cast<int>(c), k, k / fps[c] + sync.offsets[c].offset_s});
    s.common_begin_ = std::max(s.common_begin_, sync.offsets[c].offset_s);
    s.common_end_ = std::min(s.common_end_, (counts[c] - 1) / fps[c] + sync.offsets[c].offset_s);
  }
  if (s.dim_ == 1) {
    std::vector<nav::Sample2> samples;
    for (nav::SampleId id = 0; id < s.frames_.size(); ++id)
      samples.push_back(
          {id, geom::Vec2d(s.cams_[static_cast<std::size_t>(s.frames_[id].camera)].x(),
                           s.frames_[id].time_s * s.time_scale_)});
    s.d2_ = std::make_shared<nav::Delaunay2>();
    s.d2_->insert(samples);
  } else {
    std::vector<nav::Sample3> samples;
    for (nav::SampleId id = 0; id < s.frames_.size(); ++id) {
      const geom::Vec2d c = s.cams_[static_cast<std::size_t>(s.frames_[id].camera)];
      samples.push_back({id, geom::Vec3d(c.x(), c.y(), s.frames_[id].time_s * s.time_scale_)});
    }
    s.d3_ = std::make_shared<nav::Delaunay3>();
    s.d3_->insert(samples);
  }
  return s;
}

nav::SampleId NavigationSpace::id_of(int camera, int index) const {
  if (camera < 0 || static_cast<std::size_t>(camera) >= counts_.size() || index < 0 ||
      index >= counts_[static_cast<std::size_t>(camera)])
    return nav::kNoSample;
  return first_id_[static_cast<std::size_t>(camera)] + static_cast<nav::SampleId>(index);
}

std::vector<nav::Edge> NavigationSpace::edges() const {
  return d2_ ? d2_->edges() : d3_->edges();
}

std::vector<nav::DuplicateMerge> NavigationSpace::duplicates() const {
  return d2_ ? d2_->duplicates() : d3_->duplicates();
}

std::size_t NavigationSpace::simplex_count() const {
  return d2_ ? d2_->triangles().size() : d3_->tetrahedra().size();
}

nav::Location NavigationSpace::Locate(const NavPoint& p) const {
  if (d2_) return d2_->locate(geom::Vec2d(p.u, p.time_s * time_scale_));
  return d3_->locate(geom::Vec3d(p.u, p.v, p.time_s * time_scale_));
}

nav::SampleId NavigationSpace::Nearest(const NavPoint& p) const {
  const std::vector<nav::SampleId> k =
      d2_ ? d2_->nearest(geom::Vec2d(p.u, p.time_s * time_scale_), 1)
          : d3_->nearest(geom::Vec3d(p.u, p.v, p.time_s * time_scale_), 1);
  return k.empty() ? nav::kNoSample : k.front();
}

NavPoint NavigationSpace::PointOf(nav::SampleId id) const {
  const FrameRef& f = frames_.at(id);
  const geom::Vec2d c = cams_[static_cast<std::size_t>(f.camera)];
  return {c.x(), c.y(), f.time_s};
}

std::string NavigationSpace::Describe() const {
  return fmt::format(
      "navigation space: {}-D camera manifold x time, {} frames, {} {}, {} edges, one camera "
      "unit = {:.2f} deg, one time unit = {:.4f} s; every camera filmed {:.3f} .. {:.3f} s{}",
      dim_, frames_.size(), simplex_count(), d2_ ? "triangles" : "tetrahedra", edges().size(),
      spacing_deg_, 1 / time_scale_, common_begin_, common_end_,
      duplicates().empty()
          ? ""
          : fmt::format("; {} frames merged with others at the same point", duplicates().size()));
}

}  // namespace soi::spacetime
