// Compression round trip and the container's defences: GIVEN a small rendered capture, WHEN it is
// compressed and read back, THEN every image decodes close to the capture, and any flipped byte
// or truncation is an error naming where it is.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

#include "sea_test_capture.hpp"
#include "soi/common/image/metrics.hpp"
#include "soi/host/sea/sea.hpp"

namespace soi::sea {
namespace {

std::vector<std::uint8_t> ReadAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

class SeaRoundTrip : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    capture_ = new testing::SmallCapture(testing::RenderGrid(6, 5, 0.1, 64));
  }
  static void TearDownTestSuite() { delete capture_; }
  static testing::SmallCapture* capture_;
};
testing::SmallCapture* SeaRoundTrip::capture_ = nullptr;

TEST_F(SeaRoundTrip, EveryImageDecodesCloseToTheCapture) {
  for (PredictorKind kind : {PredictorKind::kDifferencing, PredictorKind::kProxyWarp}) {
    const std::string path = testing::TempPath(std::string(PredictorKindName(kind)) + ".soi");
    CompressOptions o;
    o.predictor = kind;
    o.codec.quality = 90;
    o.tree.levels_per_reference = 3;
    auto sum = Compress(capture_->Input(), o, path);
    ASSERT_TRUE(sum.ok()) << sum.status().ToString();
    EXPECT_EQ(sum->images, 30u);
    EXPECT_EQ(sum->nodes, 59u);
    EXPECT_EQ(sum->references + sum->residuals, 30u);
    EXPECT_GT(sum->residuals, 0u);
    EXPECT_GT(sum->mean_psnr, 30.0);

    auto f = SeaFile::Open(path);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    const SeaDirectory& d = (*f)->directory();
    EXPECT_EQ(d.header().predictor, kind);
    auto dec = SeaDecoder::Create(d);
    ASSERT_TRUE(dec.ok()) << dec.status().ToString();
    const image::Image mask = ValidMask((*dec)->camera());
    image::PsnrOptions po;
    po.mask = mask;
    for (std::uint32_t i = 0; i < 30; ++i) {
      const std::int32_t node = d.OwnerOfImage(i);
      ASSERT_NE(node, kNoNode);
      EXPECT_EQ(d.node(node).frame_number, 100 + i);
      auto img = (*dec)->DecodeNode(node, [&](std::int32_t b) { return (*f)->ReadBlob(b); });
      ASSERT_TRUE(img.ok()) << img.status().ToString();
      auto p = image::ComputePsnr(*img, capture_->images[i], po);
      ASSERT_TRUE(p.ok());
      // What the encoder measured is what the decoder gets (closed-loop prediction).
      EXPECT_NEAR(p->psnr, sum->psnr[i], 1e-9) << "image " << i;
      EXPECT_GT(p->psnr, 28.0) << "image " << i;
      EXPECT_EQ((*dec)->BlobsFor(node).size(),
                d.node(node).tree.kind == NodeKind::kReference ? 1u : 2u);
    }
    // Placeholders decode to their ancestor's image.
    for (std::size_t k = 0; k < d.nodes().size(); ++k) {
      if (d.nodes()[k].tree.kind != NodeKind::kPlaceholder) continue;
      auto a = (*dec)->DecodeNode(static_cast<std::int32_t>(k),
                                  [&](std::int32_t b) { return (*f)->ReadBlob(b); });
      auto b = (*dec)->DecodeNode(d.nodes()[k].tree.image_node,
                                  [&](std::int32_t b2) { return (*f)->ReadBlob(b2); });
      ASSERT_TRUE(a.ok() && b.ok());
      EXPECT_TRUE(image::SameContent(*a, *b));
      break;
    }
    std::filesystem::remove(path);
  }
}

