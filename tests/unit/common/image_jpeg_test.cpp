#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <random>

#include "image_test_patterns.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/common/image/metrics.hpp"

namespace soi::image {
namespace {

using testing::TexturedImage;

std::vector<std::uint8_t> MustEncode(const Image& img, const JpegEncodeOptions& o) {
  auto bytes = EncodeJpeg(img, o);
  EXPECT_TRUE(bytes.ok()) << bytes.status().ToString();
  return bytes.ok() ? std::move(bytes).value() : std::vector<std::uint8_t>{};
}

double Psnr(const Image& a, const Image& b) {
  auto p = ComputePsnr(a, b);
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return p.ok() ? p->psnr : 0.0;
}

int MaxAbsDiff(const Image& a, const Image& b) {
  return static_cast<int>(cv::norm(a.AsMat(), b.AsMat(), cv::NORM_INF));
}

TEST(JpegTest, RgbRoundTripAtQ90StaysAbovePsnrFloor) {
  const Image src = TexturedImage(256, 192, PixelFormat::kRgb8, 11);
  const auto bytes = MustEncode(src, {.quality = 90});
  auto back = DecodeJpeg(bytes);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->format(), PixelFormat::kRgb8);
  EXPECT_EQ(back->width(), 256);
  EXPECT_EQ(back->height(), 192);
  const double psnr = Psnr(src, *back);
  EXPECT_GT(psnr, 34.0);
  EXPECT_LT(psnr, 60.0);  // it is lossy: a decoder returning the input would be suspicious
  // Not a copy of the input and much smaller than raw.
  EXPECT_LT(bytes.size(), 256u * 192u * 3u / 3u);
}

TEST(JpegTest, Q100With444IsNearLossless) {
  const Image src = TexturedImage(128, 96, PixelFormat::kRgb8, 12);
  const auto bytes = MustEncode(src, {.quality = 100, .subsampling = ChromaSubsampling::k444});
  auto back = DecodeJpeg(bytes);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_GT(Psnr(src, *back), 48.0);
  EXPECT_LE(MaxAbsDiff(src, *back), 6);
  // 4:2:0 at the same quality loses visibly more on the coloured edges.
  const auto sub = MustEncode(src, {.quality = 100, .subsampling = ChromaSubsampling::k420});
  auto back420 = DecodeJpeg(sub);
  ASSERT_TRUE(back420.ok());
  EXPECT_LT(Psnr(src, *back420), Psnr(src, *back));
}

TEST(JpegTest, GrayRoundTripStaysGray) {
  const Image src = TexturedImage(100, 60, PixelFormat::kGray8, 13);
  const auto bytes = MustEncode(src, {.quality = 90});
  auto header = ProbeJpeg(bytes);
  ASSERT_TRUE(header.ok()) << header.status().ToString();
  EXPECT_EQ(header->subsampling, ChromaSubsampling::kGray);
  EXPECT_EQ(header->components, 1);
  EXPECT_EQ(header->native_format, PixelFormat::kGray8);
  auto back = DecodeJpeg(bytes);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->format(), PixelFormat::kGray8);
  EXPECT_GT(Psnr(src, *back), 33.0);
}

TEST(JpegTest, HeaderProbeReportsSizeAndSubsampling) {
  const Image src = TexturedImage(72, 40, PixelFormat::kRgb8, 14);
  for (ChromaSubsampling s :
       {ChromaSubsampling::k444, ChromaSubsampling::k422, ChromaSubsampling::k420}) {
    const auto bytes = MustEncode(src, {.quality = 75, .subsampling = s});
    auto header = ProbeJpeg(bytes);
    ASSERT_TRUE(header.ok()) << header.status().ToString();
    EXPECT_EQ(header->width, 72);
    EXPECT_EQ(header->height, 40);
    EXPECT_EQ(header->subsampling, s) << ChromaSubsamplingName(s);
    EXPECT_EQ(header->components, 3);
  }
}

TEST(JpegTest, ConvertsOnDecodeWhenAsked) {
  const Image src = TexturedImage(64, 64, PixelFormat::kRgb8, 15);
  const auto bytes = MustEncode(src, {.quality = 95});
  JpegDecodeOptions o;
  o.output = JpegDecodeOptions::Output::kGray8;
  auto gray = DecodeJpeg(bytes, o);
  ASSERT_TRUE(gray.ok());
  EXPECT_EQ(gray->format(), PixelFormat::kGray8);
  const Image gray_src = TexturedImage(64, 64, PixelFormat::kGray8, 15);
  EXPECT_GT(Psnr(gray_src, *gray), 30.0);
}

