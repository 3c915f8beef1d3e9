#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <opencv2/core.hpp>

#include "camera_test_cameras.hpp"
#include "soi/common/camera/reprojection.hpp"

namespace soi::camera {
namespace {

using testing::Make;

// Smooth, known function of direction: the synthetic scene.
double Scene(const Eigen::Vector3d& d) {
  return 0.5 + 0.3 * d.x() + 0.2 * d.y() * d.z() + 0.1 * d.z() * d.z();
}

// A source image whose pixel values are Scene(direction of the pixel's ray).
cv::Mat Render(const CameraModel& cam) {
  cv::Mat img(cam.height(), cam.width(), CV_32F, cv::Scalar(-1));
  for (int v = 0; v < cam.height(); ++v) {
    for (int u = 0; u < cam.width(); ++u) {
      Ray ray;
      if (cam.Unproject(Eigen::Vector2d(u, v), &ray)) img.at<float>(v, u) = Scene(ray.direction);
    }
  }
  return img;
}

// Every valid output pixel of the reprojection shows Scene(view direction); the table equals
// the per-pixel path. Returns the valid fraction.
double CheckView(const CameraModel& cam, const cv::Mat& src, const TargetView& view,
                 double tolerance) {
  const RemapTable table = BuildRemapTable(cam, view);
  EXPECT_EQ(table.map.type(), CV_32FC2);
  const cv::Mat out = ApplyRemap(src, table, cv::Scalar(-5));
  int valid = 0;
  double worst = 0;
  for (int v = 0; v < view.height(); ++v) {
    for (int u = 0; u < view.width(); ++u) {
      Eigen::Vector2d px;
      const bool ok = MapPixel(cam, view, Eigen::Vector2d(u, v), &px);
      const cv::Vec2f m = table.map.at<cv::Vec2f>(v, u);
      EXPECT_EQ(ok, table.valid.at<uint8_t>(v, u) == 255);
      if (!ok) {
        EXPECT_EQ(m[0], kInvalidRemap);
        EXPECT_EQ(out.at<float>(v, u), -5.0f);
        continue;
      }
      EXPECT_EQ(m[0], static_cast<float>(px.x()));
      EXPECT_EQ(m[1], static_cast<float>(px.y()));
      // Skip output pixels whose bilinear footprint touches the unrendered border.
      const int u0 = static_cast<int>(px.x()), v0 = static_cast<int>(px.y());
      bool inside = true;
      for (int dv = 0; dv < 2; ++dv) {
        for (int du = 0; du < 2; ++du) {
          inside &=
              src.at<float>(std::min(v0 + dv, src.rows - 1), std::min(u0 + du, src.cols - 1)) >= 0;
        }
      }
      if (!inside) continue;
      ++valid;
      worst = std::max(worst, std::abs(out.at<float>(v, u) - Scene(view.Direction(u, v))));
    }
  }
  EXPECT_LT(worst, tolerance) << cam.ModelName();
  return static_cast<double>(valid) / (view.width() * view.height());
}

class ReprojectionTest : public ::testing::TestWithParam<CameraSpec> {};

TEST_P(ReprojectionTest, ViewsShowTheSceneFunction) {
  CameraSpec spec = GetParam();
  auto cam = Make(spec);
  const cv::Mat src = Render(*cam);
  auto cyl = TargetView::Cylindrical(360, 90, -60, -1);
  ASSERT_TRUE(cyl.ok());
  EXPECT_GT(CheckView(*cam, src, *cyl, 2e-4), 0.9) << spec.model;

  auto eq = TargetView::Equirectangular(360, 180);
  ASSERT_TRUE(eq.ok());
  // The mirror sees the lower hemisphere (and the non-central one slightly above it).
  const double frac = CheckView(*cam, src, *eq, 2e-4);
  EXPECT_GT(frac, 0.45) << spec.model;
  EXPECT_LT(frac, 0.55) << spec.model;

  auto per = TargetView::Perspective(200, 150, 90, TargetView::LookAt(30, -45));
  ASSERT_TRUE(per.ok());
  EXPECT_GT(CheckView(*cam, src, *per, 2e-4), 0.99) << spec.model;
}

INSTANTIATE_TEST_SUITE_P(Models, ReprojectionTest,
                         ::testing::Values(testing::ParaboloidSpec(), testing::NonTelecentricSpec(),
                                           testing::MeiSpec()),
                         [](const auto& p) { return p.param.model; });

TEST(TargetViewTest, DirectionsFollowTheDocumentedConventions) {
  auto cyl = TargetView::Cylindrical(360, 100, -45, 45);
  ASSERT_TRUE(cyl.ok());
  // Column u looks at azimuth -(u + 0.5) degrees; the middle row at elevation 0.
  Eigen::Vector3d d = cyl->Direction(89.5, 49.5);
  EXPECT_NEAR(std::atan2(d.y(), d.x()), -M_PI / 2, 1e-12);
  EXPECT_NEAR(d.z(), 0.0, 1e-12);
  // Top edge at tan(45 deg).
  d = cyl->Direction(0, -0.5);
  EXPECT_NEAR(d.z() / d.head<2>().norm(), 1.0, 1e-12);

  auto eq = TargetView::Equirectangular(360, 180);
  d = eq->Direction(0, 179.5);
  EXPECT_NEAR(d.z(), -1.0, 1e-12);

  const Eigen::Matrix3d R = TargetView::LookAt(90, -30);
  auto per = TargetView::Perspective(101, 81, 60, R);
  ASSERT_TRUE(per.ok());
  d = per->Direction(50, 40);
  EXPECT_NEAR((d - Eigen::Vector3d(0, std::cos(M_PI / 6), -0.5)).norm(), 0, 1e-12);
  // Image up (smaller v) points toward +z; image right is clockwise seen from above.
  EXPECT_GT(per->Direction(50, 0).z(), d.z());
  EXPECT_GT(per->Direction(100, 40).x(), 0);
  // Straight down still has a well-defined frame.
  EXPECT_NEAR(TargetView::LookAt(0, -90).determinant(), 1.0, 1e-12);
}

TEST(TargetViewTest, RejectsBadRanges) {
  EXPECT_FALSE(TargetView::Cylindrical(100, 10, -90, 0).ok());
  EXPECT_FALSE(TargetView::Cylindrical(100, 10, 10, 0).ok());
  EXPECT_FALSE(TargetView::Cylindrical(0, 10, -10, 0).ok());
  EXPECT_FALSE(TargetView::Equirectangular(100, 10, -91, 0).ok());
  EXPECT_FALSE(TargetView::Perspective(100, 10, 180, Eigen::Matrix3d::Identity()).ok());
  EXPECT_FALSE(TargetView::Perspective(100, 10, 60, 2 * Eigen::Matrix3d::Identity()).ok());
}

TEST(RemapTest, PinholeSourceAndByteImages) {
  auto cam = Make(testing::PinholeSpec());
  // A perspective view along the pinhole's own axis (+z) with a narrower field.
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  auto per = TargetView::Perspective(160, 120, 40, R);
  ASSERT_TRUE(per.ok());
  const cv::Mat src = Render(*cam);
  EXPECT_GT(CheckView(*cam, src, *per, 2e-4), 0.99);
  cv::Mat bytes(cam->height(), cam->width(), CV_8UC3, cv::Scalar(10, 20, 30));
  const cv::Mat out = ApplyRemap(bytes, BuildRemapTable(*cam, *per));
  EXPECT_EQ(out.type(), CV_8UC3);
  EXPECT_EQ(out.at<cv::Vec3b>(60, 80), cv::Vec3b(10, 20, 30));
}

}  // namespace
}  // namespace soi::camera