// The container's bytes are the same at any thread count: blobs go into the file group by group
// in the references' order, not in the order the workers finish (what a batch of work units
// must reproduce, and what makes two runs comparable by checksum).
TEST_F(SeaRoundTrip, TheContainersBytesDoNotDependOnTheThreadCount) {
  std::vector<std::vector<std::uint8_t>> files;
  for (int threads : {1, 2, 3}) {
    const std::string path = testing::TempPath("threads-" + std::to_string(threads) + ".soi");
    CompressOptions o;
    o.predictor = PredictorKind::kProxyWarp;
    o.tree.levels_per_reference = 3;
    o.threads = threads;
    ASSERT_TRUE(Compress(capture_->Input(), o, path).ok());
    files.push_back(ReadAll(path));
    std::filesystem::remove(path);
  }
  ASSERT_FALSE(files[0].empty());
  EXPECT_EQ(files[0], files[1]);
  EXPECT_EQ(files[0], files[2]);
}

// Work units: the reference groups encoded in parts (any split, any order of the parts) and
// assembled give the container of one run byte for byte; parts that leave a group out, give one
// twice or come from another tree are refused, naming what is wrong.
TEST_F(SeaRoundTrip, PartsOfTheGroupsAssembleIntoTheSameContainer) {
  CompressOptions o;
  o.predictor = PredictorKind::kProxyWarp;
  o.tree.levels_per_reference = 3;
  const std::string whole = testing::TempPath("whole.soi");
  auto one = Compress(capture_->Input(), o, whole);
  ASSERT_TRUE(one.ok()) << one.status().ToString();
  auto groups = CountReferenceGroups(capture_->Input(), o);
  ASSERT_TRUE(groups.ok()) << groups.status().ToString();
  ASSERT_GE(*groups, 3u);
  std::vector<std::filesystem::path> parts;
  for (std::size_t begin = 0; begin < *groups; begin += 2) {
    CompressOptions u = o;
    u.part_out = testing::TempPath("part-" + std::to_string(begin));
    u.group_begin = begin;
    u.group_end = std::min(*groups, begin + 2);
    auto s = Compress(capture_->Input(), u, "unused.soi");
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    parts.push_back(u.part_out);
  }
  EXPECT_FALSE(std::filesystem::exists("unused.soi"));
  std::reverse(parts.begin(), parts.end());
  CompressOptions a = o;
  a.from_parts = parts;
  const std::string assembled = testing::TempPath("assembled.soi");
  auto s = Compress(capture_->Input(), a, assembled);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(ReadAll(assembled), ReadAll(whole));
  // The summary from the parts is the one run's.
  EXPECT_EQ(s->references, one->references);
  EXPECT_EQ(s->residuals, one->residuals);
  EXPECT_EQ(s->file_bytes, one->file_bytes);
  EXPECT_EQ(s->psnr, one->psnr);

  a.from_parts.pop_back();  // the first groups' part
  auto missing = Compress(capture_->Input(), a, assembled);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("groups 0..2 are in none of the"), std::string::npos)
      << missing.status().ToString();
  a.from_parts = {parts.back(), parts.back()};
  auto twice = Compress(capture_->Input(), a, assembled);
  ASSERT_FALSE(twice.ok());
  EXPECT_NE(twice.status().message().find("group 0 is in"), std::string::npos)
      << twice.status().ToString();
  CompressOptions other = o;
  other.tree.levels_per_reference = 2;  // another tree: other groups
  other.from_parts = parts;
  auto foreign = Compress(capture_->Input(), other, assembled);
  EXPECT_FALSE(foreign.ok());
  for (const auto& p : parts) std::filesystem::remove(p);
  std::filesystem::remove(whole);
  std::filesystem::remove(assembled);
}

