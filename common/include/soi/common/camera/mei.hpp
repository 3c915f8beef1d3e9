// Mei's unified omnidirectional model (model name "mei") in OpenCV omnidir's parameterisation:
// point -> unit sphere -> shifted by xi along the sphere's z -> pinhole with radial-tangential
// distortion (k1, k2, p1, p2) -> K = [fx s cx; 0 fy cy].
//
// Axis mapping: omnidir's sphere frame looks along +z; this project's camera frame sees the
// lower hemisphere (z <= 0). The sphere frame is (x, y, -z) of the camera frame, chosen so that
// mei with xi = 1, fx = fy = F, s = 0 and no distortion equals "paraboloid" with focal radius F
// (both images keep the mirror image's handedness). A calibration made with OpenCV's omnidir
// uses a proper rotation instead; compose its extrinsics with diag(1, 1, -1) when importing.
// The field is limited to angles <= max_field_angle_deg from -z (the horizon by default) and,
// for xi > 1, to where the projection is one-to-one (sphere z > -1/xi).
// Stateless; thread-safe.
#pragma once

#include <array>
#include <cmath>

#include "soi/common/camera/radtan.hpp"

namespace soi::camera {

struct MeiModel {
  static constexpr const char* kName = "mei";
  enum Index {
    kFx = 0,
    kFy,
    kSkew,
    kCx,
    kCy,
    kXi,
    kK1,
    kK2,
    kP1,
    kP2,
    kMaxFieldAngleDeg,
    kNumParams
  };
  static constexpr std::array<const char*, kNumParams> kParamNames = {
      "fx", "fy", "s", "cx", "cy", "xi", "k1", "k2", "p1", "p2", "max_field_angle_deg"};
  static constexpr std::array<double, kNumParams> kDefaults = {NAN, NAN, 0.0, NAN, NAN, NAN,
                                                               0.0, 0.0, 0.0, 0.0, 90.0};
  static constexpr double kRimSlack = 1e-12;

  template <typename T>
  static bool Project(const T* k, const T* p, T* pixel) {
    using std::cos;
    using std::sqrt;
    const T n = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    if (!(n > T(0))) return false;
    const T xs = p[0] / n, ys = p[1] / n, zs = -p[2] / n;
    if (!(zs >= cos(k[kMaxFieldAngleDeg] * T(M_PI / 180.0)) - T(kRimSlack))) return false;
    const T& xi = k[kXi];
    if (xi > T(1) && !(zs * xi > T(-1))) return false;
    const T den = zs + xi;
    if (!(den > T(0))) return false;
    const T mx = xs / den, my = ys / den;
    T xd, yd;
    if (!RadTanDistort(k[kK1], k[kK2], T(0), k[kP1], k[kP2], mx, my, &xd, &yd)) return false;
    pixel[0] = k[kFx] * xd + k[kSkew] * yd + k[kCx];
    pixel[1] = k[kFy] * yd + k[kCy];
    return true;
  }

  // Undistorts by RadTanUndistort (Newton, <= 20 iterations), then lifts to the sphere:
  // Xs = lambda (x, y, 1) - (0, 0, xi), lambda = (xi + sqrt(1 + (1 - xi^2) r^2)) / (1 + r^2).
  template <typename T>
  static bool Unproject(const T* k, const T* pixel, T* origin, T* dir) {
    using std::cos;
    using std::sqrt;
    const T yd = (pixel[1] - k[kCy]) / k[kFy];
    const T xd = (pixel[0] - k[kCx] - k[kSkew] * yd) / k[kFx];
    T x, y;
    if (!RadTanUndistort(k[kK1], k[kK2], T(0), k[kP1], k[kP2], xd, yd, &x, &y)) return false;
    const T& xi = k[kXi];
    const T r2 = x * x + y * y;
    const T disc = T(1) + (T(1) - xi * xi) * r2;
    if (!(disc >= T(0))) return false;
    const T lambda = (xi + sqrt(disc)) / (T(1) + r2);
    const T zs = lambda - xi;
    if (!(zs >= cos(k[kMaxFieldAngleDeg] * T(M_PI / 180.0)) - T(kRimSlack))) return false;
    if (xi > T(1) && !(zs * xi > T(-1))) return false;
    // Sphere frame (x, y, z) -> camera frame (x, y, -z); lambda (x, y) and zs are on the sphere.
    dir[0] = lambda * x;
    dir[1] = lambda * y;
    dir[2] = -zs;
    origin[0] = origin[1] = origin[2] = T(0);
    return true;
  }
};

}  // namespace soi::camera
