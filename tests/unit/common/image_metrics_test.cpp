#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <random>

#include "image_ssim_reference.hpp"
#include "image_test_patterns.hpp"
#include "soi/common/image/metrics.hpp"

namespace soi::image {
namespace {

using testing::ReferenceSsim;
using testing::TexturedImage;

std::vector<double> Samples(const Image& img, int channel = 0) {
  std::vector<double> out;
  for (int y = 0; y < img.height(); ++y) {
    for (int x = 0; x < img.width(); ++x) {
      out.push_back(img.row(y)[x * img.channels() + channel]);
    }
  }
  return out;
}

// `src` plus seeded Gaussian noise of `sigma`, clamped to 0..255.
Image Noisy(const Image& src, double sigma, std::uint32_t seed) {
  Image out = src;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, sigma);
  for (int y = 0; y < out.height(); ++y) {
    for (int x = 0; x < out.width() * out.channels(); ++x) {
      out.row(y)[x] = static_cast<std::uint8_t>(std::clamp(out.row(y)[x] + n(rng), 0.0, 255.0));
    }
  }
  return out;
}

TEST(PsnrTest, ConstantOffsetMatchesHandComputation) {
  // a in 10..245 so a + 5 never clips: MSE = 25, PSNR = 10 log10(255^2 / 25) = 20 log10(51).
  Image a(40, 30, PixelFormat::kGray8);
  for (int y = 0; y < 30; ++y) {
    for (int x = 0; x < 40; ++x)
      a.row(y)[x] = static_cast<std::uint8_t>(10 + (x * 7 + y * 3) % 236);
  }
  Image b = a;
  for (int y = 0; y < 30; ++y) {
    for (int x = 0; x < 40; ++x) b.row(y)[x] = static_cast<std::uint8_t>(b.row(y)[x] + 5);
  }
  auto p = ComputePsnr(a, b);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_DOUBLE_EQ(p->mse, 25.0);
  EXPECT_NEAR(p->psnr, 34.151403521, 1e-8);
  EXPECT_EQ(p->pixels, 1200);
  EXPECT_EQ(p->channels, 1);
}

TEST(PsnrTest, PerChannelAndOverall) {
  Image a(8, 8, PixelFormat::kRgb8);
  a.Fill(100);
  Image b(8, 8, PixelFormat::kRgb8);
  b.AsMat().setTo(cv::Scalar(101, 98, 103));  // offsets 1, 2, 3
  auto p = ComputePsnr(a, b);
  ASSERT_TRUE(p.ok());
  EXPECT_DOUBLE_EQ(p->channel_mse[0], 1.0);
  EXPECT_DOUBLE_EQ(p->channel_mse[1], 4.0);
  EXPECT_DOUBLE_EQ(p->channel_mse[2], 9.0);
  EXPECT_DOUBLE_EQ(p->mse, 14.0 / 3.0);
  EXPECT_NEAR(p->channel_psnr[0], 20 * std::log10(255.0), 1e-9);
  EXPECT_NEAR(p->psnr, 10 * std::log10(255.0 * 255.0 * 3.0 / 14.0), 1e-9);
}

TEST(PsnrTest, IdenticalImagesGiveInfinity) {
  const Image a = TexturedImage(20, 20, PixelFormat::kRgb8, 1);
  auto p = ComputePsnr(a, a);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->psnr, std::numeric_limits<double>::infinity());
  EXPECT_EQ(p->mse, 0.0);
}

TEST(PsnrTest, MaskExcludesInvalidPixels) {
  const Image a = TexturedImage(32, 32, PixelFormat::kGray8, 2);
  Image b = a;
  Image mask(32, 32, PixelFormat::kGray8);
  cv::circle(mask.AsMat(), {16, 16}, 12, cv::Scalar(255), cv::FILLED);
  // Damage only outside the circle.
  for (int y = 0; y < 32; ++y) b.row(y)[0] = static_cast<std::uint8_t>(b.row(y)[0] ^ 0xFF);
  auto masked = ComputePsnr(a, b, {.mask = mask});
  ASSERT_TRUE(masked.ok()) << masked.status().ToString();
  EXPECT_EQ(masked->psnr, std::numeric_limits<double>::infinity());
  EXPECT_EQ(masked->pixels, cv::countNonZero(mask.AsMat()));
  auto unmasked = ComputePsnr(a, b);
  ASSERT_TRUE(unmasked.ok());
  EXPECT_LT(unmasked->psnr, 40.0);

  Image none(32, 32, PixelFormat::kGray8);
  EXPECT_FALSE(ComputePsnr(a, b, {.mask = none}).ok());
}

