// Non-telecentric paraboloidal catadioptric camera (model name "paraboloid_nontelecentric"),
// the calibration model after Aliaga (ICCV 2001) as docs/camera-models.md reads it: a
// perspective lens (pinhole on the mirror axis, distance d below the focus) looks up at the
// paraboloid; radial distortion, principal point, aspect, lens tilt and mirror offset.
// Non-central: each pixel's ray starts at its own mirror point.
//
// Mirror frame: the camera frame shifted by the offset (focus at `offset`), z up. With
// zm = -z (zm points at the scene the mirror sees) the mirror is zm(rho) = (h^2 - rho^2)/(2h)
// and the pinhole is at zm = d. For a scene point at (R, Z) in its meridian plane (R radial,
// Z = zm), the mirror point (rho, zm(rho)) is where the law of reflection sends the point's ray
// to the pinhole: g(rho) = 0 with
//   a = unit(C - Q), b = unit(P - Q), n ~ (rho, h), g = (a_rho + b_rho) h - (a_z + b_z) rho
// (a + b parallel to the normal). g(0) > 0 and g < 0 past the root; the solve brackets the root
// and runs Newton safeguarded by bisection. Ceres Jets get the implicit-function derivative
// d rho = -(dg / d params) / (dg / d rho) through one Newton step on Jets at the double root.
// Stateless; all functions are thread-safe.
#pragma once

#include <array>
#include <cmath>

#include "soi/common/camera/radtan.hpp"

namespace soi::camera {

struct ReflectionSolverOptions {
  double relative_tolerance = 1e-15;  // stop when a step is below this fraction of rho
  int max_iterations = 60;
};

struct ReflectionSolution {
  double rho = 0;      // mirror radius of the reflection point
  double dg_drho = 0;  // derivative of the residual at rho (for the implicit step)
  int iterations = 0;
  bool ok = false;  // false: no root inside the rim (out of field) or no convergence
};

struct ParaboloidNonTelecentricModel {
  static constexpr const char* kName = "paraboloid_nontelecentric";
  enum Index {
    kFocalRadius = 0,  // pixels: f h / d, the horizon's image radius in the telecentric limit
    kCx,
    kCy,
    kAspect,  // fy / fx
    kK1,      // radial distortion on the image radius normalised by focal_radius
    kK2,
    kMirrorH,          // metres: paraboloid parameter (rim radius at the focus plane)
    kPinholeDistance,  // metres: pinhole to focus along the axis (d)
    kTiltX,            // radians: lens rotation about its x axis relative to the mirror axis
    kTiltY,            // radians: then about y
    kOffsetX,          // metres: mirror focus in the camera frame
    kOffsetY,
    kOffsetZ,
    kMaxFieldAngleDeg,  // rim radius rho_rim = h tan(max / 2)
    kNumParams
  };
  static constexpr std::array<const char*, kNumParams> kParamNames = {
      "focal_radius", "cx",
      "cy",           "aspect",
      "k1",           "k2",
      "mirror_h",     "pinhole_distance",
      "tilt_x",       "tilt_y",
      "offset_x",     "offset_y",
      "offset_z",     "max_field_angle_deg"};
  static constexpr std::array<double, kNumParams> kDefaults = {NAN, NAN, NAN, 1.0, 0.0, 0.0, NAN,
                                                               NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 90.0};
  static constexpr double kRimSlack = 1e-12;
  // Below this R / |P| the point is on the axis to double precision; rho / R is its limit.
  static constexpr double kAxisRatio = 1e-12;

  template <typename S>
  static S ReflectionResidual(const S& rho, const S& R, const S& Z, const S& h, const S& d) {
    using std::sqrt;
    const S zq = (h * h - rho * rho) / (S(2) * h);
    const S a0 = -rho, a1 = d - zq;
    const S b0 = R - rho, b1 = Z - zq;
    const S na = sqrt(a0 * a0 + a1 * a1), nb = sqrt(b0 * b0 + b1 * b1);
    return (a0 / na + b0 / nb) * h - (a1 / na + b1 / nb) * rho;
  }

