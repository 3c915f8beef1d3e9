#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "camera_test_cameras.hpp"
#include "soi/common/camera/camera_model.hpp"
#include "soi/common/camera/mei.hpp"
#include "soi/common/camera/paraboloid.hpp"
#include "soi/common/camera/paraboloid_nontelecentric.hpp"
#include "soi/common/camera/pinhole_radtan.hpp"

namespace soi::camera {
namespace {

using testing::AllSpecs;
using testing::Make;

// A direction inside every fixture's field of view, in the model's own looking direction.
Eigen::Vector3d InsideDirection(const CameraModel& cam, double a, double b) {
  if (std::string(cam.ModelName()) == "pinhole_radtan") {
    return Eigen::Vector3d(0.3 * a, 0.25 * b, 1.0).normalized();
  }
  return Eigen::Vector3d(0.8 * a, 0.8 * b, -0.6).normalized();
}

TEST(CameraSpecTest, RoundTripsThroughTheFactory) {
  for (const CameraSpec& spec : AllSpecs()) {
    auto cam = Make(spec);
    ASSERT_NE(cam, nullptr);
    const CameraSpec back = cam->Spec();
    EXPECT_EQ(back.model, spec.model);
    EXPECT_EQ(back.width, spec.width);
    EXPECT_EQ(back.height, spec.height);
    EXPECT_EQ(back.format_version, CameraSpec::kFormatVersion);
    // Every given value comes back, and the defaults are spelled out.
    for (const auto& [name, value] : spec.parameters) EXPECT_EQ(back.parameters.at(name), value);
    EXPECT_EQ(back.parameters.size(), cam->ParameterNames().size());
    auto again = Make(back);
    ASSERT_NE(again, nullptr);
    EXPECT_TRUE(std::equal(cam->Parameters().begin(), cam->Parameters().end(),
                           again->Parameters().begin()));
  }
}

TEST(CameraSpecTest, ErrorsNameWhatIsWrong) {
  CameraSpec spec = testing::MeiSpec();
  spec.model = "fisheye42";
  auto r = CreateCameraModel(spec);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("unknown camera model 'fisheye42'"), std::string::npos);
  EXPECT_NE(r.status().message().find("pinhole_radtan"), std::string::npos);

  spec = testing::MeiSpec();
  spec.parameters["k3"] = 0.1;
  r = CreateCameraModel(spec);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("unknown parameter 'k3'"), std::string::npos)
      << r.status().message();

  spec = testing::MeiSpec();
  spec.parameters.erase("xi");
  r = CreateCameraModel(spec);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("missing parameter 'xi'"), std::string::npos);

  spec = testing::ParaboloidSpec();
  spec.parameters["focal_radius"] = -3;
  r = CreateCameraModel(spec);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("'focal_radius' must be > 0, got -3"), std::string::npos)
      << r.status().message();

  spec = testing::ParaboloidSpec();
  spec.parameters["cx"] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(CreateCameraModel(spec).ok());

  spec = testing::NonTelecentricSpec();
  spec.parameters["pinhole_distance"] = 0.008;  // inside the vertex (h / 2 = 0.00835)
  r = CreateCameraModel(spec);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("'pinhole_distance' must exceed mirror_h / 2"),
            std::string::npos);

  spec = testing::ParaboloidSpec();
  spec.format_version = 2;
  r = CreateCameraModel(spec);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kUnsupported);

  spec = testing::ParaboloidSpec();
  spec.width = 0;
  EXPECT_FALSE(CreateCameraModel(spec).ok());
}

