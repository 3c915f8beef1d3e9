// CylindricalPanorama (common/camera/panorama.hpp): the table against the camera model, the
// column and row conventions on synthetic images, the default elevation range, option errors.
#include <gtest/gtest.h>

#include <cmath>

#include "camera_test_cameras.hpp"
#include "soi/common/camera/panorama.hpp"

namespace soi::camera {
namespace {

using testing::Make;
using testing::ParaboloidSpec;

// Every output pixel's tap samples where the camera model projects the pixel's ray (to the
// 1/256-pixel weight quantisation), and exactly the pixels whose ray misses are black.
TEST(CylindricalPanoramaTest, EachSourceIsTheProjectionOfItsRay) {
  for (const CameraSpec& spec : testing::AllSpecs()) {
    SCOPED_TRACE(spec.model);
    auto cam = Make(spec);
    ASSERT_NE(cam, nullptr);
    PanoramaOptions o;
    o.width = 97;
    o.height = 31;
    Result<CylindricalPanorama> pano = CylindricalPanorama::Create(*cam, o);
    ASSERT_TRUE(pano.ok()) << pano.status().ToString();
    int checked = 0;
    for (int r = 0; r < pano->height(); ++r) {
      for (int c = 0; c < pano->width(); ++c) {
        Eigen::Vector2d px;
        const bool hit = cam->Project(pano->RayAt(c, r), &px) && cam->InImage(px);
        const std::optional<Eigen::Vector2d> src = pano->SourceAt(c, r);
        ASSERT_EQ(hit, src.has_value()) << "pixel " << c << "," << r;
        if (!hit) continue;
        const Eigen::Vector2d want(std::clamp(px.x(), 0.0, cam->width() - 1.0),
                                   std::clamp(px.y(), 0.0, cam->height() - 1.0));
        EXPECT_NEAR(src->x(), want.x(), 0.5 / 256 + 1e-9) << "pixel " << c << "," << r;
        EXPECT_NEAR(src->y(), want.y(), 0.5 / 256 + 1e-9) << "pixel " << c << "," << r;
        ++checked;
      }
    }
    EXPECT_GT(checked, 0);
    EXPECT_EQ(static_cast<std::size_t>(checked), pano->valid_pixels());
  }
}

TEST(CylindricalPanoramaTest, RayConventions) {
  PanoramaOptions o;
  o.width = 8;
  o.height = 4;
  o.elevation_min_deg = -40.0;
  o.elevation_max_deg = 0.0;
  Result<CylindricalPanorama> pano = CylindricalPanorama::Create(ParaboloidSpec(), o);
  ASSERT_TRUE(pano.ok()) << pano.status().ToString();
  // Column 0: +x; column 2 (90 deg): +y. Row 0: the top (el = -5 deg), row 3: el = -35 deg.
  const Eigen::Vector3d top0 = pano->RayAt(0, 0);
  EXPECT_NEAR(top0.y(), 0.0, 1e-12);
  EXPECT_GT(top0.x(), 0.0);
  EXPECT_NEAR(std::asin(top0.z()) * 180 / M_PI, -5.0, 1e-9);
  const Eigen::Vector3d left = pano->RayAt(2, 3);
  EXPECT_NEAR(left.x(), 0.0, 1e-12);
  EXPECT_GT(left.y(), 0.0);
  EXPECT_NEAR(std::asin(left.z()) * 180 / M_PI, -35.0, 1e-9);
  EXPECT_NEAR(pano->RayAt(5, 1).norm(), 1.0, 1e-12);
}

// The paraboloid sees elevations up to max_field_angle_deg - 90; the default range is that,
// clipped to [-30, 60].
TEST(CylindricalPanoramaTest, DefaultElevationRangeComesFromTheMirror) {
  Result<CylindricalPanorama> flat = CylindricalPanorama::Create(ParaboloidSpec());
  ASSERT_TRUE(flat.ok()) << flat.status().ToString();
  EXPECT_EQ(flat->width(), 1024);
  EXPECT_EQ(flat->height(), 256);
  EXPECT_DOUBLE_EQ(flat->elevation_min_deg(), -30.0);
  EXPECT_NEAR(flat->elevation_max_deg(), 0.0, 0.25);

  CameraSpec wide = ParaboloidSpec();
  wide.parameters["max_field_angle_deg"] = 120;
  wide.parameters["focal_radius"] = 512 / std::tan(60 * M_PI / 180);  // the 120 deg rim fits
  Result<CylindricalPanorama> up = CylindricalPanorama::Create(wide);
  ASSERT_TRUE(up.ok()) << up.status().ToString();
  EXPECT_DOUBLE_EQ(up->elevation_min_deg(), -30.0);
  EXPECT_NEAR(up->elevation_max_deg(), 30.0, 0.25);

  Result<std::unique_ptr<CameraModel>> cam = CreateCameraModel(wide);
  ASSERT_TRUE(cam.ok());
  const std::optional<ElevationRange> seen = ElevationRangeOf(**cam);
  ASSERT_TRUE(seen.has_value());
  EXPECT_NEAR(seen->min_deg, -90.0, 1e-9);  // the mirror axis
  EXPECT_NEAR(seen->max_deg, 30.0, 0.25);
}

// A source image in 8 azimuth sectors (image angle = ray azimuth for the paraboloid) and 2
// rings (inner ring = low elevation) unwraps to 8 column bands, 2 row bands.
TEST(CylindricalPanoramaTest, SyntheticSectorsUnwrapToColumns) {
  const CameraSpec spec = ParaboloidSpec();
  const double cx = spec.parameters.at("cx"), cy = spec.parameters.at("cy");
  const double f = spec.parameters.at("focal_radius");
  image::Image gray(spec.width, spec.height, image::PixelFormat::kGray8);
  image::Image rgb(spec.width, spec.height, image::PixelFormat::kRgb8);
  // Elevation -15 deg: tan(theta / 2) with theta = 75 deg.
  const double ring = f * std::tan(75.0 / 2 * M_PI / 180);
  for (int v = 0; v < spec.height; ++v) {
    for (int u = 0; u < spec.width; ++u) {
      double a = std::atan2(v - cy, u - cx);
      if (a < 0) a += 2 * M_PI;
      const int sector = std::min(7, static_cast<int>(a / (M_PI / 4)));
      const bool outer = std::hypot(u - cx, v - cy) > ring;
      const auto value = static_cast<std::uint8_t>(20 + 25 * sector + (outer ? 10 : 0));
      gray.row(v)[u] = value;
      rgb.row(v)[std::ptrdiff_t{3} * u] = value;
      rgb.row(v)[3 * u + 1] = static_cast<std::uint8_t>(255 - value);
      rgb.row(v)[3 * u + 2] = 7;
    }
  }
  PanoramaOptions o;
  o.width = 64;
  o.height = 8;
  o.elevation_min_deg = -30.0;
  o.elevation_max_deg = 0.0;  // rows 0..3: above -15 deg (outer ring), 4..7 below
  Result<CylindricalPanorama> pano = CylindricalPanorama::Create(spec, o);
  ASSERT_TRUE(pano.ok()) << pano.status().ToString();
  Result<image::Image> g = pano->Unwrap(gray);
  Result<image::Image> c = pano->Unwrap(rgb);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_EQ(g->width(), 64);
  ASSERT_EQ(g->height(), 8);
  ASSERT_EQ(c->format(), image::PixelFormat::kRgb8);
  for (int sector = 0; sector < 8; ++sector) {
    for (int col = 8 * sector + 2; col <= 8 * sector + 6; ++col) {
      for (int row = 0; row < 8; ++row) {
        if (row == 3 || row == 4) continue;  // the ring's edge
        const int want = 20 + 25 * sector + (row < 4 ? 10 : 0);
        EXPECT_EQ(g->row(row)[col], want) << "column " << col << " row " << row;
        EXPECT_EQ(c->row(row)[std::ptrdiff_t{3} * col], want) << "column " << col << " row " << row;
        EXPECT_EQ(c->row(row)[3 * col + 1], 255 - want);
        EXPECT_EQ(c->row(row)[3 * col + 2], 7);
      }
    }
  }
}

TEST(CylindricalPanoramaTest, PixelsOutsideTheMirrorAreBlack) {
  const CameraSpec spec = ParaboloidSpec();
  image::Image white(spec.width, spec.height, image::PixelFormat::kGray8);
  white.Fill(255);
  PanoramaOptions o;
  o.width = 16;
  o.height = 10;
  o.elevation_min_deg = -50.0;
  o.elevation_max_deg = 50.0;  // rows above the horizon miss the mirror (max 90 deg field)
  Result<CylindricalPanorama> pano = CylindricalPanorama::Create(spec, o);
  ASSERT_TRUE(pano.ok());
  Result<image::Image> out = pano->Unwrap(white);
  ASSERT_TRUE(out.ok());
  for (int c = 0; c < 16; ++c) {
    for (int r = 0; r < 4; ++r) EXPECT_EQ(out->row(r)[c], 0) << c << "," << r;
    for (int r = 6; r < 10; ++r) EXPECT_EQ(out->row(r)[c], 255) << c << "," << r;
  }
}

TEST(CylindricalPanoramaTest, RejectsBadOptionsAndImagesNamingTheField) {
  auto expect_error = [](const PanoramaOptions& o, const std::string& field) {
    Result<CylindricalPanorama> p = CylindricalPanorama::Create(ParaboloidSpec(), o);
    ASSERT_FALSE(p.ok());
    EXPECT_EQ(p.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(p.status().message().find(field), std::string::npos) << p.status().ToString();
  };
  PanoramaOptions o;
  o.width = 0;
  expect_error(o, "width");
  o = {};
  o.height = 20000;
  expect_error(o, "height");
  o = {};
  o.elevation_min_deg = -10.0;
  expect_error(o, "elevation_max_deg");
  o.elevation_max_deg = -20.0;
  expect_error(o, "elevation_min_deg");
  o.elevation_max_deg = NAN;
  expect_error(o, "elevation_max_deg");

  o = {};
  o.width = 8;
  o.height = 2;
  Result<CylindricalPanorama> p = CylindricalPanorama::Create(ParaboloidSpec(), o);
  ASSERT_TRUE(p.ok());
  image::Image small(100, 100, image::PixelFormat::kGray8);
  EXPECT_EQ(p->Unwrap(small).status().code(), StatusCode::kInvalidArgument);
  image::Image floats(1024, 1024, image::PixelFormat::kGray32F);
  const Status st = p->Unwrap(floats).status();
  EXPECT_NE(st.message().find("format"), std::string::npos) << st.ToString();
}

}  // namespace
}  // namespace soi::camera
