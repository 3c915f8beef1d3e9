#include "soi/host/errormodel/error_model.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "soi/common/geometry/transform.hpp"

namespace soi::errormodel {

namespace {

constexpr double kPi = 3.14159265358979323846;

// What one observation says, precomputed: measured azimuth and elevation.
struct Measured {
  const BearingObs* obs;
  double azimuth;
  double elevation;
};

std::vector<Measured> Usable(std::span<const BearingObs> obs) {
  std::vector<Measured> out;
  for (const BearingObs& o : obs) {
    const Vec3d& d = o.direction;
    if (!d.allFinite() || !o.fiducial.allFinite() || !std::isfinite(o.epsilon_rad) ||
        o.epsilon_rad < 0 || d.squaredNorm() == 0)
      continue;
    out.push_back({&o, std::atan2(d.y(), d.x()), std::atan2(d.z(), std::hypot(d.x(), d.y()))});
  }
  return out;
}

// Whether some heading turns every predicted direction (p to the mapped fiducial) to within
// beta_i(p) of its measured one. For one fiducial the headings that do form an arc: with
// u = (e_u, a_u) predicted and m = (e_m, a_m) measured (elevation, azimuth), the angle between
// u turned by psi and m is at most beta iff cos(a_u + psi - a_m) >= c with
// c = (cos beta - sin e_u sin e_m) / (cos e_u cos e_m). The arcs must meet.
bool Feasible(const Vec2d& p, double camera_z, const std::vector<Measured>& ms, double delta) {
  bool have = false;
  double ref = 0, lo = -kPi, hi = kPi;
  for (const Measured& m : ms) {
    const Vec3d& f = m.obs->fiducial;
    const double horiz = std::hypot(f.x() - p.x(), f.y() - p.y());
    const double dz = f.z() - camera_z;
    const double dist = std::hypot(horiz, dz);
    const double beta = m.obs->epsilon_rad + (dist > delta ? std::asin(delta / dist) : kPi);
    if (beta >= kPi / 2) continue;  // says nothing a heading could not meet
    const double eu = std::atan2(dz, horiz), au = std::atan2(f.y() - p.y(), f.x() - p.x());
    const double cos_both = std::cos(eu) * std::cos(m.elevation);
    const double rest = std::cos(beta) - std::sin(eu) * std::sin(m.elevation);
    if (cos_both <= 1e-12) {  // straight up or down: any heading, if the elevation fits
      if (rest > cos_both) return false;
      continue;
    }
    const double c = rest / cos_both;
    if (c > 1.0) return false;
    if (c <= -1.0) continue;
    const double half = std::acos(c);
    if (half >= kPi / 2) continue;  // too wide to intersect safely on the circle: leave it out
    const double centre = geom::WrapAngle(m.azimuth - au);
    if (!have) {
      have = true;
      ref = centre;
      lo = -half;
      hi = half;
    } else {
      const double k = geom::WrapAngle(centre - ref);
      lo = std::max(lo, k - half);
      hi = std::min(hi, k + half);
    }
    if (lo > hi) return false;
  }
  return true;
}

}  // namespace

Status ErrorModelOptions::Validate() const {
  if (!(fiducial_bound_m >= 0) || !std::isfinite(fiducial_bound_m))
    return InvalidArgument("error_model.fiducial_bound_m: expected a finite value >= 0");
  if (directions < 8 || directions > 4096) {
    return InvalidArgument("error_model.directions " + std::to_string(directions) +
                           ": expected 8..4096");
  }
  if (!(resolution_m > 0) || !std::isfinite(resolution_m))
    return InvalidArgument("error_model.resolution_m: expected a finite value > 0");
  if (!(max_radius_m > resolution_m) || !std::isfinite(max_radius_m))
    return InvalidArgument("error_model.max_radius_m: expected a finite value > resolution_m");
  return Status::Ok();
}

bool InRegion(const Vec2d& p, double camera_z, std::span<const BearingObs> obs,
              double fiducial_bound_m) {
  return Feasible(p, camera_z, Usable(obs), fiducial_bound_m);
}

RegionBound BoundRegion(const Vec2d& estimate, double camera_z, std::span<const BearingObs> obs,
                        const ErrorModelOptions& o) {
  RegionBound out;
  std::vector<Measured> ms = Usable(obs);
  // Nearest fiducials first: their constraints change fastest with position, so a point outside
  // the region is usually rejected by the first one tested.
  std::sort(ms.begin(), ms.end(), [&](const Measured& a, const Measured& b) {
    return (a.obs->fiducial.head<2>() - estimate).squaredNorm() <
           (b.obs->fiducial.head<2>() - estimate).squaredNorm();
  });
  out.fiducials = static_cast<int>(ms.size());
  if (!o.Validate().ok() || ms.size() < 2 || !estimate.allFinite() || !std::isfinite(camera_z))
    return out;
  const double h = o.resolution_m;
  out.estimate_in_region = Feasible(estimate, camera_z, ms, o.fiducial_bound_m);
  // March each direction to twice its farthest feasible point so far (and at least 5 cm), so a
  // constraint that is violated briefly does not end the region early; a direction that finds
  // nothing keeps searching to the same reach as the others. Steps of 4 h, and the last feasible
  // one refined to h by bisection (a sliver of the region thinner than 4 h may be missed).
  const double coarse = 4.0 * h;
  double reach = 0.05;
  double farthest = out.estimate_in_region ? 0.0 : -1.0;
  bool unbounded = false;
  out.outline.reserve(static_cast<std::size_t>(o.directions));
  for (int k = 0; k < o.directions && !unbounded; ++k) {
    const double a = 2.0 * kPi * k / o.directions;
    const Vec2d u(std::cos(a), std::sin(a));
    double last = out.estimate_in_region ? 0.0 : -1.0;
    for (double t = coarse; t <= std::max(reach, 2.0 * last); t += coarse) {
      if (t > o.max_radius_m) {
        unbounded = true;
        break;
      }
      if (Feasible(estimate + t * u, camera_z, ms, o.fiducial_bound_m)) {
        last = t;
        if (o.give_up_beyond_m > 0 && t > o.give_up_beyond_m) {
          out.exceeded = true;
          return out;
        }
      }
    }
    if (last >= 0 && !unbounded) {
      double lo = last, hi = last + coarse;  // feasible at lo, not found at hi
      while (hi - lo > h) {
        const double mid = 0.5 * (lo + hi);
        (Feasible(estimate + mid * u, camera_z, ms, o.fiducial_bound_m) ? lo : hi) = mid;
      }
      last = lo;
    }
    farthest = std::max(farthest, last);
    reach = std::max(reach, 2.0 * last);
    out.outline.push_back(estimate + std::max(0.0, last) * u);
  }
  if (unbounded || farthest < 0) return out;  // nothing feasible: no honest bound either
  out.bounded = true;
  // A point between two directions is at most (farthest + h) / cos(pi / K) away when the region
  // is star-shaped about the estimate.
  out.bound_m = (farthest + h) / std::cos(kPi / o.directions);
  return out;
}

double AngularBound(const camera::CameraModel& camera, const Vec2d& pixel, double pixel_bound_px) {
  camera::Ray centre;
  if (!camera.Unproject(pixel, &centre) || !centre.direction.allFinite())
    return std::numeric_limits<double>::quiet_NaN();
  const Vec3d c = centre.direction.normalized();
  double worst = 0;
  for (int k = 0; k < 16; ++k) {
    const double a = 2.0 * kPi * k / 16;
    camera::Ray r;
    if (!camera.Unproject(pixel + pixel_bound_px * Vec2d(std::cos(a), std::sin(a)), &r) ||
        !r.direction.allFinite())
      return std::numeric_limits<double>::quiet_NaN();
    worst = std::max(worst, std::acos(std::clamp(c.dot(r.direction.normalized()), -1.0, 1.0)));
  }
  return worst;
}

}  // namespace soi::errormodel
