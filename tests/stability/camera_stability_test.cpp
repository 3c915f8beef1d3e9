// Numerical stability of the camera models: dense round trips over the whole field of view,
// the mirror rim and the axis, far points, extreme parameters, and the telecentric limit.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "camera_test_cameras.hpp"
#include "soi/common/camera/camera_model.hpp"
#include "soi/common/camera/paraboloid_nontelecentric.hpp"

namespace soi::camera {
namespace {

using testing::AngleBetween;
using testing::Make;

struct RoundTripStats {
  int valid = 0;
  double max_pixel_error = 0;
  double max_ray_error = 0;
};

// pixel -> ray -> pixel over a grid (the point 1 m and 10 km along the ray).
RoundTripStats PixelRoundTrip(const CameraModel& cam, double step) {
  RoundTripStats s;
  for (double v = 0; v < cam.height(); v += step) {
    for (double u = 0; u < cam.width(); u += step) {
      const Eigen::Vector2d px(u, v);
      Ray ray;
      if (!cam.Unproject(px, &ray)) continue;
      EXPECT_NEAR(ray.direction.norm(), 1.0, 1e-14);
      for (double t : {1.0, 1e4}) {
        Eigen::Vector2d back;
        const bool ok = cam.Project(ray.origin + t * ray.direction, &back);
        EXPECT_TRUE(ok) << cam.ModelName() << " pixel " << px.transpose() << " t " << t;
        if (ok) s.max_pixel_error = std::max(s.max_pixel_error, (back - px).norm());
      }
      ++s.valid;
    }
  }
  return s;
}

// ray -> pixel -> ray for a point at `dist` along `dir` (seen from the focus).
double RayRoundTrip(const CameraModel& cam, const Eigen::Vector3d& dir, double dist,
                    bool* projected) {
  const Eigen::Vector3d p = dir.normalized() * dist;
  Eigen::Vector2d px;
  *projected = cam.Project(p, &px);
  if (!*projected) return 0;
  Ray ray;
  if (!cam.Unproject(px, &ray)) {
    ADD_FAILURE() << cam.ModelName() << " projects " << p.transpose() << " to " << px.transpose()
                  << " but cannot unproject it";
    return M_PI;
  }
  return AngleBetween(ray.direction, p - ray.origin);
}

// Directions at polar angle theta from -z (the mirror's axis direction), azimuth phi.
Eigen::Vector3d Polar(double theta, double phi) {
  return Eigen::Vector3d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                         -std::cos(theta));
}

TEST(CameraStability, DensePixelRoundTripEveryModel) {
  for (const CameraSpec& spec : testing::AllSpecs()) {
    auto cam = Make(spec);
    const RoundTripStats s = PixelRoundTrip(*cam, 4.0);
    // The mirror circle covers pi/4 of a square image; the pinhole fixture all of it.
    EXPECT_GT(s.valid, 0.6 * spec.width * spec.height / 16) << spec.model;
    EXPECT_LT(s.max_pixel_error, 1e-6) << spec.model;
    RecordProperty(spec.model + "_max_pixel_error", std::to_string(s.max_pixel_error));
  }
}

TEST(CameraStability, DenseRayRoundTripWholeFieldRimAndAxis) {
  for (const CameraSpec& spec : testing::AllSpecs()) {
    auto cam = Make(spec);
    const bool pinhole = spec.model == "pinhole_radtan";
    const bool central = cam->IsCentral();
    std::vector<double> thetas;
    const double deg = M_PI / 180;
    if (pinhole) {
      for (double t = 0; t <= 35 * deg; t += 0.25 * deg) thetas.push_back(M_PI - t);
    } else {
      for (double t = 0; t < 89.5 * deg; t += 0.25 * deg) thetas.push_back(t);
      // Within 0.01 degrees of the rim and at the horizon itself.
      for (double e : {1e-2, 1e-3, 1e-5, 1e-8, 0.0}) thetas.push_back((90 - e) * deg);
    }
    int projected_count = 0;
    double worst = 0;
    for (double theta : thetas) {
      for (int k = 0; k < 72; ++k) {
        const double phi = k * 5 * deg + 0.01;
        for (double dist : {2.0, 1e4}) {
          bool projected = false;
          const double err = RayRoundTrip(*cam, Polar(theta, phi), dist, &projected);
          projected_count += projected;
          worst = std::max(worst, err);
        }
      }
    }
    EXPECT_LT(worst, 1e-9) << spec.model;
    EXPECT_GT(projected_count, 0.9 * thetas.size() * 72 * 2 * (central ? 1.0 : 0.9)) << spec.model;
    // Exactly on the axis.
    bool projected = false;
    EXPECT_LT(RayRoundTrip(*cam, Polar(pinhole ? M_PI : 0.0, 0), 5.0, &projected), 1e-12);
    EXPECT_TRUE(projected) << spec.model;
  }
}

TEST(CameraStability, IdealAndMeiHorizonIsInsideAndBeyondIsOutside) {
  for (const CameraSpec& spec : {testing::ParaboloidSpec(), testing::MeiSpec()}) {
    auto cam = Make(spec);
    for (int k = 0; k < 360; ++k) {
      const double phi = k * M_PI / 180;
      Eigen::Vector2d px;
      EXPECT_TRUE(cam->Project(Eigen::Vector3d(std::cos(phi), std::sin(phi), 0), &px));
      EXPECT_FALSE(cam->Project(Eigen::Vector3d(std::cos(phi), std::sin(phi), 1e-6), &px));
    }
  }
  // The ideal horizon lies on the circle of radius focal_radius.
  auto para = Make(testing::ParaboloidSpec());
  Eigen::Vector2d px;
  ASSERT_TRUE(para->Project(Eigen::Vector3d(0.6, 0.8, 0), &px));
  EXPECT_NEAR((px - Eigen::Vector2d(511.5, 511.5)).norm(), 512, 1e-10);
}

// Pixels just inside the non-central model's rim (found by bisection along each azimuth).
TEST(CameraStability, NonCentralRimPixelsRoundTrip) {
  auto cam = Make(testing::NonTelecentricSpec());
  const Eigen::Vector2d c(510.25, 514.5);
  double worst = 0;
  for (int k = 0; k < 90; ++k) {
    const Eigen::Vector2d dir(std::cos(k * 4 * M_PI / 180), std::sin(k * 4 * M_PI / 180));
    double lo = 0, hi = 800;
    Ray ray;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (cam->Unproject(c + mid * dir, &ray) ? lo : hi) = mid;
    }
    for (double back_off : {1e-2, 1e-4, 1e-6, 0.0}) {
      const Eigen::Vector2d px = c + (lo - back_off) * dir;
      ASSERT_TRUE(cam->Unproject(px, &ray)) << px.transpose();
      // The ray leaves the mirror at its rim (rho = h around the offset focus).
      const Eigen::Vector2d rim = ray.origin.head<2>() - Eigen::Vector2d(0.001, -0.0005);
      EXPECT_NEAR(rim.norm(), 0.0167, back_off == 0 ? 1e-12 : 1e-4) << px.transpose();
      Eigen::Vector2d back;
      ASSERT_TRUE(cam->Project(ray.origin + 3.0 * ray.direction, &back)) << px.transpose();
      worst = std::max(worst, (back - px).norm());
    }
  }
  EXPECT_LT(worst, 1e-6);
}