TEST(JpegTest, HandlesAreReusedAcrossSizesAndFormats) {
  auto encoder = JpegEncoder::Create();
  auto decoder = JpegDecoder::Create();
  ASSERT_TRUE(encoder.ok() && decoder.ok());
  Image decoded;
  const int sizes[][2] = {{64, 48}, {640, 480}, {33, 17}, {640, 480}, {1, 1}};
  std::size_t capacity_after_large = 0;
  for (int i = 0; i < 5; ++i) {
    const PixelFormat f = i % 2 == 0 ? PixelFormat::kRgb8 : PixelFormat::kGray8;
    const Image src = TexturedImage(sizes[i][0], sizes[i][1], f, 20 + i);
    auto bytes = encoder->Encode(src, {.quality = 92});
    ASSERT_TRUE(bytes.ok()) << bytes.status().ToString();
    if (i == 1) capacity_after_large = encoder->buffer_capacity();
    // Encoding a smaller frame keeps the buffer.
    if (i > 1) {
      EXPECT_EQ(encoder->buffer_capacity(), capacity_after_large);
    }
    ASSERT_TRUE(decoder->Decode(*bytes, &decoded).ok());
    EXPECT_EQ(decoded.width(), sizes[i][0]);
    EXPECT_EQ(decoded.height(), sizes[i][1]);
    EXPECT_EQ(decoded.format(), f);
    EXPECT_GT(Psnr(src, decoded), 30.0) << "frame " << i;
  }
}

TEST(JpegTest, DecodingSameSizeFramesReusesTheImageBuffer) {
  auto encoder = JpegEncoder::Create();
  auto decoder = JpegDecoder::Create();
  ASSERT_TRUE(encoder.ok() && decoder.ok());
  Image out;
  const std::uint8_t* buffer = nullptr;
  for (int i = 0; i < 3; ++i) {
    const Image src = TexturedImage(96, 64, PixelFormat::kRgb8, 40 + i);
    std::vector<std::uint8_t> bytes;
    ASSERT_TRUE(encoder->EncodeTo(src, {.quality = 90}, &bytes).ok());
    ASSERT_TRUE(decoder->Decode(bytes, &out).ok());
    if (i == 0) {
      buffer = out.data();
    }
    EXPECT_EQ(out.data(), buffer);
    EXPECT_GT(Psnr(src, out), 30.0);
  }
}

TEST(JpegTest, DecodesIntoCallerPixelsWithPaddedStride) {
  const Image src = TexturedImage(50, 30, PixelFormat::kRgb8, 16);
  const auto bytes = MustEncode(src, {.quality = 90});
  cv::Mat canvas(40, 80, CV_8UC3, cv::Scalar(7, 7, 7));
  cv::Mat roi = canvas(cv::Rect(10, 5, 50, 30));
  auto view = MutableViewOfMat(roi);
  ASSERT_TRUE(view.ok());
  auto decoder = JpegDecoder::Create();
  ASSERT_TRUE(decoder.ok());
  ASSERT_TRUE(decoder->DecodeInto(bytes, *view).ok());
  auto copy = Image::FromMat(roi);
  ASSERT_TRUE(copy.ok());
  EXPECT_GT(Psnr(src, *copy), 31.0);
  // Pixels around the rectangle are untouched.
  EXPECT_EQ(canvas.at<cv::Vec3b>(0, 0), cv::Vec3b(7, 7, 7));
  EXPECT_EQ(canvas.at<cv::Vec3b>(35, 61), cv::Vec3b(7, 7, 7));

  cv::Mat small(10, 10, CV_8UC3);
  auto small_view = MutableViewOfMat(small);
  ASSERT_TRUE(small_view.ok());
  Status s = decoder->DecodeInto(bytes, *small_view);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("10x10"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("50x30"), std::string::npos) << s.message();
}

TEST(JpegTest, RejectsBadOptionsAndFormats) {
  const Image src = TexturedImage(16, 16, PixelFormat::kRgb8, 17);
  auto q0 = EncodeJpeg(src, {.quality = 0});
  ASSERT_FALSE(q0.ok());
  EXPECT_NE(q0.status().message().find("quality"), std::string::npos);
  const Image f(16, 16, PixelFormat::kRgb32F);
  auto fl = EncodeJpeg(f);
  ASSERT_FALSE(fl.ok());
  EXPECT_EQ(fl.status().code(), StatusCode::kUnsupported);
  auto empty = EncodeJpeg(Image());
  EXPECT_FALSE(empty.ok());
}

TEST(JpegTest, NonJpegAndEmptyInputAreParseErrors) {
  auto empty = DecodeJpeg({});
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), StatusCode::kParseError);
  const std::vector<std::uint8_t> text = {'h', 'e', 'l', 'l', 'o'};
  auto bad = DecodeJpeg(text);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("SOI"), std::string::npos) << bad.status().message();
}