TEST(CameraModelTest, OutsideTheFieldIsAClearFalseNeverNaN) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const CameraSpec& spec : AllSpecs()) {
    auto cam = Make(spec);
    const bool pinhole = spec.model == "pinhole_radtan";
    const Eigen::Vector2d sentinel(-7, -7);
    const Eigen::Vector3d outside[] = {
        pinhole ? Eigen::Vector3d(0.1, 0.2, -1.0) : Eigen::Vector3d(0.1, 0.2, 1.0),
        // Just above the horizon (the non-central rim ray rises a few degrees).
        pinhole ? Eigen::Vector3d(1.0, 0.0, 0.0) : Eigen::Vector3d(1.0, 0.0, 0.15),
        Eigen::Vector3d::Zero(), Eigen::Vector3d(nan, 0, -1), Eigen::Vector3d(0, 0, nan)};
    for (const Eigen::Vector3d& p : outside) {
      Eigen::Vector2d px = sentinel;
      EXPECT_FALSE(cam->Project(p, &px)) << spec.model << " " << p.transpose();
      EXPECT_EQ(px, sentinel);
    }
    Ray ray;
    EXPECT_FALSE(cam->Unproject(Eigen::Vector2d(nan, 3), &ray)) << spec.model;
    if (!pinhole) {
      // A pixel far outside the mirror's circle.
      EXPECT_FALSE(cam->Unproject(Eigen::Vector2d(-900, -900), &ray)) << spec.model;
      EXPECT_FALSE(cam->IsValid(Eigen::Vector2d(2, 2))) << spec.model;  // image corner
    }
    EXPECT_FALSE(cam->IsValid(Eigen::Vector2d(-1, 10)));
    EXPECT_TRUE(cam->IsValid(Eigen::Vector2d(spec.width / 2.0, spec.height / 2.0)));
  }
}

TEST(CameraModelTest, AxisMapsToThePrincipalPoint) {
  auto para = Make(testing::ParaboloidSpec());
  Eigen::Vector2d px;
  ASSERT_TRUE(para->Project(Eigen::Vector3d(0, 0, -1), &px));
  EXPECT_EQ(px, Eigen::Vector2d(511.5, 511.5));
  Ray ray;
  ASSERT_TRUE(para->Unproject(Eigen::Vector2d(511.5, 511.5), &ray));
  EXPECT_EQ(ray.direction, Eigen::Vector3d(0, 0, -1));

  auto mei = Make(testing::MeiSpec());
  ASSERT_TRUE(mei->Project(Eigen::Vector3d(0, 0, -2), &px));
  EXPECT_NEAR((px - Eigen::Vector2d(512, 510)).norm(), 0, 1e-12);

  // Non-central: on the mirror axis the image is the principal point when nothing is tilted.
  CameraSpec spec = testing::NonTelecentricSpec();
  spec.parameters["tilt_x"] = spec.parameters["tilt_y"] = 0;
  auto nt = Make(spec);
  const Eigen::Vector3d focus(0.001, -0.0005, 0.002);
  ASSERT_TRUE(nt->Project(focus + Eigen::Vector3d(0, 0, -3), &px));
  EXPECT_NEAR((px - Eigen::Vector2d(510.25, 514.5)).norm(), 0, 1e-12);
  ASSERT_TRUE(nt->Unproject(Eigen::Vector2d(510.25, 514.5), &ray));
  EXPECT_NEAR((ray.direction - Eigen::Vector3d(0, 0, -1)).norm(), 0, 1e-15);
  EXPECT_NEAR((ray.origin - (focus + Eigen::Vector3d(0, 0, -0.0167 / 2))).norm(), 0, 1e-15);
}

TEST(CameraModelTest, MeiWithXiOneIsTheIdealParaboloid) {
  auto para = Make(testing::ParaboloidSpec());
  auto mei = Make({"mei",
                   1,
                   1024,
                   1024,
                   {{"fx", 512}, {"fy", 512}, {"cx", 511.5}, {"cy", 511.5}, {"xi", 1.0}}});
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), -std::abs(u(rng)));
    Eigen::Vector2d a, b;
    ASSERT_TRUE(para->Project(p, &a));
    ASSERT_TRUE(mei->Project(p, &b));
    EXPECT_NEAR((a - b).norm(), 0, 1e-9);
  }
}