TEST(PsnrTest, FloatImagesUsePeakOne) {
  Image a(10, 10, PixelFormat::kGray32F);
  a.Fill(0.5);
  Image b(10, 10, PixelFormat::kGray32F);
  b.Fill(0.6);
  auto p = ComputePsnr(a, b);
  ASSERT_TRUE(p.ok());
  EXPECT_NEAR(p->psnr, 20.0, 1e-5);  // 10 log10(1 / 0.01)
  auto p255 = ComputePsnr(a, b, {.peak = 255.0});
  ASSERT_TRUE(p255.ok());
  EXPECT_NEAR(p255->psnr, 20.0 + 20 * std::log10(255.0), 1e-5);
}

TEST(PsnrTest, MismatchedInputsAreRejectedByName) {
  const Image a(10, 10, PixelFormat::kGray8);
  const Image b(10, 11, PixelFormat::kGray8);
  auto p = ComputePsnr(a, b);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find("10x11"), std::string::npos);
  const Image c(10, 10, PixelFormat::kRgb8);
  EXPECT_FALSE(ComputePsnr(a, c).ok());
  const Image small_mask(5, 5, PixelFormat::kGray8);
  auto m = ComputePsnr(a, a, {.mask = small_mask});
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("mask"), std::string::npos);
}

TEST(SsimTest, MatchesDirectPerWindowReference) {
  const Image a = TexturedImage(48, 40, PixelFormat::kGray8, 5);
  for (double sigma : {2.0, 10.0, 40.0}) {
    const Image b = Noisy(a, sigma, 6);
    auto s = ComputeSsim(a, b);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    long windows = 0;
    const double ref = ReferenceSsim(Samples(a), Samples(b), 48, 40, 255.0, {}, &windows);
    EXPECT_NEAR(s->ssim, ref, 1e-5) << "noise sigma " << sigma;
    EXPECT_EQ(s->windows, windows);
    EXPECT_EQ(s->windows, 38 * 30);
  }
}

TEST(SsimTest, IdentitySymmetryAndBounds) {
  const Image a = TexturedImage(64, 64, PixelFormat::kGray8, 7);
  const Image b = Noisy(a, 20.0, 8);
  auto aa = ComputeSsim(a, a);
  ASSERT_TRUE(aa.ok());
  EXPECT_NEAR(aa->ssim, 1.0, 1e-6);
  auto ab = ComputeSsim(a, b);
  auto ba = ComputeSsim(b, a);
  ASSERT_TRUE(ab.ok() && ba.ok());
  EXPECT_NEAR(ab->ssim, ba->ssim, 1e-9);
  EXPECT_LT(ab->ssim, 0.95);
  EXPECT_GT(ab->ssim, 0.0);
  // The negative of a high-contrast texture has the opposite structure: SSIM near -1 (the
  // luminance term stays near 1 as both means are near mid-grey), still within [-1, 1].
  Image texture(64, 64, PixelFormat::kGray8);
  cv::RNG rng(77);
  rng.fill(texture.AsMat(), cv::RNG::UNIFORM, 0, 256);
  Image inverted = texture;
  cv::bitwise_not(texture.AsMat(), inverted.AsMat());
  auto inv = ComputeSsim(texture, inverted);
  ASSERT_TRUE(inv.ok());
  EXPECT_LT(inv->ssim, -0.9);
  EXPECT_GE(inv->ssim, -1.0);
}

