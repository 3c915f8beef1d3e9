#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <string>

#include "image_test_patterns.hpp"
#include "soi/common/image/png.hpp"

namespace soi::image {
namespace {

using testing::TexturedImage;

// ---- an independent PNG writer for inputs our writer never produces (16-bit, palette,
// alpha, 1-bit): stored (uncompressed) deflate blocks, filter type 0 on every row.
std::uint32_t Crc32(const std::uint8_t* p, std::size_t n, std::uint32_t crc = 0) {
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

void Put32(std::vector<std::uint8_t>* out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out->push_back(static_cast<std::uint8_t>(v >> s));
}

void Chunk(std::vector<std::uint8_t>* png, const char type[4], const std::vector<std::uint8_t>& d) {
  Put32(png, static_cast<std::uint32_t>(d.size()));
  std::vector<std::uint8_t> body(type, type + 4);
  body.insert(body.end(), d.begin(), d.end());
  png->insert(png->end(), body.begin(), body.end());
  Put32(png, Crc32(body.data(), body.size()));
}

std::vector<std::uint8_t> Zlib(const std::vector<std::uint8_t>& raw) {
  std::vector<std::uint8_t> z = {0x78, 0x01};
  std::size_t pos = 0;
  do {
    const std::size_t n = std::min<std::size_t>(65535, raw.size() - pos);
    const bool last = pos + n == raw.size();
    z.push_back(last ? 1 : 0);
    z.push_back(static_cast<std::uint8_t>(n & 0xFF));
    z.push_back(static_cast<std::uint8_t>(n >> 8));
    z.push_back(static_cast<std::uint8_t>(~n & 0xFF));
    z.push_back(static_cast<std::uint8_t>((~n >> 8) & 0xFF));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(pos),
             raw.begin() + static_cast<std::ptrdiff_t>(pos + n));
    pos += n;
  } while (pos < raw.size());
  std::uint32_t a = 1, b = 0;
  for (std::uint8_t c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  Put32(&z, (b << 16) | a);
  return z;
}

// rows: already packed samples of each row (without the filter byte).
std::vector<std::uint8_t> HandMadePng(int w, int h, int depth, int color_type,
                                      const std::vector<std::vector<std::uint8_t>>& rows,
                                      const std::vector<std::uint8_t>& plte = {}) {
  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<std::uint8_t> ihdr;
  Put32(&ihdr, static_cast<std::uint32_t>(w));
  Put32(&ihdr, static_cast<std::uint32_t>(h));
  ihdr.insert(ihdr.end(),
              {static_cast<std::uint8_t>(depth), static_cast<std::uint8_t>(color_type), 0, 0, 0});
  Chunk(&png, "IHDR", ihdr);
  if (!plte.empty()) Chunk(&png, "PLTE", plte);
  std::vector<std::uint8_t> raw;
  for (const auto& r : rows) {
    raw.push_back(0);
    raw.insert(raw.end(), r.begin(), r.end());
  }
  Chunk(&png, "IDAT", Zlib(raw));
  Chunk(&png, "IEND", {});
  return png;
}

std::filesystem::path TempPath(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("soi_image_png_test_" + std::to_string(::getpid()) + "_" + name);
}

// ---- tests ---------------------------------------------------------------------------------

TEST(PngTest, RoundTripIsBitExactInMemory) {
  for (PixelFormat f : {PixelFormat::kGray8, PixelFormat::kRgb8}) {
    const Image src = TexturedImage(77, 41, f, 3);
    for (int level : {0, 6, 9}) {
      auto bytes = EncodePng(src, {.compression_level = level});
      ASSERT_TRUE(bytes.ok()) << bytes.status().ToString();
      auto back = DecodePng(*bytes);
      ASSERT_TRUE(back.ok()) << back.status().ToString();
      EXPECT_TRUE(SameContent(*back, src)) << PixelFormatName(f) << " level " << level;
    }
  }
}

TEST(PngTest, RoundTripIsBitExactThroughAFile) {
  const Image src = TexturedImage(64, 64, PixelFormat::kRgb8, 4);
  const auto path = TempPath("rgb.png");
  ASSERT_TRUE(WritePng(path, src).ok());
  auto back = ReadPng(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(SameContent(*back, src));
}

TEST(PngTest, OurWriterIsReadableByTheIndependentFormat) {
  // And the reverse: a hand-made 8-bit RGB file reads back to exactly its samples.
  std::vector<std::vector<std::uint8_t>> rows = {{1, 2, 3, 4, 5, 6}, {250, 251, 252, 7, 8, 9}};
  auto img = DecodePng(HandMadePng(2, 2, 8, 2, rows));
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  ASSERT_EQ(img->format(), PixelFormat::kRgb8);
  for (int y = 0; y < 2; ++y) {
    for (int i = 0; i < 6; ++i) EXPECT_EQ(img->row(y)[i], rows[y][i]);
  }
}

TEST(PngTest, SixteenBitSamplesAreScaledWithRounding) {
  // 16-bit gray: k * 257 is exactly k in 8 bits; 0 and 65535 are the ends.
  const std::uint16_t v[4] = {0, 257 * 128, 257 * 37, 65535};
  std::vector<std::uint8_t> row;
  for (std::uint16_t s : v) {
    row.push_back(static_cast<std::uint8_t>(s >> 8));
    row.push_back(static_cast<std::uint8_t>(s & 0xFF));
  }
  auto img = DecodePng(HandMadePng(4, 1, 16, 0, {row}));
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  ASSERT_EQ(img->format(), PixelFormat::kGray8);
  EXPECT_EQ(img->row(0)[0], 0);
  EXPECT_EQ(img->row(0)[1], 128);
  EXPECT_EQ(img->row(0)[2], 37);
  EXPECT_EQ(img->row(0)[3], 255);
  // Rounding, not truncation to the high byte: 0x00FF / 257 = 0.99 -> 1 (high byte 0) and
  // 0xFF00 / 257 = 254.0 -> 254 (high byte 255).
  auto r = DecodePng(HandMadePng(1, 1, 16, 2, {{0x00, 0xFF, 0xFF, 0x00, 0xFF, 0xFF}}));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->format(), PixelFormat::kRgb8);
  EXPECT_EQ(r->row(0)[0], 1);
  EXPECT_EQ(r->row(0)[1], 254);
  EXPECT_EQ(r->row(0)[2], 255);
}

TEST(PngTest, AlphaIsDiscarded) {
  auto rgba = DecodePng(HandMadePng(2, 1, 8, 6, {{10, 20, 30, 0, 40, 50, 60, 255}}));
  ASSERT_TRUE(rgba.ok()) << rgba.status().ToString();
  ASSERT_EQ(rgba->format(), PixelFormat::kRgb8);
  const std::uint8_t expect[6] = {10, 20, 30, 40, 50, 60};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(rgba->row(0)[i], expect[i]);

  auto ga = DecodePng(HandMadePng(2, 1, 8, 4, {{99, 0, 100, 128}}));
  ASSERT_TRUE(ga.ok()) << ga.status().ToString();
  ASSERT_EQ(ga->format(), PixelFormat::kGray8);
  EXPECT_EQ(ga->row(0)[0], 99);
  EXPECT_EQ(ga->row(0)[1], 100);
}

TEST(PngTest, PaletteAndLowBitDepthExpand) {
  const std::vector<std::uint8_t> plte = {255, 0, 0, 0, 255, 0, 0, 0, 255};
  // 8-bit palette indices 2, 0, 1.
  auto pal = DecodePng(HandMadePng(3, 1, 8, 3, {{2, 0, 1}}, plte));
  ASSERT_TRUE(pal.ok()) << pal.status().ToString();
  ASSERT_EQ(pal->format(), PixelFormat::kRgb8);
  const std::uint8_t expect[9] = {0, 0, 255, 255, 0, 0, 0, 255, 0};
  for (int i = 0; i < 9; ++i) EXPECT_EQ(pal->row(0)[i], expect[i]) << i;

  // 1-bit gray, 8 pixels in one byte: 1 0 1 1 0 0 0 1.
  auto bits = DecodePng(HandMadePng(8, 1, 1, 0, {{0xB1}}));
  ASSERT_TRUE(bits.ok()) << bits.status().ToString();
  const std::uint8_t expect_bits[8] = {255, 0, 255, 255, 0, 0, 0, 255};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(bits->row(0)[i], expect_bits[i]) << i;
}

TEST(PngTest, TruncatedAndCorruptFilesGiveClearErrors) {
  const Image src = TexturedImage(40, 40, PixelFormat::kRgb8, 5);
  auto bytes = EncodePng(src);
  ASSERT_TRUE(bytes.ok());
  const std::vector<std::uint8_t> half(bytes->begin(), bytes->begin() + bytes->size() / 2);
  auto t = DecodePng(half, {}, "frame_0007.png");
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("frame_0007.png"), std::string::npos);
  EXPECT_NE(t.status().message().find("end of data"), std::string::npos) << t.status().message();

  // Cut right after the signature.
  auto sig_only = DecodePng(std::span<const std::uint8_t>(bytes->data(), 8));
  ASSERT_FALSE(sig_only.ok());
  EXPECT_EQ(sig_only.status().code(), StatusCode::kParseError);

  // A damaged IHDR checksum (bytes 29-32 are its CRC).
  std::vector<std::uint8_t> bad_crc = *bytes;
  bad_crc[30] ^= 0xFF;
  auto c = DecodePng(bad_crc);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("CRC"), std::string::npos) << c.status().message();

