// The mirror's image circle from frames and a fit's field held inside it
// (soi/host/calibration/image_circle.hpp), on drawn frames with known circles.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

#include "soi/common/camera/camera_model.hpp"
#include "soi/host/calibration/image_circle.hpp"

namespace soi::calib {
namespace {

// A gray frame: textured scene inside the circle (and dark inside `hole_r` about its centre, the
// camera's own reflection), the housing's dark noise outside.
image::Image DiscFrame(int w, int h, double cx, double cy, double r, double hole_r,
                       std::uint64_t seed) {
  image::Image img(w, h, image::PixelFormat::kGray8);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> scene(60, 250), dark(0, 12);
  for (int y = 0; y < h; ++y) {
    std::uint8_t* row = img.view().row(y);
    for (int x = 0; x < w; ++x) {
      const double d = std::hypot(x - cx, y - cy);
      row[x] = static_cast<std::uint8_t>(d <= r && d > hole_r ? scene(rng) : dark(rng));
    }
  }
  return img;
}

ImageCircle FitFrames(int w, int h, double cx, double cy, double r, double hole_r) {
  ImageCircleFinder f(w, h);
  for (std::uint64_t s = 0; s < 5; ++s)
    EXPECT_TRUE(f.Add(DiscFrame(w, h, cx, cy, r, hole_r, s).view()).ok());
  return f.Fit();
}

TEST(ImageCircle, FindsAnOffCentreCircleAndIgnoresTheDarkCentre) {
  const ImageCircle c = FitFrames(512, 512, 251.4, 258.3, 240.2, 30);
  ASSERT_TRUE(c.found) << c.why_not;
  EXPECT_NEAR(c.cx, 251.4, 0.3);
  EXPECT_NEAR(c.cy, 258.3, 0.3);
  EXPECT_NEAR(c.radius_px, 240.2, 0.6);  // pixels are inside when their centre is
  EXPECT_LT(c.rms_px, 0.6);
  EXPECT_EQ(c.frames, 5);
}

TEST(ImageCircle, AClippedCircleIsFitOnTheRimThatIsInTheImage) {
  // Wider than the sensor: the rim is visible only at the corners' diagonals.
  const ImageCircle c = FitFrames(400, 300, 200, 150, 190, 0);
  ASSERT_TRUE(c.found) << c.why_not;
  EXPECT_NEAR(c.radius_px, 190, 0.8);
  EXPECT_NEAR(c.cx, 200, 0.8);
  EXPECT_NEAR(c.cy, 150, 0.8);
  EXPECT_LT(c.rim_points_total, 720);  // the rays that meet the border carry no rim point
}

TEST(ImageCircle, NoRimWhenTheMirrorFillsTheSensor) {
  const ImageCircle c = FitFrames(200, 200, 100, 100, 400, 0);
  EXPECT_FALSE(c.found);
  EXPECT_NE(c.why_not.find("fills the sensor"), std::string::npos) << c.why_not;
}

TEST(ImageCircle, RefusesAFrameOfAnotherSize) {
  ImageCircleFinder f(64, 64);
  const Status s = f.Add(DiscFrame(32, 64, 16, 32, 10, 0, 1).view());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("expected 64x64"), std::string::npos) << s.message();
  EXPECT_FALSE(f.Fit().found);
}

TEST(ImageCircle, LimitsAFieldThatReachesPastTheRim) {
  // The ideal paraboloid's horizon (90 degrees) at 250 px from (256, 256); the frames' rim at
  // 230 px from (246, 256): the model's field crosses it by up to ~32 px on the +x side.
  camera::CameraSpec spec{
      "paraboloid", 1, 512, 512, {{"focal_radius", 250}, {"cx", 256}, {"cy", 256}}};
  const ImageCircle c = FitFrames(512, 512, 246, 256, 230, 0);
  ASSERT_TRUE(c.found) << c.why_not;
  Result<FieldLimit> l = LimitFieldToImageCircle(&spec, c, 512, 512, 2.0);
  ASSERT_TRUE(l.ok()) << l.status().ToString();
  EXPECT_TRUE(l->reduced);
  EXPECT_NEAR(l->overshoot_px, 250 - (230 - 2) + 10, 1.5);
  EXPECT_LT(l->max_field_angle_deg, 90);
  EXPECT_DOUBLE_EQ(spec.parameters.at("max_field_angle_deg"), l->max_field_angle_deg);
  // Every pixel the limited model calls valid is inside the circle less the margin (to the
  // half pixel the ring is sampled at); the field is the largest such (0.3 degree more crosses).
  auto inside = [&](const camera::CameraSpec& s, double tolerance) {
    auto m = camera::CreateCameraModel(s);
    EXPECT_TRUE(m.ok());
    for (int y = 0; y < 512; ++y)
      for (int x = 0; x < 512; ++x)
        if ((*m)->IsValid({x, y}) && std::hypot(x - c.cx, y - c.cy) > c.radius_px - 2 + tolerance)
          return false;
    return true;
  };
  EXPECT_TRUE(inside(spec, 0.5));
  camera::CameraSpec wider = spec;
  wider.parameters["max_field_angle_deg"] += 0.3;
  EXPECT_FALSE(inside(wider, 0.5));
}

TEST(ImageCircle, KeepsAFieldInsideTheRimAndRefusesACircleThatDoesNotBelong) {
  camera::CameraSpec spec{
      "paraboloid", 1, 512, 512, {{"focal_radius", 200}, {"cx", 256}, {"cy", 256}}};
  const ImageCircle c = FitFrames(512, 512, 256, 256, 240, 0);
  ASSERT_TRUE(c.found);
  Result<FieldLimit> l = LimitFieldToImageCircle(&spec, c, 512, 512, 2.0);
  ASSERT_TRUE(l.ok());
  EXPECT_FALSE(l->reduced);
  EXPECT_EQ(l->overshoot_px, 0);
  EXPECT_EQ(spec.parameters.at("max_field_angle_deg"), 90);
  // A circle in one corner of the image: no field about (256, 256) fits in it.
  const ImageCircle corner = FitFrames(512, 512, 60, 60, 40, 0);
  ASSERT_TRUE(corner.found) << corner.why_not;
  Result<FieldLimit> bad = LimitFieldToImageCircle(&spec, corner, 512, 512, 2.0);
  EXPECT_EQ(bad.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(bad.status().message().find("do not belong together"), std::string::npos);
  Result<FieldLimit> size = LimitFieldToImageCircle(&spec, c, 1024, 1024, 2.0);
  EXPECT_EQ(size.status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace soi::calib