TEST(SsimTest, ConstantImagesMatchClosedForm) {
  // sigma_x = sigma_y = 0: SSIM = (2ab + C1) / (a^2 + b^2 + C1).
  Image a(20, 20, PixelFormat::kGray8);
  a.Fill(100);
  Image b(20, 20, PixelFormat::kGray8);
  b.Fill(150);
  auto s = ComputeSsim(a, b);
  ASSERT_TRUE(s.ok());
  const double c1 = (0.01 * 255) * (0.01 * 255);
  EXPECT_NEAR(s->ssim, (2 * 100.0 * 150.0 + c1) / (100.0 * 100 + 150.0 * 150 + c1), 1e-6);
}

TEST(SsimTest, LumaAndPerChannelOnRgb) {
  const Image a = TexturedImage(40, 36, PixelFormat::kRgb8, 9);
  const Image b = Noisy(a, 12.0, 10);
  auto per = ComputeSsim(a, b, {.channels = SsimChannels::kPerChannel});
  ASSERT_TRUE(per.ok()) << per.status().ToString();
  ASSERT_EQ(per->channels, 3);
  for (int c = 0; c < 3; ++c) {
    const double ref = ReferenceSsim(Samples(a, c), Samples(b, c), 40, 36, 255.0);
    EXPECT_NEAR(per->channel_ssim[c], ref, 1e-5) << "channel " << c;
  }
  EXPECT_NEAR(per->ssim, (per->channel_ssim[0] + per->channel_ssim[1] + per->channel_ssim[2]) / 3,
              1e-12);

  auto luma = ComputeSsim(a, b);
  ASSERT_TRUE(luma.ok());
  EXPECT_EQ(luma->channels, 1);
  auto to_luma = [](const Image& img) {
    std::vector<double> y;
    for (int r = 0; r < img.height(); ++r) {
      for (int x = 0; x < img.width(); ++x) {
        const std::uint8_t* p = img.row(r) + std::ptrdiff_t{3} * x;
        y.push_back(0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2]);
      }
    }
    return y;
  };
  EXPECT_NEAR(luma->ssim, ReferenceSsim(to_luma(a), to_luma(b), 40, 36, 255.0), 1e-5);
}

TEST(SsimTest, MaskCountsOnlyFullyValidWindows) {
  const Image a = TexturedImage(60, 60, PixelFormat::kGray8, 11);
  Image b = Noisy(a, 8.0, 12);
  Image mask(60, 60, PixelFormat::kGray8);
  cv::circle(mask.AsMat(), {30, 30}, 22, cv::Scalar(1), cv::FILLED);
  // Wreck everything outside the circle: it must not change the masked SSIM.
  for (int y = 0; y < 60; ++y) {
    for (int x = 0; x < 60; ++x) {
      if (mask.row(y)[x] == 0) b.row(y)[x] = static_cast<std::uint8_t>(255 - a.row(y)[x]);
    }
  }
  auto s = ComputeSsim(a, b, {.mask = mask});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  std::vector<std::uint8_t> valid;
  for (int y = 0; y < 60; ++y) {
    for (int x = 0; x < 60; ++x) valid.push_back(mask.row(y)[x]);
  }
  long windows = 0;
  const double ref = ReferenceSsim(Samples(a), Samples(b), 60, 60, 255.0, valid, &windows);
  EXPECT_EQ(s->windows, windows);
  EXPECT_NEAR(s->ssim, ref, 1e-5);
  auto unmasked = ComputeSsim(a, b);
  ASSERT_TRUE(unmasked.ok());
  EXPECT_LT(unmasked->ssim, s->ssim - 0.1);
}

TEST(SsimTest, RejectsTooSmallImagesAndEmptyMasks) {
  const Image a(10, 30, PixelFormat::kGray8);
  auto s = ComputeSsim(a, a);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("11x11"), std::string::npos);
  const Image b(30, 30, PixelFormat::kGray8);
  Image thin(30, 30, PixelFormat::kGray8);
  cv::line(thin.AsMat(), {0, 15}, {29, 15}, cv::Scalar(255));
  auto m = ComputeSsim(b, b, {.mask = thin});
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("no 11x11 window"), std::string::npos);
  EXPECT_FALSE(ComputeSsim(b, b, {.window = 4}).ok());
}

}  // namespace
}  // namespace soi::image
