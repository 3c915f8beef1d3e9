#include "soi/hw_sim/objects/rough_mesh.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace soi::sim {

using scene::Vec3d;

Status RoughMeshOptions::Validate() const {
  if (!(offset_m >= 0)) return InvalidArgument("rough mesh: offset_m must be >= 0");
  if (offset_bumps < 0) return InvalidArgument("rough mesh: offset_bumps must be >= 0");
  if (!std::isfinite(bias_m)) return InvalidArgument("rough mesh: bias_m must be finite");
  if (!(noise_m >= 0)) return InvalidArgument("rough mesh: noise_m must be >= 0");
  if (holes < 0) return InvalidArgument("rough mesh: holes must be >= 0");
  if (!(hole_radius_frac >= 0 && hole_radius_frac < 1))
    return InvalidArgument("rough mesh: hole_radius_frac must be in [0, 1)");
  if (!(missing_cap_frac >= 0 && missing_cap_frac < 0.5))
    return InvalidArgument("rough mesh: missing_cap_frac must be in [0, 0.5)");
  return Status::Ok();
}

std::string RoughMeshReport::ToString() const {
  return fmt::format(
      "{} vertices, {} faces ({} removed in holes), {} vertices cut flat, {:.1f} mm RMS from "
      "the truth",
      vertices, faces, faces_removed, vertices_cut, rms_offset_m * 1e3);
}

Result<scene::TriangleMesh> DegradeMesh(const scene::TriangleMesh& truth, const RoughMeshOptions& o,
                                        RoughMeshReport* report) {
  SOI_RETURN_IF_ERROR(o.Validate());
  if (truth.vertices.empty() || truth.faces.empty())
    return InvalidArgument("rough mesh: the true mesh is empty");
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_int_distribution<std::size_t> pick(0, truth.vertices.size() - 1);
  const std::size_t nv = truth.vertices.size();
  // Vertex normals, the centroid and the extent.
  const std::vector<Vec3d> normal = scene::VertexNormals(truth);
  Vec3d centre = Vec3d::Zero();
  for (const Vec3d& p : truth.vertices) centre += p;
  centre /= static_cast<double>(nv);
  double extent = 0;
  for (const Vec3d& p : truth.vertices) extent = std::max(extent, (p - centre).norm());
  // The smooth offset: Gaussian bumps of either sign about random vertices.
  struct Bump {
    Vec3d at;
    double amplitude;
  };
  std::vector<Bump> bumps;
  for (int i = 0; i < o.offset_bumps; ++i) {
    bumps.push_back({truth.vertices[pick(rng)],
                     o.offset_m * (i % 2 == 0 ? 1.0 : -1.0) * (0.6 + 0.4 * std::abs(n01(rng)))});
  }
  const double s2 = std::pow(0.35 * extent, 2);
  scene::TriangleMesh out = truth;
  RoughMeshReport r;
  double ss = 0;
  for (std::size_t i = 0; i < nv; ++i) {
    const Vec3d& n = normal[i];
    double d = o.bias_m + o.noise_m * n01(rng);
    for (const Bump& b : bumps)
      d += b.amplitude * std::exp(-(truth.vertices[i] - b.at).squaredNorm() / (2 * s2));
    out.vertices[i] += d * n;
  }
  // A missing part: the cap beyond a plane across a random direction, flattened onto it.
  if (o.missing_cap_frac > 0) {
    Vec3d u(n01(rng), n01(rng), n01(rng));
    u.normalize();
    double top = -1e300;
    for (const Vec3d& p : out.vertices) top = std::max(top, (p - centre).dot(u));
    const double cut = top - o.missing_cap_frac * 2 * extent;
    for (Vec3d& p : out.vertices) {
      const double h = (p - centre).dot(u);
      if (h > cut) {
        p -= (h - cut) * u;
        ++r.vertices_cut;
      }
    }
  }
  // Holes: faces about random vertices removed.
  const double hole_r = o.hole_radius_frac * extent;
  std::vector<Vec3d> hole_at;
  for (int i = 0; i < o.holes; ++i) hole_at.push_back(truth.vertices[pick(rng)]);
  std::vector<std::array<int, 3>> kept;
  for (const auto& f : out.faces) {
    const Vec3d c = (truth.vertices[static_cast<std::size_t>(f[0])] +
                     truth.vertices[static_cast<std::size_t>(f[1])] +
                     truth.vertices[static_cast<std::size_t>(f[2])]) /
                    3.0;
    bool in_hole = false;
    for (const Vec3d& h : hole_at) in_hole |= (c - h).norm() < hole_r;
    if (in_hole) {
      ++r.faces_removed;
    } else {
      kept.push_back(f);
    }
  }
  out.faces = std::move(kept);
  for (std::size_t i = 0; i < nv; ++i) ss += (out.vertices[i] - truth.vertices[i]).squaredNorm();
  r.vertices = static_cast<int>(nv);
  r.faces = static_cast<int>(out.faces.size());
  r.rms_offset_m = std::sqrt(ss / static_cast<double>(nv));
  if (report) *report = r;
  return out;
}

}  // namespace soi::sim