TEST(CameraModelTest, FarPointsProjectWhereTheirRayDoes) {
  for (const CameraSpec& spec : AllSpecs()) {
    auto cam = Make(spec);
    for (int i = 0; i < 50; ++i) {
      const Eigen::Vector2d px(spec.width * (0.3 + 0.008 * i), spec.height * (0.6 - 0.004 * i));
      Ray ray;
      ASSERT_TRUE(cam->Unproject(px, &ray)) << spec.model << " " << px.transpose();
      Eigen::Vector2d back;
      ASSERT_TRUE(cam->Project(ray.origin + 1e4 * ray.direction, &back)) << spec.model;
      EXPECT_LT((back - px).norm(), 1e-6) << spec.model;
    }
  }
}

// A resampled frame's camera: every point lands where the pixel grid moved it, for every model.
TEST(CameraSpecTest, ResizedSpecFollowsThePixelGrid) {
  for (const CameraSpec& spec : AllSpecs()) {
    for (const double f : {0.5, 0.25, 2.0}) {
      const int w = static_cast<int>(spec.width * f), h = static_cast<int>(spec.height * f);
      auto resized = ResizedCameraSpec(spec, w, h);
      ASSERT_TRUE(resized.ok()) << spec.model << ": " << resized.status().ToString();
      EXPECT_EQ(resized->width, w);
      EXPECT_EQ(resized->height, h);
      auto cam = Make(spec);
      auto small = Make(*resized);
      ASSERT_NE(small, nullptr) << spec.model;
      for (int i = 0; i < 20; ++i) {
        const Eigen::Vector3d p = 3.0 * InsideDirection(*cam, 0.1 * i - 1, 0.5 - 0.05 * i);
        Eigen::Vector2d a, b;
        ASSERT_TRUE(cam->Project(p, &a)) << spec.model;
        ASSERT_TRUE(small->Project(p, &b)) << spec.model;
        EXPECT_LT((b - ((a.array() + 0.5) * f - 0.5).matrix()).norm(), 1e-9)
            << spec.model << " x" << f << " at " << p.transpose();
      }
    }
  }
  CameraSpec spec = testing::ParaboloidSpec();
  auto bad = ResizedCameraSpec(spec, spec.width / 2, spec.height);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("same factor"), std::string::npos);
  spec.model = "fisheye";
  bad = ResizedCameraSpec(spec, spec.width, spec.height);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("fisheye"), std::string::npos);
}

// Central differences of Project, against the model's Jacobians.
TEST(CameraModelTest, JacobiansMatchFiniteDifferences) {
  for (const CameraSpec& spec : AllSpecs()) {
    auto cam = Make(spec);
    const int n = cam->NumParameters();
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector3d p = InsideDirection(*cam, std::sin(i), std::cos(1.7 * i)) * 3.0;
      Eigen::Vector2d px;
      RowJacobian23 jp;
      std::vector<double> jk(std::size_t{2} * n);
      ASSERT_TRUE(cam->ProjectJacobian(p, &px, &jp, jk.data())) << spec.model;
      Eigen::Vector2d px2;
      ASSERT_TRUE(cam->Project(p, &px2));
      EXPECT_LT((px - px2).norm(), 1e-12);
      for (int c = 0; c < 3; ++c) {
        const double h = 1e-6;
        Eigen::Vector3d a = p, b = p;
        a[c] += h;
        b[c] -= h;
        Eigen::Vector2d pa, pb;
        ASSERT_TRUE(cam->Project(a, &pa) && cam->Project(b, &pb));
        const Eigen::Vector2d fd = (pa - pb) / (2 * h);
        EXPECT_NEAR(jp(0, c), fd.x(), 1e-5 * (1 + std::abs(fd.x()))) << spec.model << " c" << c;
        EXPECT_NEAR(jp(1, c), fd.y(), 1e-5 * (1 + std::abs(fd.y()))) << spec.model << " c" << c;
      }
      // Parameters: perturb through the spec (which also re-validates).
      CameraSpec base = cam->Spec();
      for (int k = 0; k < n; ++k) {
        const std::string name = cam->ParameterNames()[k];
        const double v = base.parameters[name];
        const double h = 1e-6 * std::max(1.0, std::abs(v));
        CameraSpec sa = base, sb = base;
        sa.parameters[name] = v + h;
        sb.parameters[name] = v - h;
        auto ca = Make(sa), cb = Make(sb);
        Eigen::Vector2d pa, pb;
        ASSERT_TRUE(ca->Project(p, &pa) && cb->Project(p, &pb));
        const Eigen::Vector2d fd = (pa - pb) / (2 * h);
        EXPECT_NEAR(jk[k], fd.x(), 2e-5 * (1 + std::abs(fd.x()))) << spec.model << " " << name;
        EXPECT_NEAR(jk[n + k], fd.y(), 2e-5 * (1 + std::abs(fd.y()))) << spec.model << " " << name;
      }
    }
  }
}