TEST(JpegTest, TruncatedJpegIsCorruptInStrictModeAndPartialOtherwise) {
  const Image src = TexturedImage(128, 128, PixelFormat::kRgb8, 18);
  const auto bytes = MustEncode(src, {.quality = 90});
  auto decoder = JpegDecoder::Create();
  ASSERT_TRUE(decoder.ok());
  const std::span<const std::uint8_t> half(bytes.data(), bytes.size() / 2);
  Image out;
  Status strict = decoder->Decode(half, &out);
  ASSERT_FALSE(strict.ok());
  EXPECT_EQ(strict.code(), StatusCode::kCorrupt);
  EXPECT_NE(strict.message().find("128x128"), std::string::npos) << strict.message();
  EXPECT_GT(strict.message().size(), 30u) << strict.message();  // carries libjpeg's words

  JpegDecodeOptions lenient;
  lenient.strict = false;
  ASSERT_TRUE(decoder->Decode(half, &out, lenient).ok());
  EXPECT_EQ(out.width(), 128);

  // The handle recovers: the full file decodes right after the failures.
  ASSERT_TRUE(decoder->Decode(bytes, &out).ok());
  EXPECT_GT(Psnr(src, out), 33.0);

  // Cut inside the header: a parse error, not a crash.
  auto head = DecodeJpeg(std::span<const std::uint8_t>(bytes.data(), 40));
  ASSERT_FALSE(head.ok());
}

TEST(JpegTest, RandomDamageNeverCrashes) {
  const Image src = TexturedImage(64, 64, PixelFormat::kRgb8, 19);
  const auto bytes = MustEncode(src, {.quality = 80});
  auto decoder = JpegDecoder::Create();
  ASSERT_TRUE(decoder.ok());
  std::mt19937 rng(1234);
  Image out;
  int failures = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<std::uint8_t> damaged = bytes;
    const int flips = 1 + static_cast<int>(rng() % 8);
    for (int k = 0; k < flips; ++k) damaged[rng() % damaged.size()] ^= 1u << (rng() % 8);
    if (!decoder->Decode(damaged, &out).ok()) ++failures;
  }
  EXPECT_GT(failures, 0);  // damage is noticed at least sometimes
  const Status after = decoder->Decode(bytes, &out);
  ASSERT_TRUE(after.ok()) << after.ToString();
}

TEST(JpegTest, PixelLimitStopsHugeHeadersBeforeAllocating) {
  const Image src = TexturedImage(64, 64, PixelFormat::kGray8, 21);
  const auto bytes = MustEncode(src, {.quality = 80});
  JpegDecodeOptions o;
  o.max_pixels = 1000;
  auto r = DecodeJpeg(bytes, o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("max_pixels"), std::string::npos);
}

TEST(JpegTest, DecodesRealPhotographsFromPeerTestData) {
  const std::filesystem::path dir = std::filesystem::path(SOI_TEST_DATA_DIR) / "apriltag";
  ASSERT_TRUE(std::filesystem::is_directory(dir)) << dir;
  int decoded = 0;
  auto decoder = JpegDecoder::Create();
  ASSERT_TRUE(decoder.ok());
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".jpg") continue;
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                          std::istreambuf_iterator<char>());
    auto header = decoder->ReadHeader(bytes);
    ASSERT_TRUE(header.ok()) << entry.path() << ": " << header.status().ToString();
    auto img = decoder->Decode(bytes);
    ASSERT_TRUE(img.ok()) << entry.path() << ": " << img.status().ToString();
    EXPECT_EQ(img->width(), header->width);
    EXPECT_EQ(img->height(), header->height);
    ++decoded;
  }
  EXPECT_GT(decoded, 0);
}

}  // namespace
}  // namespace soi::image

namespace soi::image {
namespace {

TEST(JpegTest, SeedCorpusFilesAllDecode) {
  const std::filesystem::path corpus =
      std::filesystem::path(SOI_IMAGE_CORPUS_DIR) / "image_jpeg_fuzzer";
  auto decoder = JpegDecoder::Create();
  ASSERT_TRUE(decoder.ok());
  int count = 0;
  for (const auto& e : std::filesystem::directory_iterator(corpus)) {
    std::ifstream in(e.path(), std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                          std::istreambuf_iterator<char>());
    auto img = decoder->Decode(bytes);
    ASSERT_TRUE(img.ok()) << e.path() << ": " << img.status().ToString();
    ++count;
  }
  EXPECT_GE(count, 5);
}

}  // namespace
}  // namespace soi::image
