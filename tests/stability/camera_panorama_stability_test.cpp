// Stability of CylindricalPanorama's table: elevations at the mirror's limits and the poles,
// 1 x 1 and extreme aspect outputs, a camera whose image circle is mostly off the sensor, and
// every camera model. Every tap is checked to stay inside the source image (no out-of-bounds
// read), weights in range, sources finite; Unwrap runs on each.
#include <gtest/gtest.h>

#include <cmath>

#include "camera_test_cameras.hpp"
#include "soi/common/camera/panorama.hpp"

namespace soi::camera {
namespace {

// Checks every tap explicitly and unwraps a gray and an RGB image of the camera's size.
void CheckTable(const CylindricalPanorama& p) {
  const int w = p.source_width(), h = p.source_height();
  std::size_t valid = 0;
  for (int r = 0; r < p.height(); ++r) {
    for (int c = 0; c < p.width(); ++c) {
      const Eigen::Vector3d ray = p.RayAt(c, r);
      ASSERT_TRUE(ray.allFinite()) << c << "," << r;
      const CylindricalPanorama::Tap& t = p.TapAt(c, r);
      if (t.x0 < 0) continue;
      ++valid;
      ASSERT_GE(t.y0, 0);
      ASSERT_LT(t.x0 + t.dx, w) << c << "," << r;
      ASSERT_LT(t.y0 + t.dy, h) << c << "," << r;
      ASSERT_LE(t.dx, 1);
      ASSERT_LE(t.dy, 1);
      ASSERT_LE(t.wx, 256);
      ASSERT_LE(t.wy, 256);
      // A weight on a missing neighbour would read nothing, but must be zero anyway.
      if (t.dx == 0) {
        ASSERT_EQ(t.wx, 0);
      }
      if (t.dy == 0) {
        ASSERT_EQ(t.wy, 0);
      }
      const std::optional<Eigen::Vector2d> s = p.SourceAt(c, r);
      ASSERT_TRUE(s.has_value());
      ASSERT_TRUE(s->allFinite());
    }
  }
  EXPECT_EQ(valid, p.valid_pixels());
  for (image::PixelFormat f : {image::PixelFormat::kGray8, image::PixelFormat::kRgb8}) {
    image::Image src(w, h, f);
    src.Fill(200);
    Result<image::Image> out = p.Unwrap(src);
    ASSERT_TRUE(out.ok()) << out.status().ToString();
    ASSERT_EQ(out->width(), p.width());
    ASSERT_EQ(out->height(), p.height());
    std::size_t lit = 0;
    const int ch = out->channels();
    for (int r = 0; r < out->height(); ++r) {
      for (int c = 0; c < out->width() * ch; ++c) {
        const int v = out->row(r)[c];
        ASSERT_TRUE(v == 0 || v == 200) << "pixel byte " << c << "," << r << " = " << v;
        lit += v == 200 ? 1 : 0;
      }
    }
    EXPECT_EQ(lit, valid * static_cast<std::size_t>(ch));
  }
}

Result<CylindricalPanorama> Make(const CameraSpec& spec, int w, int h,
                                 std::optional<double> lo = std::nullopt,
                                 std::optional<double> hi = std::nullopt) {
  PanoramaOptions o;
  o.width = w;
  o.height = h;
  o.elevation_min_deg = lo;
  o.elevation_max_deg = hi;
  return CylindricalPanorama::Create(spec, o);
}

TEST(CylindricalPanoramaStability, PolesAndMirrorLimits) {
  for (const CameraSpec& spec : testing::AllSpecs()) {
    SCOPED_TRACE(spec.model);
    for (auto [lo, hi] : {std::pair{-90.0, 90.0}, std::pair{-90.0, -89.999}, std::pair{-0.01, 0.01},
                          std::pair{89.99, 90.0}, std::pair{-1e-9, 0.0}}) {
      SCOPED_TRACE(std::to_string(lo) + ".." + std::to_string(hi));
      Result<CylindricalPanorama> p = Make(spec, 73, 41, lo, hi);
      ASSERT_TRUE(p.ok()) << p.status().ToString();
      CheckTable(*p);
    }
  }
}

TEST(CylindricalPanoramaStability, TinyAndExtremeAspectOutputs) {
  for (const CameraSpec& spec : testing::AllSpecs()) {
    SCOPED_TRACE(spec.model);
    for (auto [w, h] : {std::pair{1, 1}, std::pair{1, 2}, std::pair{4096, 1}, std::pair{1, 4096},
                        std::pair{16384, 2}}) {
      SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h));
      Result<CylindricalPanorama> p = Make(spec, w, h);
      ASSERT_TRUE(p.ok()) << p.status().ToString();
      CheckTable(*p);
    }
  }
}

TEST(CylindricalPanoramaStability, TinySourceImages) {
  for (auto [w, h] : {std::pair{1, 1}, std::pair{2, 1}, std::pair{1, 3}}) {
    CameraSpec spec = testing::ParaboloidSpec();
    spec.width = w;
    spec.height = h;
    spec.parameters["cx"] = 0.5 * (w - 1);
    spec.parameters["cy"] = 0.5 * (h - 1);
    spec.parameters["focal_radius"] = 0.5 * std::min(w, h);
    Result<CylindricalPanorama> p = Make(spec, 32, 8, -90.0, 0.0);
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    CheckTable(*p);
    EXPECT_GT(p->valid_pixels(), 0u);
  }
}

// The image circle's centre far off the sensor: most rays land outside the image.
TEST(CylindricalPanoramaStability, ImageCircleMostlyOffTheSensor) {
  CameraSpec spec = testing::ParaboloidSpec();
  spec.parameters["cx"] = -700;
  spec.parameters["cy"] = 1500;
  spec.parameters["focal_radius"] = 1200;
  Result<CylindricalPanorama> p = Make(spec, 256, 64);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  CheckTable(*p);
  EXPECT_GT(p->valid_pixels(), 0u);
  EXPECT_LT(p->valid_pixels(), 256u * 64u / 2);

  // Entirely off the sensor: the clip range, every pixel black.
  spec.parameters["cx"] = -5000;
  spec.parameters["focal_radius"] = 100;
  Result<CylindricalPanorama> none = Make(spec, 64, 16);
  ASSERT_TRUE(none.ok()) << none.status().ToString();
  EXPECT_EQ(none->valid_pixels(), 0u);
  EXPECT_DOUBLE_EQ(none->elevation_min_deg(), kDefaultElevationMinDeg);
  EXPECT_DOUBLE_EQ(none->elevation_max_deg(), kDefaultElevationMaxDeg);
  CheckTable(*none);
}

// A huge focal radius (the horizon far outside the image) and a tiny one (the whole mirror in
// a few pixels).
TEST(CylindricalPanoramaStability, ExtremeFocalRadius) {
  for (double f : {1e-3, 0.5, 1e6}) {
    CameraSpec spec = testing::ParaboloidSpec();
    spec.parameters["focal_radius"] = f;
    Result<CylindricalPanorama> p = Make(spec, 128, 32);
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    CheckTable(*p);
  }
}

}  // namespace
}  // namespace soi::camera