// Ceres Jets through the templated Project, against the CameraModel's Jacobians (checked
// against finite differences above) and against finite differences directly.
template <typename M>
void CheckJets(const CameraSpec& spec, const Eigen::Vector3d& p) {
  constexpr int kN = M::kNumParams;
  using J = ceres::Jet<double, 3 + kN>;
  auto cam = Make(spec);
  std::array<J, kN> k;
  for (int i = 0; i < kN; ++i) k[i] = J(cam->Parameters()[i], 3 + i);
  const J pj[3] = {J(p.x(), 0), J(p.y(), 1), J(p.z(), 2)};
  J px[2];
  ASSERT_TRUE(M::Project(k.data(), pj, px)) << spec.model;
  Eigen::Vector2d ref;
  RowJacobian23 jp;
  std::vector<double> jk(std::size_t{2} * kN);
  ASSERT_TRUE(cam->ProjectJacobian(p, &ref, &jp, jk.data()));
  for (int r = 0; r < 2; ++r) {
    EXPECT_NEAR(px[r].a, ref[r], 1e-12);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(px[r].v[c], jp(r, c), 1e-9 * (1 + std::abs(jp(r, c)))) << spec.model;
      const double h = 1e-6;
      Eigen::Vector3d a = p, b = p;
      a[c] += h;
      b[c] -= h;
      Eigen::Vector2d pa, pb;
      ASSERT_TRUE(cam->Project(a, &pa) && cam->Project(b, &pb));
      const double fd = (pa[r] - pb[r]) / (2 * h);
      EXPECT_NEAR(px[r].v[c], fd, 1e-5 * (1 + std::abs(fd))) << spec.model;
    }
    for (int c = 0; c < kN; ++c) {
      EXPECT_NEAR(px[r].v[3 + c], jk[r * kN + c], 1e-9 * (1 + std::abs(jk[r * kN + c])))
          << spec.model << " " << M::kParamNames[c];
    }
  }
}

TEST(CameraModelTest, CeresJetsFlowThroughEveryModel) {
  for (int i = 0; i < 10; ++i) {
    const double a = std::sin(0.7 * i), b = std::cos(1.3 * i);
    const Eigen::Vector3d down = Eigen::Vector3d(0.8 * a, 0.8 * b, -0.6) * 2.0;
    CheckJets<ParaboloidModel>(testing::ParaboloidSpec(), down);
    CheckJets<ParaboloidNonTelecentricModel>(testing::NonTelecentricSpec(), down);
    CheckJets<MeiModel>(testing::MeiSpec(), down);
    CheckJets<PinholeRadTanModel>(testing::PinholeSpec(),
                                  Eigen::Vector3d(0.3 * a, 0.25 * b, 1.0) * 2.0);
  }
  // Exactly on the axis, where the non-central model uses the paraxial limit of rho / R.
  CheckJets<ParaboloidNonTelecentricModel>(testing::NonTelecentricSpec(),
                                           Eigen::Vector3d(0.001, -0.0005, -2.0));
  CheckJets<ParaboloidModel>(testing::ParaboloidSpec(), Eigen::Vector3d(0, 0, -2.0));
}

TEST(CameraModelTest, IsCentralOnlyForCentralModels) {
  for (const CameraSpec& spec : AllSpecs()) {
    EXPECT_EQ(Make(spec)->IsCentral(), spec.model != "paraboloid_nontelecentric");
  }
}

}  // namespace
}  // namespace soi::camera
