// Stability of PSNR and SSIM on extreme inputs: saturated and near-saturated images (where
// float32 variances E[x^2] - E[x]^2 lose most to cancellation), the smallest legal image, a
// single differing pixel in a large frame, and masks down to a single valid window.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <random>

#include "image_ssim_reference.hpp"
#include "soi/common/image/metrics.hpp"

namespace soi::image {
namespace {

std::vector<double> Samples(const Image& img) {
  std::vector<double> out;
  for (int y = 0; y < img.height(); ++y) {
    for (int x = 0; x < img.width(); ++x) out.push_back(img.row(y)[x]);
  }
  return out;
}

Image UniformNoise(int w, int h, int lo, int hi, std::uint32_t seed) {
  Image img(w, h, PixelFormat::kGray8);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> d(lo, hi);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) img.row(y)[x] = static_cast<std::uint8_t>(d(rng));
  }
  return img;
}

TEST(SsimStability, NearSaturatedImagesMatchDoubleReference) {
  // Bright and dark extremes with small variations: the variance is tiny next to the mean.
  const int ranges[][2] = {{250, 255}, {0, 4}, {126, 130}, {0, 255}};
  for (const auto& r : ranges) {
    const Image a = UniformNoise(40, 40, r[0], r[1], 1);
    const Image b = UniformNoise(40, 40, r[0], r[1], 2);
    auto s = ComputeSsim(a, b);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    const double ref = testing::ReferenceSsim(Samples(a), Samples(b), 40, 40, 255.0);
    EXPECT_NEAR(s->ssim, ref, 2e-5) << "range " << r[0] << ".." << r[1];
  }
}

TEST(SsimStability, BlackAgainstWhiteIsTheLuminanceFloor) {
  Image black(16, 16, PixelFormat::kGray8);
  Image white(16, 16, PixelFormat::kGray8);
  white.Fill(255);
  auto s = ComputeSsim(black, white);
  ASSERT_TRUE(s.ok());
  const double c1 = (0.01 * 255) * (0.01 * 255);
  EXPECT_NEAR(s->ssim, c1 / (255.0 * 255.0 + c1), 1e-7);
  auto same = ComputeSsim(white, white);
  ASSERT_TRUE(same.ok());
  EXPECT_NEAR(same->ssim, 1.0, 1e-7);
}

TEST(SsimStability, SmallestImageHasExactlyOneWindow) {
  const Image a = UniformNoise(11, 11, 0, 255, 3);
  const Image b = UniformNoise(11, 11, 0, 255, 4);
  auto s = ComputeSsim(a, b);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->windows, 1);
  EXPECT_NEAR(s->ssim, testing::ReferenceSsim(Samples(a), Samples(b), 11, 11, 255.0), 1e-5);
}

TEST(SsimStability, MaskWithOneValidWindow) {
  const Image a = UniformNoise(30, 30, 0, 255, 5);
  const Image b = UniformNoise(30, 30, 0, 255, 6);
  Image mask(30, 30, PixelFormat::kGray8);
  mask.AsMat()(cv::Rect(7, 9, 11, 11)).setTo(255);
  auto s = ComputeSsim(a, b, {.mask = mask});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->windows, 1);
  std::vector<std::uint8_t> valid;
  for (int y = 0; y < 30; ++y) {
    for (int x = 0; x < 30; ++x) valid.push_back(mask.row(y)[x]);
  }
  EXPECT_NEAR(s->ssim, testing::ReferenceSsim(Samples(a), Samples(b), 30, 30, 255.0, valid), 1e-5);
}

TEST(SsimStability, FloatImagesAgreeWithEightBitOnes) {
  // The same picture as 0..255 bytes and as 0..1 floats gives the same SSIM (C1, C2 scale with
  // the peak).
  const Image a = UniformNoise(32, 32, 20, 230, 7);
  const Image b = UniformNoise(32, 32, 20, 230, 8);
  Image fa(32, 32, PixelFormat::kGray32F);
  Image fb(32, 32, PixelFormat::kGray32F);
  a.AsMat().convertTo(fa.AsMat(), CV_32F, 1.0 / 255.0);
  b.AsMat().convertTo(fb.AsMat(), CV_32F, 1.0 / 255.0);
  auto s8 = ComputeSsim(a, b);
  auto sf = ComputeSsim(fa, fb);
  ASSERT_TRUE(s8.ok() && sf.ok());
  EXPECT_NEAR(s8->ssim, sf->ssim, 1e-5);
}

TEST(PsnrStability, OnePixelInAMegapixelFrame) {
  Image a(1024, 1024, PixelFormat::kGray8);
  Image b(1024, 1024, PixelFormat::kGray8);
  b.row(517)[300] = 1;
  auto p = ComputePsnr(a, b);
  ASSERT_TRUE(p.ok());
  // MSE = 1 / 2^20: PSNR = 10 log10(255^2 * 2^20).
  EXPECT_NEAR(p->psnr, 10.0 * std::log10(255.0 * 255.0 * 1048576.0), 1e-9);
  // And the largest error: every pixel off by 255 gives exactly 0 dB.
  Image w(64, 64, PixelFormat::kGray8);
  w.Fill(255);
  auto worst = ComputePsnr(Image(64, 64, PixelFormat::kGray8), w);
  ASSERT_TRUE(worst.ok());
  EXPECT_NEAR(worst->psnr, 0.0, 1e-12);
}

}  // namespace
}  // namespace soi::image