TEST_F(SeaRoundTrip, ProxyWarpPredictsBetterThanDifferencing) {
  auto cam = camera::CreateCameraModel(capture_->spec);
  ASSERT_TRUE(cam.ok());
  auto warp = MakePredictor(PredictorKind::kProxyWarp, capture_->scene.proxy);
  ASSERT_TRUE(warp.ok()) << warp.status().ToString();
  DifferencingPredictor diff;
  double e_warp = 0, e_diff = 0;
  for (std::size_t i : {0u, 7u, 14u}) {
    const View src{cam->get(), capture_->poses[i]}, dst{cam->get(), capture_->poses[i + 2]};
    image::Image pw, pd;
    ASSERT_TRUE((*warp)->Predict(capture_->images[i], src, dst, {}, &pw).ok());
    ASSERT_TRUE(diff.Predict(capture_->images[i], src, dst, {}, &pd).ok());
    e_warp += ResidualEnergy(capture_->images[i + 2], pw);
    e_diff += ResidualEnergy(capture_->images[i + 2], pd);
  }
  EXPECT_LT(e_warp, e_diff);
}

TEST_F(SeaRoundTrip, OffsetSearchNeverRaisesTheEnergy) {
  auto cam = camera::CreateCameraModel(capture_->spec);
  auto warp = MakePredictor(PredictorKind::kProxyWarp, capture_->scene.proxy);
  ASSERT_TRUE(cam.ok() && warp.ok());
  OffsetSearchOptions so;
  so.energy_step = 1;
  so.rounds = 1;
  double before = 0, after = 0;
  auto off =
      OptimizeOffset(**warp, capture_->images[0], {cam->get(), capture_->poses[0]},
                     capture_->images[2], {cam->get(), capture_->poses[2]}, so, &before, &after);
  ASSERT_TRUE(off.ok());
  EXPECT_LE(after, before);
}

class SeaCorruption : public SeaRoundTrip {
 protected:
  void SetUp() override {
    path_ = testing::TempPath("c.soi");
    CompressOptions o;
    o.predictor = PredictorKind::kProxyWarp;
    o.tree.levels_per_reference = 2;
    auto in = capture_->Input();
    ASSERT_TRUE(Compress(in, o, path_).ok());
    bytes_ = ReadAll(path_);
    auto d = SeaDirectory::ParseFile(bytes_, "c.soi");
    ASSERT_TRUE(d.ok()) << d.status().ToString();
    header_ = d->header();
    dir_ = std::make_unique<SeaDirectory>(std::move(*d));
  }
  void TearDown() override { std::filesystem::remove(path_); }
  // The first failure of parsing, then decoding every image, of `bytes`.
  Status Load(const std::vector<std::uint8_t>& bytes) {
    auto d = SeaDirectory::ParseFile(bytes, "c.soi");
    if (!d.ok()) return d.status();
    auto dec = SeaDecoder::Create(*d);
    if (!dec.ok()) return dec.status();
    for (std::uint32_t i = 0; i < d->image_count(); ++i) {
      auto img = (*dec)->DecodeNode(
          d->OwnerOfImage(i), [&](std::int32_t b) -> Result<std::vector<std::uint8_t>> {
            const BlobRef& r = d->blobs()[static_cast<std::size_t>(b)];
            return std::vector<std::uint8_t>(
                bytes.begin() + static_cast<std::ptrdiff_t>(r.offset),
                bytes.begin() + static_cast<std::ptrdiff_t>(r.offset + r.size));
          });
      if (!img.ok()) return img.status();
    }
    return Status::Ok();
  }
  std::string path_;
  std::vector<std::uint8_t> bytes_;
  SeaHeader header_;
  std::unique_ptr<SeaDirectory> dir_;
};

TEST_F(SeaCorruption, IntactFileLoads) {
  EXPECT_TRUE(Load(bytes_).ok());
}

TEST_F(SeaCorruption, FlippedHeaderByteNamesTheField) {
  auto b = bytes_;
  b[17] ^= 0x40;  // node_count
  const Status s = Load(b);
  EXPECT_EQ(s.code(), StatusCode::kCorrupt);
  EXPECT_NE(s.message().find("header byte 17 (node_count)"), std::string::npos) << s.message();
}

