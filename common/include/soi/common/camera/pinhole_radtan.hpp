// Pinhole camera with radial-tangential distortion (model name "pinhole_radtan"), for the
// object and spacetime cameras. OpenCV convention: the camera looks along +z, x right, y down;
// x' = x / z, distortion (k1, k2, p1, p2, k3 as OpenCV orders them), u = fx x'' + cx,
// v = fy y'' + cy. Valid: z > 0 and the radial distortion monotonic at the point; the
// CameraModel wrapper also bounds the radius to the monotonic range from the centre.
// Stateless; thread-safe.
#pragma once

#include <array>
#include <cmath>

#include "soi/common/camera/radtan.hpp"

namespace soi::camera {

struct PinholeRadTanModel {
  static constexpr const char* kName = "pinhole_radtan";
  enum Index { kFx = 0, kFy, kCx, kCy, kK1, kK2, kP1, kP2, kK3, kNumParams };
  static constexpr std::array<const char*, kNumParams> kParamNames = {"fx", "fy", "cx", "cy", "k1",
                                                                      "k2", "p1", "p2", "k3"};
  static constexpr std::array<double, kNumParams> kDefaults = {NAN, NAN, NAN, NAN, 0.0,
                                                               0.0, 0.0, 0.0, 0.0};

  template <typename T>
  static bool Project(const T* k, const T* p, T* pixel) {
    if (!(p[2] > T(0))) return false;
    const T x = p[0] / p[2], y = p[1] / p[2];
    T xd, yd;
    if (!RadTanDistort(k[kK1], k[kK2], k[kK3], k[kP1], k[kP2], x, y, &xd, &yd)) return false;
    pixel[0] = k[kFx] * xd + k[kCx];
    pixel[1] = k[kFy] * yd + k[kCy];
    return true;
  }

  template <typename T>
  static bool Unproject(const T* k, const T* pixel, T* origin, T* dir) {
    using std::sqrt;
    const T xd = (pixel[0] - k[kCx]) / k[kFx];
    const T yd = (pixel[1] - k[kCy]) / k[kFy];
    T x, y;
    if (!RadTanUndistort(k[kK1], k[kK2], k[kK3], k[kP1], k[kP2], xd, yd, &x, &y)) return false;
    const T n = sqrt(x * x + y * y + T(1));
    dir[0] = x / n;
    dir[1] = y / n;
    dir[2] = T(1) / n;
    origin[0] = origin[1] = origin[2] = T(0);
    return true;
  }

  // Analytic Jacobians (2x3 and 2 x kNumParams, row-major; either may be null).
  static void Jacobian(const double* k, const double* p, double* j_point, double* j_intr) {
    const double x = p[0] / p[2], y = p[1] / p[2];
    const double k1 = k[kK1], k2 = k[kK2], k3 = k[kK3], p1 = k[kP1], p2 = k[kP2];
    const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const double radial = 1 + k1 * r2 + k2 * r4 + k3 * r6;
    const double dradial = k1 + 2 * k2 * r2 + 3 * k3 * r4;
    const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
    const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
    if (j_point != nullptr) {
      // d(xd, yd)/d(x, y), then d(x, y)/dp.
      const double a00 = radial + 2 * x * x * dradial + 2 * p1 * y + 6 * p2 * x;
      const double a01 = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y;
      const double a11 = radial + 2 * y * y * dradial + 6 * p1 * y + 2 * p2 * x;
      const double iz = 1.0 / p[2];
      const double b[2][3] = {{iz, 0, -x * iz}, {0, iz, -y * iz}};
      for (int c = 0; c < 3; ++c) {
        j_point[c] = k[kFx] * (a00 * b[0][c] + a01 * b[1][c]);
        j_point[3 + c] = k[kFy] * (a01 * b[0][c] + a11 * b[1][c]);
      }
    }
    if (j_intr != nullptr) {
      double* r0 = j_intr;
      double* r1 = j_intr + kNumParams;
      for (int i = 0; i < kNumParams; ++i) r0[i] = r1[i] = 0;
      r0[kFx] = xd;
      r1[kFy] = yd;
      r0[kCx] = 1;
      r1[kCy] = 1;
      r0[kK1] = k[kFx] * x * r2;
      r1[kK1] = k[kFy] * y * r2;
      r0[kK2] = k[kFx] * x * r4;
      r1[kK2] = k[kFy] * y * r4;
      r0[kK3] = k[kFx] * x * r6;
      r1[kK3] = k[kFy] * y * r6;
      r0[kP1] = k[kFx] * 2 * x * y;
      r1[kP1] = k[kFy] * (r2 + 2 * y * y);
      r0[kP2] = k[kFx] * (r2 + 2 * x * x);
      r1[kP2] = k[kFy] * 2 * x * y;
    }
  }
};

}  // namespace soi::camera