TEST(CameraStability, NonTelecentricConvergesToIdealAsDistanceGrows) {
  auto ideal = Make(testing::ParaboloidSpec());
  double previous = 1e9;
  for (double ratio : {1e1, 1e3, 1e5, 1e7, 1e9}) {
    CameraSpec spec{"paraboloid_nontelecentric",
                    1,
                    1024,
                    1024,
                    {{"focal_radius", 512},
                     {"cx", 511.5},
                     {"cy", 511.5},
                     {"mirror_h", 0.0167},
                     {"pinhole_distance", 0.0167 * ratio}}};
    auto cam = Make(spec);
    double worst = 0;
    for (double theta = 0; theta <= M_PI / 2 * 0.9999; theta += 0.01) {
      const Eigen::Vector3d p = Polar(theta, 0.3 + theta) * 5.0;
      Eigen::Vector2d a, b;
      ASSERT_TRUE(ideal->Project(p, &a));
      ASSERT_TRUE(cam->Project(p, &b)) << ratio << " " << theta;
      worst = std::max(worst, (a - b).norm());
      // Rays converge too.
      Ray ra, rb;
      ASSERT_TRUE(ideal->Unproject(a, &ra) && cam->Unproject(a, &rb));
      if (ratio >= 1e7) {
        EXPECT_LT(AngleBetween(ra.direction, rb.direction), 1e-5);
      }
    }
    EXPECT_LT(worst, previous) << ratio;
    previous = worst;
  }
  EXPECT_LT(previous, 1e-5);  // d = 1e9 h: below 1e-5 pixel
}