TEST_F(SeaCorruption, FlippedNodeRecordByteNamesNodeAndField) {
  const std::size_t node = 5;
  const std::size_t off = header_.table_offset + node * kSeaNodeRecordSize + 60;  // pose.ty
  auto b = bytes_;
  b[off] ^= 0x01;
  const Status s = Load(b);
  EXPECT_EQ(s.code(), StatusCode::kCorrupt);
  EXPECT_NE(s.message().find("node 5 (file byte " + std::to_string(off) + ", pose.ty)"),
            std::string::npos)
      << s.message();
}

TEST_F(SeaCorruption, FlippedIndexByteNamesTheEntry) {
  const std::size_t off = header_.index_offset + 3 * kSeaIndexEntrySize + 9;  // size
  auto b = bytes_;
  b[off] ^= 0x80;
  const Status s = Load(b);
  EXPECT_EQ(s.code(), StatusCode::kCorrupt);
  EXPECT_NE(s.message().find("blob index entry 3 (file byte " + std::to_string(off) + ", size)"),
            std::string::npos)
      << s.message();
}

TEST_F(SeaCorruption, FlippedBlobByteNamesTheNode) {
  for (std::size_t blob : {std::size_t{0}, dir_->blobs().size() - 1}) {
    const BlobRef& r = dir_->blobs()[blob];
    auto b = bytes_;
    b[r.offset + r.size / 2] ^= 0x10;
    const Status s = Load(b);
    EXPECT_EQ(s.code(), StatusCode::kCorrupt);
    EXPECT_NE(
        s.message().find("blob " + std::to_string(blob) + " of node " + std::to_string(r.node)),
        std::string::npos)
        << s.message();
  }
}

TEST_F(SeaCorruption, FlippedMetadataByteIsNamed) {
  auto b = bytes_;
  b[header_.metadata_offset + 5] ^= 0x02;
  const Status s = Load(b);
  EXPECT_EQ(s.code(), StatusCode::kCorrupt);
  EXPECT_NE(s.message().find("metadata"), std::string::npos) << s.message();
}

TEST_F(SeaCorruption, EveryByteFlipIsCaught) {
  // A byte flip anywhere gives an error, never a crash and never a silent wrong image.
  const std::size_t step = bytes_.size() / 120 + 1;
  for (std::size_t off = 0; off < bytes_.size(); off += step) {
    auto b = bytes_;
    b[off] ^= 0x5a;
    EXPECT_FALSE(Load(b).ok()) << "byte " << off;
  }
}

TEST_F(SeaCorruption, TruncationSaysWhere) {
  for (std::size_t len :
       {std::size_t{0}, std::size_t{50}, std::size_t{kSeaHeaderSize + 10},
        static_cast<std::size_t>(header_.table_offset + 3),
        static_cast<std::size_t>(header_.index_offset + 1),
        static_cast<std::size_t>(header_.metadata_offset + 2), bytes_.size() - 1}) {
    std::vector<std::uint8_t> b(bytes_.begin(), bytes_.begin() + static_cast<std::ptrdiff_t>(len));
    const Status s = Load(b);
    EXPECT_EQ(s.code(), StatusCode::kCorrupt) << len;
    EXPECT_NE(s.message().find("truncated"), std::string::npos) << s.message();
  }
  // The same through the file reader.
  std::filesystem::resize_file(path_, header_.index_offset + 7);
  auto f = SeaFile::Open(path_);
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.status().message().find("cut inside the blob index"), std::string::npos)
      << f.status().message();
}

TEST_F(SeaCorruption, UnknownVersionIsUnsupported) {
  SeaHeader h = header_;
  h.format_version = 2;
  const auto head = EncodeHeader(h);
  auto b = bytes_;
  std::copy(head.begin(), head.end(), b.begin());
  EXPECT_EQ(Load(b).code(), StatusCode::kUnsupported);
}

}  // namespace
}  // namespace soi::sea