  // Root of g in [0, rho_max]; ok = false when the root lies beyond rho_max.
  static ReflectionSolution SolveReflection(double R, double Z, double h, double d, double rho_max,
                                            const ReflectionSolverOptions& opt) {
    using D = Dual<double, 1>;
    ReflectionSolution sol;
    auto eval = [&](double x, double* gp) {
      const D g = ReflectionResidual<D>(D::Variable(x, 0), D(R), D(Z), D(h), D(d));
      *gp = g.v[0];
      return g.a;
    };
    double gp = 0;
    // Start from the telecentric answer h tan(theta / 2).
    const double n = std::sqrt(R * R + Z * Z);
    const double guess = h * R / (n + Z);
    double lo = 0, hi = std::max(2.0 * guess, 1e-300);
    for (;;) {
      const double ghi = eval(hi, &gp);
      if (!(ghi > 0)) break;
      lo = hi;
      if (hi > 4.0 * rho_max) return sol;  // root beyond the rim
      hi *= 2.0;
    }
    double x = (guess > lo && guess < hi) ? guess : 0.5 * (lo + hi);
    for (int it = 0; it < opt.max_iterations; ++it) {
      sol.iterations = it + 1;
      const double g = eval(x, &gp);
      if (g == 0) break;
      if (g > 0) {
        lo = x;
      } else {
        hi = x;
      }
      const double step = g / gp;
      // Converged: test before the bracket, since the last step may land on a bracket end.
      if (std::abs(step) <= opt.relative_tolerance * x) {
        x -= step;
        break;
      }
      double xn = x - step;
      if (!(xn >= lo && xn <= hi)) xn = 0.5 * (lo + hi);  // Newton left the bracket: bisect
      x = xn;
      if (hi - lo <= opt.relative_tolerance * hi) break;
    }
    eval(x, &gp);
    sol.rho = x;
    sol.dg_drho = gp;
    sol.ok = x <= rho_max * (1.0 + kRimSlack) && gp != 0 && std::isfinite(x);
    return sol;
  }

  template <typename T>
  static bool Project(const T* k, const T* p, T* pixel,
                      const ReflectionSolverOptions& opt = ReflectionSolverOptions()) {
    using std::cos;
    using std::sin;
    using std::sqrt;
    using std::tan;
    const T& h = k[kMirrorH];
    const T& d = k[kPinholeDistance];
    const T qx = p[0] - k[kOffsetX], qy = p[1] - k[kOffsetY];
    const T Z = -(p[2] - k[kOffsetZ]);
    const T R2 = qx * qx + qy * qy;
    // The point must lie outside the mirror (on the side the mirror faces).
    if (!(Z > (h * h - R2) / (T(2) * h))) return false;
    const double Rd = std::sqrt(ScalarPart(R2)), Zd = ScalarPart(Z), hd = ScalarPart(h);
    const double dd = ScalarPart(d);
    const double rho_rim = hd * std::tan(ScalarPart(k[kMaxFieldAngleDeg]) * (M_PI / 360.0));
    T s;  // rho / R
    if (Rd <= kAxisRatio * std::sqrt(Rd * Rd + Zd * Zd)) {
      // Paraxial limit of rho / R, exact as R -> 0.
      const T hh = h * T(0.5);
      s = T(1) / ((Z - hh) * (T(2) / h + T(1) / (d - hh)) + T(1));
    } else {
      const ReflectionSolution sol = SolveReflection(Rd, Zd, hd, dd, rho_rim, opt);
      if (!sol.ok) return false;
      const T R = sqrt(R2);
      const T rho0(sol.rho);
      // One Newton step on T at the double root: the implicit-function derivative for Jets.
      const T rho = rho0 - ReflectionResidual<T>(rho0, R, Z, h, d) / T(sol.dg_drho);
      s = rho / R;
    }
    const T rho2 = s * s * R2;
    // Vector from the pinhole to the mirror point, camera-frame axes.
    const T vx = s * qx, vy = s * qy, vz = d - (h * h - rho2) / (T(2) * h);
    // Lens tilt: v' = Ry(tilt_y) Rx(tilt_x) v.
    const T cxa = cos(k[kTiltX]), sxa = sin(k[kTiltX]);
    const T cya = cos(k[kTiltY]), sya = sin(k[kTiltY]);
    const T y1 = cxa * vy - sxa * vz, z1 = sxa * vy + cxa * vz;
    const T x2 = cya * vx + sya * z1, z2 = -sya * vx + cya * z1;
    if (!(z2 > T(0))) return false;
    const T xn = d / h * x2 / z2, yn = d / h * y1 / z2;
    const T r2 = xn * xn + yn * yn;
    // Radial distortion must stay monotonic where it is used.
    if (!RadialMonotonic(ScalarPart(k[kK1]), ScalarPart(k[kK2]), 0.0, ScalarPart(r2))) return false;
    const T radial = T(1) + k[kK1] * r2 + k[kK2] * r2 * r2;
    pixel[0] = k[kCx] + k[kFocalRadius] * xn * radial;
    pixel[1] = k[kCy] + k[kAspect] * k[kFocalRadius] * yn * radial;
    return true;
  }

