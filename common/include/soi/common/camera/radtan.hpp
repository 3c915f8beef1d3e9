// Radial-tangential (Brown-Conrady, OpenCV order) distortion on normalised image coordinates,
// shared by the Mei and pinhole models, with its Newton inverse.
// Stateless; thread-safe.
#pragma once

#include <cmath>

#include "soi/common/camera/scalar.hpp"

namespace soi::camera {

// True when the radial factor's derivative q(s) = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3 (s = r^2,
// q = d(r f(r))/dr) stays positive on [0, r2]: the distortion is one-to-one out to radius
// sqrt(r2). q(0) = 1, so it suffices to test q at r2 and at q's critical points inside.
inline bool RadialMonotonic(double k1, double k2, double k3, double r2) {
  auto q = [&](double s) { return 1 + s * (3 * k1 + s * (5 * k2 + s * 7 * k3)); };
  if (!(q(r2) > 0)) return false;
  auto bad = [&](double s) { return s > 0 && s < r2 && !(q(s) > 0); };
  const double a = 21 * k3, b = 10 * k2, c = 3 * k1;  // q'(s) = a s^2 + b s + c
  if (a == 0) return b == 0 || !bad(-c / b);
  const double disc = b * b - 4 * a * c;
  if (disc < 0) return true;
  const double sq = std::sqrt(disc);
  return !bad((-b + sq) / (2 * a)) && !bad((-b - sq) / (2 * a));
}

// Distorts (x, y); k3 may be zero. Returns false where the radial part is not monotonic out to
// the point's radius (RadialMonotonic), beyond which the mapping folds and cannot be inverted.
template <typename T>
inline bool RadTanDistort(const T& k1, const T& k2, const T& k3, const T& p1, const T& p2,
                          const T& x, const T& y, T* xd, T* yd) {
  const T r2 = x * x + y * y;
  const T r4 = r2 * r2;
  if (!RadialMonotonic(ScalarPart(k1), ScalarPart(k2), ScalarPart(k3), ScalarPart(r2))) {
    return false;
  }
  const T radial = T(1) + k1 * r2 + k2 * r4 + k3 * r4 * r2;
  *xd = x * radial + T(2) * p1 * x * y + p2 * (r2 + T(2) * x * x);
  *yd = y * radial + p1 * (r2 + T(2) * y * y) + T(2) * p2 * x * y;
  return true;
}

// Inverts RadTanDistort by Newton's method on the 2x2 system, starting at the distorted
// point. Stops when a step is below 1e-15 (normalised units) or after max_iterations; returns
// false when the Jacobian is singular, the final step exceeds 1e-12 or the result lies past
// the radial fold.
template <typename T>
inline bool RadTanUndistort(const T& k1, const T& k2, const T& k3, const T& p1, const T& p2,
                            const T& xd, const T& yd, T* x, T* y, int max_iterations = 20) {
  T u = xd, v = yd;
  double residual = 0;
  for (int it = 0; it < max_iterations; ++it) {
    const T r2 = u * u + v * v;
    const T r4 = r2 * r2;
    const T radial = T(1) + k1 * r2 + k2 * r4 + k3 * r4 * r2;
    const T dradial = k1 + T(2) * k2 * r2 + T(3) * k3 * r4;  // d radial / d r2
    const T fx = u * radial + T(2) * p1 * u * v + p2 * (r2 + T(2) * u * u) - xd;
    const T fy = v * radial + p1 * (r2 + T(2) * v * v) + T(2) * p2 * u * v - yd;
    const T j00 = radial + T(2) * u * u * dradial + T(2) * p1 * v + T(6) * p2 * u;
    const T j01 = T(2) * u * v * dradial + T(2) * p1 * u + T(2) * p2 * v;
    const T j10 = T(2) * u * v * dradial + T(2) * p1 * u + T(2) * p2 * v;
    const T j11 = radial + T(2) * v * v * dradial + T(6) * p1 * v + T(2) * p2 * u;
    const T det = j00 * j11 - j01 * j10;
    if (!(det > T(0))) return false;
    const T du = (j11 * fx - j01 * fy) / det;
    const T dv = (j00 * fy - j10 * fx) / det;
    u = u - du;
    v = v - dv;
    residual = std::abs(ScalarPart(du)) + std::abs(ScalarPart(dv));
    if (residual <= 1e-15 * (1.0 + std::abs(ScalarPart(u)) + std::abs(ScalarPart(v)))) break;
  }
  if (!(residual <= 1e-12 * (1.0 + std::abs(ScalarPart(u)) + std::abs(ScalarPart(v))))) {
    return false;
  }
  // Points past the fold would not project back.
  if (!RadialMonotonic(ScalarPart(k1), ScalarPart(k2), ScalarPart(k3), ScalarPart(u * u + v * v))) {
    return false;
  }
  *x = u;
  *y = v;
  return true;
}

}  // namespace soi::camera
