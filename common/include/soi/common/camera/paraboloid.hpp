// Ideal paraboloidal catadioptric camera (model name "paraboloid"): an orthographic
// (telecentric) lens looking at a paraboloidal mirror, one centre of projection at the focus.
//
// Frames and signs (docs/camera-models.md has the derivation):
//  - camera frame: origin at the mirror focus, z along the mirror axis pointing up; the mirror
//    hangs above the lens and sees the lower hemisphere, so scene rays have z <= 0 and the
//    horizon (z = 0) images at the mirror rim;
//  - theta is the angle of a ray from the -z axis (the direction the mirror sees);
//    tan(theta / 2) = sqrt(x^2 + y^2) / (|p| - z);
//  - image: u = cx + F tan(theta/2) cos(phi), v = cy + F tan(theta/2) sin(phi) with
//    phi = atan2(y, x); F (focal_radius) is the image radius of the horizon in pixels;
//  - pixel centres are at integer coordinates (OpenCV convention).
// Stateless; all functions are thread-safe.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

#include "soi/common/camera/scalar.hpp"

namespace soi::camera {

struct ParaboloidModel {
  static constexpr const char* kName = "paraboloid";
  enum Index { kFocalRadius = 0, kCx, kCy, kMaxFieldAngleDeg, kNumParams };
  static constexpr std::array<const char*, kNumParams> kParamNames = {"focal_radius", "cx", "cy",
                                                                      "max_field_angle_deg"};
  // NaN marks a parameter without a default (it must be given).
  static constexpr std::array<double, kNumParams> kDefaults = {NAN, NAN, NAN, 90.0};
  // Relative slack on the field-angle test, so rays exactly at the rim stay valid.
  static constexpr double kRimSlack = 1e-12;

  // p_cam: a point or ray direction in the camera frame. False (pixel untouched) for the zero
  // vector, the +z axis and rays beyond max_field_angle_deg.
  template <typename T>
  static bool Project(const T* k, const T* p, T* pixel) {
    using std::sqrt;
    using std::tan;
    const T r2 = p[0] * p[0] + p[1] * p[1];
    const T n = sqrt(r2 + p[2] * p[2]);
    if (!(n > T(0))) return false;
    // |p| - z: a sum of two non-negative terms for the lower hemisphere, no cancellation.
    const T denom = n - p[2];
    if (!(denom > T(0))) return false;
    const T tmax = tan(k[kMaxFieldAngleDeg] * T(M_PI / 360.0));
    if (r2 > tmax * tmax * denom * denom * T(1.0 + kRimSlack)) return false;
    const T s = k[kFocalRadius] / denom;
    pixel[0] = k[kCx] + s * p[0];
    pixel[1] = k[kCy] + s * p[1];
    return true;
  }

  // Ray through a pixel: origin (always the focus) and unit direction. False outside the field.
  template <typename T>
  static bool Unproject(const T* k, const T* pixel, T* origin, T* dir) {
    using std::tan;
    const T mx = (pixel[0] - k[kCx]) / k[kFocalRadius];
    const T my = (pixel[1] - k[kCy]) / k[kFocalRadius];
    const T t2 = mx * mx + my * my;  // tan^2(theta / 2)
    const T tmax = tan(k[kMaxFieldAngleDeg] * T(M_PI / 360.0));
    if (!(t2 <= tmax * tmax * T(1.0 + kRimSlack))) return false;
    const T s = T(1) / (T(1) + t2);
    dir[0] = T(2) * mx * s;
    dir[1] = T(2) * my * s;
    dir[2] = -(T(1) - t2) * s;
    origin[0] = origin[1] = origin[2] = T(0);
    return true;
  }

  // Analytic Jacobians at a point Project accepts. j_point: 2x3 row-major; j_intr: 2 x
  // kNumParams row-major (either may be null).
  static void Jacobian(const double* k, const double* p, double* j_point, double* j_intr) {
    const double n = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    const double denom = n - p[2];
    const double f = k[kFocalRadius];
    // d denom / d p = p / n - e_z.
    const double dd[3] = {p[0] / n, p[1] / n, p[2] / n - 1.0};
    if (j_point != nullptr) {
      for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 3; ++c) {
          j_point[r * 3 + c] = f * ((r == c ? 1.0 : 0.0) / denom - p[r] * dd[c] / (denom * denom));
        }
      }
    }
    if (j_intr != nullptr) {
      for (int r = 0; r < 2; ++r) {
        double* row = j_intr + std::ptrdiff_t{r} * kNumParams;
        row[kFocalRadius] = p[r] / denom;
        row[kCx] = r == 0 ? 1.0 : 0.0;
        row[kCy] = r == 1 ? 1.0 : 0.0;
        row[kMaxFieldAngleDeg] = 0.0;
      }
    }
  }
};

}  // namespace soi::camera