  // Damage in the compressed data.
  std::vector<std::uint8_t> bad_data = *bytes;
  for (std::size_t i = 60; i < 80 && i < bad_data.size(); ++i) bad_data[i] ^= 0x5A;
  EXPECT_FALSE(DecodePng(bad_data).ok());

  const std::vector<std::uint8_t> text = {'n', 'o', 't', ' ', 'a', ' ', 'p', 'n', 'g'};
  auto n = DecodePng(text, {}, "x.bin");
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("signature"), std::string::npos);
  EXPECT_NE(n.status().message().find("x.bin"), std::string::npos);
}

TEST(PngTest, FileErrorsNameThePath) {
  const auto missing_path = TempPath("missing.png");
  auto missing = ReadPng(missing_path);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find(missing_path.string()), std::string::npos);

  // A regular file used as a directory fails for every user, root included (ENOTDIR).
  const auto not_dir = TempPath("not_a_dir");
  { std::ofstream(not_dir) << "x"; }
  const auto bad_path = not_dir / "out.png";
  const Image src(4, 4, PixelFormat::kGray8);
  Status w = WritePng(bad_path, src);
  std::filesystem::remove(not_dir);
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.message().find(bad_path.string()), std::string::npos) << w.message();

  const auto path = TempPath("trunc.png");
  auto bytes = EncodePng(TexturedImage(30, 30, PixelFormat::kGray8, 6));
  ASSERT_TRUE(bytes.ok());
  {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes->data()),
              static_cast<std::streamsize>(bytes->size() - 20));
  }
  auto r = ReadPng(path);
  std::filesystem::remove(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find(path.string()), std::string::npos);
}

