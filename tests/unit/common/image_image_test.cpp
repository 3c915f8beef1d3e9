#include "soi/common/image/image.hpp"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <stdexcept>

#include "image_test_patterns.hpp"

namespace soi::image {
namespace {

TEST(ImageTest, ConstructsZeroedWithShape) {
  Image img(7, 5, PixelFormat::kRgb8);
  EXPECT_EQ(img.width(), 7);
  EXPECT_EQ(img.height(), 5);
  EXPECT_EQ(img.channels(), 3);
  EXPECT_GE(img.stride(), 21u);
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 21; ++x) EXPECT_EQ(img.row(y)[x], 0);
  }
  EXPECT_THROW(Image(-1, 3, PixelFormat::kGray8), std::invalid_argument);
  EXPECT_TRUE(Image().empty());
}

TEST(ImageTest, CopyIsDeepMoveTransfers) {
  Image a = testing::TexturedImage(16, 9, PixelFormat::kGray8, 1);
  Image b = a;
  EXPECT_NE(a.data(), b.data());
  EXPECT_TRUE(SameContent(a, b));
  b.row(3)[4] = static_cast<std::uint8_t>(a.row(3)[4] + 1);
  EXPECT_FALSE(SameContent(a, b));

  Image c = a.Clone();
  EXPECT_NE(c.data(), a.data());
  const std::uint8_t* buffer = c.data();
  Image d = std::move(c);
  EXPECT_EQ(d.data(), buffer);
  EXPECT_TRUE(c.empty());  // NOLINT(bugprone-use-after-move): documented moved-from state

  // Copy-assignment into a same-shaped image reuses its buffer.
  Image e(16, 9, PixelFormat::kGray8);
  const std::uint8_t* e_buffer = e.data();
  e = a;
  EXPECT_EQ(e.data(), e_buffer);
  EXPECT_TRUE(SameContent(e, a));
}

TEST(ImageTest, AsMatIsZeroCopyAndMatchesLayout) {
  Image img(10, 4, PixelFormat::kRgb32F);
  cv::Mat m = img.AsMat();
  EXPECT_EQ(m.type(), CV_32FC3);
  EXPECT_EQ(m.data, img.data());
  EXPECT_EQ(m.step[0], img.stride());
  m.at<cv::Vec3f>(2, 3) = cv::Vec3f(1.F, 2.F, 3.F);
  EXPECT_EQ(img.row_as<float>(2)[3 * 3 + 1], 2.F);
}

TEST(ImageTest, FromMatCopiesAdoptSharesBuffer) {
  cv::Mat m(6, 8, CV_8UC3, cv::Scalar(1, 2, 3));
  auto copied = Image::FromMat(m);
  ASSERT_TRUE(copied.ok()) << copied.status().ToString();
  EXPECT_NE(copied->data(), m.data);
  EXPECT_EQ(copied->format(), PixelFormat::kRgb8);
  EXPECT_EQ(copied->row(5)[3 * 7 + 2], 3);

  const std::uint8_t* buffer = m.data;
  auto adopted = Image::Adopt(std::move(m));
  ASSERT_TRUE(adopted.ok()) << adopted.status().ToString();
  EXPECT_EQ(adopted->data(), buffer);

  // A sub-matrix keeps its parent's stride.
  cv::Mat parent(20, 30, CV_8UC1, cv::Scalar(9));
  cv::Mat roi = parent(cv::Rect(5, 5, 10, 10));
  auto sub = Image::Adopt(std::move(roi));
  ASSERT_TRUE(sub.ok());
  EXPECT_EQ(sub->stride(), 30u);
  EXPECT_EQ(sub->width(), 10);
}

TEST(ImageTest, AdoptRefusesForeignMemoryAndBadTypes) {
  std::uint8_t pixels[12] = {};
  cv::Mat foreign(3, 4, CV_8UC1, pixels);
  auto adopted = Image::Adopt(std::move(foreign));
  ASSERT_FALSE(adopted.ok());
  EXPECT_NE(adopted.status().message().find("does not own"), std::string::npos);

  cv::Mat wrong(3, 4, CV_16UC1);
  auto r = Image::FromMat(wrong);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kUnsupported);
  EXPECT_NE(r.status().message().find("CV_16UC1"), std::string::npos);
}

TEST(ImageTest, ResetKeepsBufferWhenShapeMatches) {
  Image img(32, 16, PixelFormat::kRgb8);
  const std::uint8_t* buffer = img.data();
  ASSERT_TRUE(img.Reset(32, 16, PixelFormat::kRgb8).ok());
  EXPECT_EQ(img.data(), buffer);
  ASSERT_TRUE(img.Reset(8, 8, PixelFormat::kGray8).ok());
  EXPECT_EQ(img.width(), 8);
  EXPECT_EQ(img.format(), PixelFormat::kGray8);
  EXPECT_FALSE(img.Reset(-2, 8, PixelFormat::kGray8).ok());
}

TEST(ImageTest, ViewsValidateAndRoundTrip) {
  Image img = testing::TexturedImage(12, 12, PixelFormat::kRgb8, 2);
  ConstImageView v = img;
  EXPECT_TRUE(v.Validate("test").ok());
  ConstImageView bad = v;
  bad.stride = 10;
  Status s = bad.Validate("frame 7");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("frame 7"), std::string::npos);
  EXPECT_NE(s.message().find("stride 10"), std::string::npos);

  auto copy = Image::FromView(v);
  ASSERT_TRUE(copy.ok());
  EXPECT_TRUE(SameContent(*copy, img));
  cv::Mat m = img.AsMat();
  auto mv = ViewOfMat(m);
  ASSERT_TRUE(mv.ok());
  EXPECT_EQ(mv->data, img.data());
}

TEST(ImageTest, FillSetsEveryChannel) {
  Image img(5, 3, PixelFormat::kGray32F);
  img.Fill(0.25);
  for (int y = 0; y < 3; ++y) {
    for (int x = 0; x < 5; ++x) EXPECT_EQ(img.row_as<float>(y)[x], 0.25F);
  }
}

}  // namespace
}  // namespace soi::image