  // Ray through a pixel: origin at the mirror point, unit direction toward the scene.
  template <typename T>
  static bool Unproject(const T* k, const T* pixel, T* origin, T* dir) {
    using std::cos;
    using std::sin;
    using std::sqrt;
    using std::tan;
    const T& h = k[kMirrorH];
    const T& d = k[kPinholeDistance];
    const T xd = (pixel[0] - k[kCx]) / k[kFocalRadius];
    const T yd = (pixel[1] - k[kCy]) / (k[kAspect] * k[kFocalRadius]);
    const T rd = sqrt(xd * xd + yd * yd);
    // Invert r (1 + k1 r^2 + k2 r^4) = rd by Newton from r = rd (monotonic branch only).
    T rn = rd;
    for (int it = 0; it < 30 && ScalarPart(rd) > 0; ++it) {
      const T r2 = rn * rn;
      const T f = rn * (T(1) + k[kK1] * r2 + k[kK2] * r2 * r2) - rd;
      const T fp = T(1) + T(3) * k[kK1] * r2 + T(5) * k[kK2] * r2 * r2;
      if (!(fp > T(0))) return false;
      const T step = f / fp;
      rn = rn - step;
      if (std::abs(ScalarPart(step)) <= 1e-16 * ScalarPart(rn)) break;
    }
    const double rn_d = ScalarPart(rn);
    const double fit =
        rn_d * (1 + rn_d * rn_d * (ScalarPart(k[kK1]) + rn_d * rn_d * ScalarPart(k[kK2])));
    if (!(std::abs(fit - ScalarPart(rd)) <= 1e-12 * (1 + ScalarPart(rd))) ||
        !RadialMonotonic(ScalarPart(k[kK1]), ScalarPart(k[kK2]), 0.0, rn_d * rn_d)) {
      return false;
    }
    const T scale = ScalarPart(rd) > 0 ? rn / rd : T(1);
    const T a = h / d;
    // Direction of the lens ray in the tilted lens frame, rotated back to mirror axes:
    // v = Rx(tilt_x)^T Ry(tilt_y)^T v'.
    const T xp = xd * scale * a, yp = yd * scale * a, zp(1);
    const T cxa = cos(k[kTiltX]), sxa = sin(k[kTiltX]);
    const T cya = cos(k[kTiltY]), sya = sin(k[kTiltY]);
    const T x1 = cya * xp - sya * zp, z1 = sya * xp + cya * zp;
    const T vx = x1, vy = cxa * yp + sxa * z1, vz = -sxa * yp + cxa * z1;
    // Pinhole C = (0, 0, -d); C + t v on the mirror z = (rho^2 - h^2) / (2h):
    // w2 t^2 - 2 h vz t + (2 h d - h^2) = 0, nearest root in the stable form.
    const T w2 = vx * vx + vy * vy;
    const T c = T(2) * h * d - h * h;
    const T disc = h * h * vz * vz - w2 * c;
    if (!(disc >= T(0))) return false;
    const T den = h * vz + sqrt(disc);
    if (!(den > T(0))) return false;
    const T t = c / den;
    const T qx = t * vx, qy = t * vy;
    const T rho2 = qx * qx + qy * qy;
    const T tmax = tan(k[kMaxFieldAngleDeg] * T(M_PI / 360.0));
    if (!(rho2 <= h * h * tmax * tmax * T(1.0 + kRimSlack))) return false;
    const T qz = (rho2 - h * h) / (T(2) * h);  // on the mirror, no cancellation for large d
    // Reflect the unit lens ray about the unit normal ~ (-x / h, -y / h, 1).
    const T nv = sqrt(w2 + vz * vz);
    const T ix = vx / nv, iy = vy / nv, iz = vz / nv;
    const T mx = -qx / h, my = -qy / h;
    const T nn = sqrt(mx * mx + my * my + T(1));
    const T nx = mx / nn, ny = my / nn, nz = T(1) / nn;
    const T dot = ix * nx + iy * ny + iz * nz;
    T ox = ix - T(2) * dot * nx, oy = iy - T(2) * dot * ny, oz = iz - T(2) * dot * nz;
    const T no = sqrt(ox * ox + oy * oy + oz * oz);
    dir[0] = ox / no;
    dir[1] = oy / no;
    dir[2] = oz / no;
    origin[0] = qx + k[kOffsetX];
    origin[1] = qy + k[kOffsetY];
    origin[2] = qz + k[kOffsetZ];
    return true;
  }
};

}  // namespace soi::camera
