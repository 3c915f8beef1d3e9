// Correspondence fields, colour correction and the renderer (Chapter 5) on small synthetic
// captures: two cameras whose frames are one textured picture panned by a known number of
// pixels, frames of one camera with a square moving, a near square before a far background,
// constant frames, and a camera with another gain and offset. The spacetime render at a
// midpoint must look like the picture panned by half (far better than the cross-fade), at a
// vertex it is the frame itself.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "soi/host/spacetime/colour.hpp"
#include "soi/host/spacetime/correspondence.hpp"
#include "soi/host/spacetime/navigation.hpp"
#include "soi/host/spacetime/render.hpp"
#include "spacetime_synthetic.hpp"

namespace soi::spacetime {
namespace {

constexpr int kW = 96, kH = 64;
constexpr double kFps = 25;

// A synchronised capture of `cameras` cameras (an arc, cam_01 right of cam_00) with `frames[c][k]`
// as camera c's frame k, its navigation space and its fields at full resolution.
struct Capture {
  Rig rig;
  std::vector<std::vector<cv::Mat>> by_camera;
  std::optional<NavigationSpace> space;
  std::vector<cv::Mat> by_id;
  std::optional<CorrespondenceFields> fields;

  explicit Capture(std::vector<std::vector<cv::Mat>> frames) : by_camera(std::move(frames)) {
    const int n = static_cast<int>(by_camera.size());
    rig = testing::ArcRig(n);
    std::vector<int> counts;
    for (const auto& f : by_camera) counts.push_back(static_cast<int>(f.size()));
    Result<NavigationSpace> s =
        NavigationSpace::Build(rig, counts, std::vector<double>(static_cast<std::size_t>(n), kFps),
                               testing::Offsets(rig, std::vector<double>(n, 0.0)));
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    space.emplace(std::move(*s));
    for (nav::SampleId id = 0; id < space->frame_count(); ++id) {
      const FrameRef& f = space->frame(id);
      by_id.push_back(
          by_camera[static_cast<std::size_t>(f.camera)][static_cast<std::size_t>(f.index)]);
    }
    FlowOptions o;
    o.scale = 1;
    Result<CorrespondenceFields> cf =
        CorrespondenceFields::Compute(*space, Source(), space->spacing_deg(), o);
    EXPECT_TRUE(cf.ok()) << cf.status().ToString();
    fields.emplace(std::move(*cf));
  }
  FrameSource Source() const {
    return [this](nav::SampleId id) -> const cv::Mat& { return by_id.at(id); };
  }
  NavPoint At(double camera, double frame) const {
    // Between cameras floor(camera) and the next, at frame `frame` of the (synchronised) clocks.
    const int c0 = static_cast<int>(std::floor(camera));
    const int c1 = std::min(c0 + 1, static_cast<int>(by_camera.size()) - 1);
    const double a = camera - c0;
    const double u = (1 - a) * space->camera_coords(c0).x() + a * space->camera_coords(c1).x();
    return {u, 0, frame / kFps};
  }
  SpacetimeFrame Render(const NavPoint& p, Method m, const ColourCorrection* colours = nullptr,
                        CollisionRule rule = CollisionRule::kDisparity) const {
    const SpacetimeRenderer r(*space, Source(), &*fields, colours);
    SpacetimeRenderOptions o;
    o.method = m;
    o.collision = rule;
    Result<SpacetimeFrame> f = r.Render(p, o);
    EXPECT_TRUE(f.ok()) << f.status().ToString();
    return f.ok() ? std::move(*f) : SpacetimeFrame{};
  }
};

double Psnr(const SpacetimeFrame& f, const cv::Mat& truth) {
  return cv::PSNR(f.rgb, truth(f.crop));
}

TEST(SpacetimeRender, MidpointOfAPanIsThePanByHalf) {
  // cam_01 stands right of cam_00: the picture moves 8 pixels left in its frames.
  const cv::Mat wide = testing::TexturedFrame(kW + 24, kH, 11);
  const std::vector<cv::Mat> f0(3, testing::Window(wide, 12, kW, kH)),
      f1(3, testing::Window(wide, 20, kW, kH));
  const Capture cap({f0, f1});
  const cv::Mat half = testing::Window(wide, 16, kW, kH);
  const NavPoint mid = cap.At(0.5, 1);
  const SpacetimeFrame st = cap.Render(mid, Method::kSpacetime);
  const SpacetimeFrame xf = cap.Render(mid, Method::kCrossFade);
  const SpacetimeFrame nn = cap.Render(mid, Method::kNearest);
  ASSERT_FALSE(st.rgb.empty());
  EXPECT_EQ(st.rgb.type(), CV_8UC3);
  EXPECT_EQ(st.crop.width, st.rgb.cols);
  EXPECT_EQ(st.crop.height, st.rgb.rows);
  EXPECT_NEAR(st.where.weightOf(cap.space->id_of(0, 1)), 0.5, 1e-12);
  EXPECT_NEAR(st.where.weightOf(cap.space->id_of(1, 1)), 0.5, 1e-12);
  const double p_st = Psnr(st, half), p_xf = Psnr(xf, half), p_nn = Psnr(nn, half);
  EXPECT_GT(p_st, 30.0);
  EXPECT_GT(p_st, p_xf + 8) << "cross-fade " << p_xf;
  EXPECT_GT(p_st, p_nn + 8) << "nearest " << p_nn;
  EXPECT_LT(st.hole_fraction, 0.1);
  // A quarter of the way: the pan by a quarter.
  const SpacetimeFrame q = cap.Render(cap.At(0.25, 1), Method::kSpacetime);
  EXPECT_GT(Psnr(q, testing::Window(wide, 14, kW, kH)), 30.0);
  // The fields say what the pan is: 8 pixels left from cam_00 to cam_01, and back.
  const Field* m01 = cap.fields->Get(cap.space->id_of(0, 1), cap.space->id_of(1, 1));
  const Field* m10 = cap.fields->Get(cap.space->id_of(1, 1), cap.space->id_of(0, 1));
  ASSERT_NE(m01, nullptr);
  ASSERT_NE(m10, nullptr);
  const cv::Vec2s v01 = m01->flow.at<cv::Vec2s>(kH / 2, kW / 2);
  const cv::Vec2s v10 = m10->flow.at<cv::Vec2s>(kH / 2, kW / 2);
  EXPECT_NEAR(v01[0] / 16.0, -8, 0.5);
  EXPECT_NEAR(v01[1] / 16.0, 0, 0.5);
  EXPECT_NEAR(v10[0] / 16.0, 8, 0.5);
  EXPECT_EQ(cap.fields->width(), kW);
  EXPECT_EQ(cap.fields->height(), kH);
  EXPECT_EQ(cap.fields->reports().size(), cap.space->edges().size());
  EXPECT_EQ(cap.fields->Get(cap.space->id_of(0, 0), cap.space->id_of(0, 0)), nullptr);
}

// Flow at the seed's motion limit (correspondences of 10 % of the image): the edges beyond it
// are flagged, those inside are not, and the midpoint is still the pan by half.
TEST(SpacetimeRender, PansAtTheMotionLimitAreFlaggedAndStillInterpolated) {
  for (const int shift : {6, 12}) {
    const cv::Mat wide = testing::TexturedFrame(kW + 2 * shift + 8, kH, 21);
    const std::vector<cv::Mat> f0(2, testing::Window(wide, 4, kW, kH)),
        f1(2, testing::Window(wide, 4 + shift, kW, kH));
    const Capture cap({f0, f1});
    bool flagged = false;
    for (const EdgeReport& r : cap.fields->reports()) {
      if (cap.space->frame(r.edge.a).camera == cap.space->frame(r.edge.b).camera) continue;
      flagged |= r.beyond_limits;
      EXPECT_NEAR(r.motion_frac, static_cast<double>(shift) / kW, 0.03) << shift;
    }
    EXPECT_EQ(flagged, shift > 0.1 * kW) << shift;
    const SpacetimeFrame st = cap.Render(cap.At(0.5, 0.5), Method::kSpacetime);
    EXPECT_GT(Psnr(st, testing::Window(wide, 4 + shift / 2, kW, kH)), 25.0) << shift;
  }
}

TEST(SpacetimeRender, AVertexReproducesItsFrame) {
  const cv::Mat wide = testing::TexturedFrame(kW + 24, kH, 12);
  std::vector<cv::Mat> f0, f1;
  for (int k = 0; k < 3; ++k) {
    f0.push_back(testing::Window(wide, 12 + k, kW, kH));
    f1.push_back(testing::Window(wide, 18 + k, kW, kH));
  }
  const Capture cap({f0, f1});
  for (int c = 0; c < 2; ++c)
    for (int k = 0; k < 3; ++k) {
      const SpacetimeFrame f = cap.Render(cap.At(c, k), Method::kSpacetime);
      ASSERT_FALSE(f.rgb.empty());
      EXPECT_EQ(f.where.kind, nav::LocateKind::kOnVertex);
      cv::Mat diff;
      cv::absdiff(f.rgb,
                  cap.by_camera[static_cast<std::size_t>(c)][static_cast<std::size_t>(k)](f.crop),
                  diff);
      double worst = 0;
      cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
      EXPECT_LE(worst, 1.0) << "camera " << c << " frame " << k;
      EXPECT_EQ(f.hole_fraction, 0.0);
    }
}

// A textured square moving 6 pixels a frame to the right over a still background.
cv::Mat SquareAt(const cv::Mat& background, const cv::Mat& square, int x, int y) {
  cv::Mat f = background.clone();
  square.copyTo(f(cv::Rect(x, y, square.cols, square.rows)));
  return f;
}

TEST(SpacetimeRender, BetweenFramesTheSquareIsHalfWay) {
  const cv::Mat bg = testing::TexturedFrame(kW, kH, 21);
  cv::Mat sq = testing::TexturedFrame(20, 20, 22);
  sq = 255 - sq;  // unlike the background
  std::vector<cv::Mat> f0;
  for (int k = 0; k < 3; ++k) f0.push_back(SquareAt(bg, sq, 20 + 6 * k, 22));
  const Capture cap({f0, f0});
  const NavPoint p = cap.At(0, 0.5);  // cam_00, half way from frame 0 to frame 1
  const SpacetimeFrame st = cap.Render(p, Method::kSpacetime);
  const SpacetimeFrame xf = cap.Render(p, Method::kCrossFade);
  EXPECT_NEAR(st.where.weightOf(cap.space->id_of(0, 0)), 0.5, 1e-12);
  EXPECT_NEAR(st.where.weightOf(cap.space->id_of(0, 1)), 0.5, 1e-12);
  const cv::Mat truth = SquareAt(bg, sq, 23, 22);
  const double p_st = Psnr(st, truth), p_xf = Psnr(xf, truth);
  EXPECT_GT(p_st, 25.0);
  EXPECT_GT(p_st, p_xf + 5) << "cross-fade " << p_xf;
  // The square's middle is the square's, not a blend with the background.
  const cv::Rect inner(23 + 5 - st.crop.x, 22 + 5 - st.crop.y, 10, 10);
  EXPECT_GT(cv::PSNR(st.rgb(inner), truth(cv::Rect(28, 27, 10, 10))), 25.0);
}

TEST(SpacetimeRender, TexturelessFramesGiveTheConstant) {
  const cv::Mat flat(kH, kW, CV_8UC3, cv::Scalar(128, 90, 200));
  const Capture cap({std::vector<cv::Mat>(3, flat), std::vector<cv::Mat>(3, flat)});
  for (const NavPoint& p : {cap.At(0.5, 1), cap.At(0.3, 0.4), cap.At(1, 2)}) {
    const SpacetimeFrame f = cap.Render(p, Method::kSpacetime);
    ASSERT_FALSE(f.rgb.empty());
    cv::Mat diff;
    cv::absdiff(f.rgb, cv::Scalar(128, 90, 200), diff);
    double worst = 0;
    cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
    EXPECT_LE(worst, 1.0);
    EXPECT_EQ(f.hole_fraction, 0.0);
  }
  Result<ColourCorrection> cc = EstimateColourCorrection(*cap.space, cap.Source(), *cap.fields);
  ASSERT_TRUE(cc.ok()) << cc.status().ToString();
  for (const ColourModel& m : cc->cameras)
    for (int ch = 0; ch < 3; ++ch) {
      EXPECT_TRUE(std::isfinite(m.gain[static_cast<std::size_t>(ch)]));
      EXPECT_TRUE(std::isfinite(m.offset[static_cast<std::size_t>(ch)]));
    }
}

TEST(SpacetimeRender, OutsideTheHullIsClampedNotRefused) {
  const cv::Mat wide = testing::TexturedFrame(kW + 24, kH, 13);
  const std::vector<cv::Mat> f0(2, testing::Window(wide, 12, kW, kH)),
      f1(2, testing::Window(wide, 18, kW, kH));
  const Capture cap({f0, f1});
  const SpacetimeFrame f = cap.Render({cap.At(0, 0).u, 0, -1.0}, Method::kSpacetime);
  ASSERT_FALSE(f.rgb.empty());
  EXPECT_TRUE(f.where.clamped);
  const SpacetimeRenderer r(*cap.space, cap.Source(), nullptr, nullptr);
  Result<SpacetimeFrame> nofields = r.Render(cap.At(0.5, 0.5), SpacetimeRenderOptions{});
  ASSERT_FALSE(nofields.ok());
  EXPECT_EQ(nofields.status().code(), StatusCode::kFailedPrecondition);
  SpacetimeRenderOptions xo;
  xo.method = Method::kCrossFade;
  EXPECT_TRUE(r.Render(cap.At(0.5, 0.5), xo).ok());  // the baselines need no fields
}

// Blocks of flat colour (with a little texture for the flow): what colour matches need.
cv::Mat BlockFrame(int width, int height, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> level(40, 200);
  std::normal_distribution<double> n(0, 1.0);
  cv::Mat f(height, width, CV_8UC3);
  const int b = 12;
  std::vector<cv::Vec3b> colours;
  for (int k = 0; k < (width / b + 1) * (height / b + 1); ++k)
    colours.push_back(cv::Vec3b(static_cast<std::uint8_t>(level(rng)),
                                static_cast<std::uint8_t>(level(rng)),
                                static_cast<std::uint8_t>(level(rng))));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const cv::Vec3b c = colours[static_cast<std::size_t>((y / b) * (width / b + 1) + x / b)];
      for (int ch = 0; ch < 3; ++ch)
        f.at<cv::Vec3b>(y, x)[ch] = cv::saturate_cast<std::uint8_t>(c[ch] + n(rng));
    }
  return f;
}

cv::Mat GainOffset(const cv::Mat& in, const cv::Vec3d& gain, const cv::Vec3d& offset) {
  cv::Mat out(in.size(), CV_8UC3);
  for (int y = 0; y < in.rows; ++y)
    for (int x = 0; x < in.cols; ++x)
      for (int ch = 0; ch < 3; ++ch)
        out.at<cv::Vec3b>(y, x)[ch] =
            cv::saturate_cast<std::uint8_t>(gain[ch] * in.at<cv::Vec3b>(y, x)[ch] + offset[ch]);
  return out;
}

TEST(SpacetimeRender, ColourCorrectionRecoversGainAndOffset) {
  const cv::Vec3d gain(1.15, 0.9, 1.05), offset(6, -4, 10);
  std::vector<cv::Mat> f0, f1;
  for (int k = 0; k < 3; ++k) {
    f0.push_back(BlockFrame(kW, kH, 31 + static_cast<std::uint32_t>(k)));
    f1.push_back(GainOffset(f0.back(), gain, offset));
  }
  const Capture cap({f0, f1});
  Result<ColourCorrection> cc = EstimateColourCorrection(*cap.space, cap.Source(), *cap.fields);
  ASSERT_TRUE(cc.ok()) << cc.status().ToString();
  ASSERT_EQ(cc->cameras.size(), 2u);
  EXPECT_EQ(cc->pairs, 1);
  for (int ch = 0; ch < 3; ++ch) {
    const std::size_t c = static_cast<std::size_t>(ch);
    EXPECT_NEAR(cc->cameras[0].gain[c], 1.0, 1e-6);
    EXPECT_NEAR(cc->cameras[0].offset[c], 0.0, 1e-3);
    // Camera 1 mapped to the reference's colours: v0 = (v1 - offset) / gain.
    EXPECT_NEAR(cc->cameras[1].gain[c], 1 / gain[ch], 0.01) << "channel " << ch;
    EXPECT_NEAR(cc->cameras[1].offset[c], -offset[ch] / gain[ch], 1.5) << "channel " << ch;
  }
  EXPECT_GT(cc->inlier_rate, 0.8);
  EXPECT_LT(cc->diff_after, cc->diff_before);
  EXPECT_NE(cc->ToString().find("camera  1"), std::string::npos) << cc->ToString();
  // Rendered at cam_01 with the correction: the reference's colours.
  const SpacetimeFrame corrected = cap.Render(cap.At(1, 1), Method::kSpacetime, &*cc);
  const SpacetimeFrame raw = cap.Render(cap.At(1, 1), Method::kSpacetime, nullptr);
  EXPECT_GT(Psnr(corrected, f0[1]), 40.0);
  EXPECT_LT(Psnr(raw, f0[1]), 30.0);
}

// A near textured square in front of a far background, seen by cam_00 and by cam_01 to its
// right: the background moves 2 pixels left, the square 10. At the midpoint the square must
// stay whole and in front (moved 5 pixels), its leading edge not overwritten by background.
// (DIS smooths the field across the square's outline and the forward-backward check marks the
// covered background unreliable, so both collision rules pass here.)
struct Parallax {
  cv::Mat bg_wide, square;
  cv::Mat View(double shift) const {  // cam_00 at 0, cam_01 at 1
    const int bx = static_cast<int>(std::lround(12 + 2 * shift));
    cv::Mat f = testing::Window(bg_wide, bx, kW, kH);
    square.copyTo(
        f(cv::Rect(static_cast<int>(std::lround(44 - 10 * shift)), 20, square.cols, square.rows)));
    return f;
  }
};

double LeadingEdgePsnr(const SpacetimeFrame& f, const cv::Mat& truth) {
  // The square's left part at the midpoint (x 39..47): where the moving square covers the
  // background, and where a wrong depth order lets the background win.
  const cv::Rect r(39, 20, 8, 24);
  return cv::PSNR(f.rgb(r - f.crop.tl()), truth(r));
}

TEST(SpacetimeRender, ANearSquareStaysWholeInFront) {
  Parallax px{testing::TexturedFrame(kW + 24, kH, 41), 255 - testing::TexturedFrame(24, 24, 42)};
  const Capture cap({std::vector<cv::Mat>(3, px.View(0)), std::vector<cv::Mat>(3, px.View(1))});
  const cv::Mat truth = px.View(0.5);
  const SpacetimeFrame xf = cap.Render(cap.At(0.5, 1), Method::kCrossFade);
  for (const CollisionRule rule : {CollisionRule::kDisparity, CollisionRule::kFastest}) {
    const SpacetimeFrame f = cap.Render(cap.At(0.5, 1), Method::kSpacetime, nullptr, rule);
    EXPECT_GT(Psnr(f, truth), 26.0) << static_cast<int>(rule);
    EXPECT_GT(Psnr(f, truth), Psnr(xf, truth) + 4) << static_cast<int>(rule);
    EXPECT_GT(LeadingEdgePsnr(f, truth), 30.0) << static_cast<int>(rule);
  }
}

TEST(SpacetimeRender, FlowOptionsAreValidated) {
  FlowOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.preset = "slow";
  EXPECT_NE(o.Validate().message().find("slow"), std::string::npos);
  o = {};
  o.scale = 1.5;
  EXPECT_EQ(o.Validate().code(), StatusCode::kInvalidArgument);
  o = {};
  o.fb_tolerance = 0;
  EXPECT_EQ(o.Validate().code(), StatusCode::kInvalidArgument);
  EXPECT_STREQ(MethodName(Method::kSpacetime), "spacetime tetrahedra");
  EXPECT_STREQ(MethodName(Method::kCrossFade), "cross-fade");
  EXPECT_STREQ(MethodName(Method::kNearest), "nearest frame");
}

}  // namespace
}  // namespace soi::spacetime