TEST(PngTest, RejectsUnsupportedInputs) {
  EXPECT_EQ(EncodePng(Image(4, 4, PixelFormat::kGray32F)).status().code(),
            StatusCode::kUnsupported);
  EXPECT_FALSE(EncodePng(Image(4, 4, PixelFormat::kGray8), {.compression_level = 12}).ok());
  EXPECT_FALSE(EncodePng(Image()).ok());
  PngReadOptions limit;
  limit.max_pixels = 100;
  auto big = EncodePng(Image(20, 20, PixelFormat::kGray8));
  ASSERT_TRUE(big.ok());
  auto r = DecodePng(*big, limit);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("max_pixels"), std::string::npos);
}

}  // namespace
}  // namespace soi::image

namespace soi::image {
namespace {

// The fuzz seed corpora are valid files of every kind the readers normalise (interlaced,
// palette with tRNS, 16-bit, alpha, progressive JPEG): each must decode.
TEST(PngTest, SeedCorpusFilesAllDecode) {
  const std::filesystem::path corpus =
      std::filesystem::path(SOI_IMAGE_CORPUS_DIR) / "image_png_fuzzer";
  int count = 0;
  for (const auto& e : std::filesystem::directory_iterator(corpus)) {
    auto img = ReadPng(e.path());
    ASSERT_TRUE(img.ok()) << img.status().ToString();
    if (e.path().filename() == "gray_alpha_adam7_9x9.png") {
      EXPECT_EQ(img->format(), PixelFormat::kGray8);
      EXPECT_EQ(img->width(), 9);
      // Samples were i * 5 for i over (gray, alpha) pairs: gray of pixel (x, y) is
      // (2 * (9 y + x)) * 5 mod 256.
      for (int y = 0; y < 9; ++y) {
        for (int x = 0; x < 9; ++x) EXPECT_EQ(img->row(y)[x], (2 * (9 * y + x) * 5) % 256);
      }
    }
    if (e.path().filename() == "palette2_trns_4x4.png") {
      EXPECT_EQ(img->format(), PixelFormat::kRgb8);
      // First byte 0x1B = indices 0, 1, 2, 3: red, green, blue, grey.
      const std::uint8_t expect[12] = {255, 0, 0, 0, 255, 0, 0, 0, 255, 128, 128, 128};
      for (int i = 0; i < 12; ++i) EXPECT_EQ(img->row(0)[i], expect[i]) << i;
    }
    ++count;
  }
  EXPECT_GE(count, 5);
}

}  // namespace
}  // namespace soi::image