TEST(CameraStability, ExtremeParametersStayFiniteOrAreRejected) {
  // Tiny d: the pinhole just outside the vertex.
  for (double ratio : {0.5000001, 0.51, 0.6, 1.0, 1e12}) {
    CameraSpec spec = testing::NonTelecentricSpec();
    spec.parameters["pinhole_distance"] = 0.0167 * ratio;
    spec.parameters["tilt_x"] = spec.parameters["tilt_y"] = 0;
    spec.parameters["k1"] = spec.parameters["k2"] = 0;
    auto cam = Make(spec);
    ASSERT_NE(cam, nullptr);
    // Whatever the image scale, ray round trips must hold where the model accepts a point.
    int ok = 0;
    for (double theta = 0; theta < M_PI / 2; theta += 0.02) {
      bool projected = false;
      EXPECT_LT(RayRoundTrip(*cam, Polar(theta, 1.0), 3.0, &projected), 1e-9) << ratio;
      ok += projected;
    }
    EXPECT_GT(ok, 50) << ratio;
  }
  CameraSpec spec = testing::NonTelecentricSpec();
  spec.parameters["pinhole_distance"] = 0.0167 * 0.5;
  EXPECT_FALSE(CreateCameraModel(spec).ok());

  // Large distortion: the fold of the radial polynomial bounds the field; inside it round
  // trips hold, beyond it projection says no.
  CameraSpec pin = testing::PinholeSpec();
  pin.parameters["k1"] = -0.5;
  pin.parameters["k2"] = 0.1;
  pin.parameters["k3"] = 0;
  auto cam = Make(pin);
  const RoundTripStats s = PixelRoundTrip(*cam, 8.0);
  EXPECT_GT(s.valid, 1000);
  EXPECT_LT(s.max_pixel_error, 1e-6);
  Eigen::Vector2d px;
  // q(s) = 1 - 1.5 s + 0.5 s^2 has its first root at s = r^2 = 1.
  EXPECT_TRUE(cam->Project(Eigen::Vector3d(0.99, 0, 1), &px));
  EXPECT_FALSE(cam->Project(Eigen::Vector3d(1.01, 0, 1), &px));
  EXPECT_FALSE(cam->Project(Eigen::Vector3d(3.0, 0, 1), &px));  // q > 0 again, but folded

  CameraSpec mei = testing::MeiSpec();
  mei.parameters["k1"] = -0.4;
  mei.parameters["k2"] = 0.2;
  auto m = Make(mei);
  const RoundTripStats sm = PixelRoundTrip(*m, 8.0);
  EXPECT_GT(sm.valid, 1000);
  EXPECT_LT(sm.max_pixel_error, 1e-6);
  // xi > 1: the field stops where the projection folds.
  mei = testing::MeiSpec();
  mei.parameters["xi"] = 2.5;
  mei.parameters["max_field_angle_deg"] = 179;
  auto m2 = Make(mei);
  double worst = 0;
  for (double theta = 0; theta < M_PI; theta += 0.01) {
    bool projected = false;
    worst = std::max(worst, RayRoundTrip(*m2, Polar(theta, 0.4), 2.0, &projected));
    if (std::cos(theta) < -1 / 2.5 - 1e-3) {
      EXPECT_FALSE(projected) << theta;
    }
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(CameraStability, ReflectionSolverReportsIterationsAndFailure) {
  using M = ParaboloidNonTelecentricModel;
  const double h = 0.0167, d = 0.25;
  // A far point at 60 degrees from the axis.
  const double R = 1e4 * std::sin(M_PI / 3), Z = 1e4 * std::cos(M_PI / 3);
  const ReflectionSolution sol = M::SolveReflection(R, Z, h, d, h, ReflectionSolverOptions());
  ASSERT_TRUE(sol.ok);
  EXPECT_LE(sol.iterations, 10);
  EXPECT_NEAR(M::ReflectionResidual(sol.rho, R, Z, h, d), 0.0, 1e-17);
  // Newton converges quadratically over the whole field, including above the focus plane
  // (the non-central rim ray rises a few degrees): a handful of iterations, never bisection.
  int worst_iterations = 0;
  for (double elev = -89.9; elev < 3.5; elev += 0.05) {
    const double e = elev * M_PI / 180;
    const ReflectionSolution s =
        M::SolveReflection(5 * std::cos(e), -5 * std::sin(e), h, d, h, ReflectionSolverOptions());
    ASSERT_TRUE(s.ok) << elev;
    worst_iterations = std::max(worst_iterations, s.iterations);
  }
  EXPECT_LE(worst_iterations, 6);
  // 11 degrees above the horizon: the root lies beyond the rim (the rim ray rises ~4 degrees).
  EXPECT_FALSE(M::SolveReflection(1e4, -2000, h, d, h, ReflectionSolverOptions()).ok);
}

}  // namespace
}  // namespace soi::camera
