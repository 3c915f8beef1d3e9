// Procedural textures and AprilTag patterns of the simulator's renderer.
#include <apriltag/apriltag.h>
#include <apriltag/common/zarray.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagStandard41h12.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "soi/hw_sim/render/tag_pattern.hpp"
#include "soi/hw_sim/render/texture.hpp"

namespace soi::sim {
namespace {

TEST(SimRenderTexture, ValueNoiseIsDeterministicBoundedAndSeeded) {
  double lo = 1, hi = 0, diff = 0;
  for (int i = 0; i < 2000; ++i) {
    const double x = -50 + 0.0731 * i, y = 13 - 0.0419 * i;
    const double v = ValueNoise(x, y, 7);
    EXPECT_EQ(v, ValueNoise(x, y, 7));
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    diff += std::abs(v - ValueNoise(x, y, 8));
  }
  EXPECT_GE(lo, 0.0);
  EXPECT_LE(hi, 1.0);
  EXPECT_GT(hi - lo, 0.7);      // it varies over the unit range
  EXPECT_GT(diff / 2000, 0.1);  // another seed is another pattern
  // Continuous: lattice values are interpolated (no jumps across cell edges).
  EXPECT_NEAR(ValueNoise(3 - 1e-9, 2.5, 1), ValueNoise(3 + 1e-9, 2.5, 1), 1e-6);
  EXPECT_NEAR(ValueNoise(3, 2.5, 1), LatticeValue(3, 2, 1) * 0.5 + LatticeValue(3, 3, 1) * 0.5,
              1e-12);
}

TEST(SimRenderTexture, FbmAddsDetailAtFinerScales) {
  // One octave is value noise itself; more octaves add curvature at fine scales (second
  // differences at a step far below the base cell grow with each octave's frequency).
  double c1 = 0, c6 = 0;
  const double h = 1.0 / 256;
  auto curvature = [&](double x, double y, int octaves) {
    return std::abs(Fbm(x + h, y, 3, octaves, 2.0, 0.5) - 2 * Fbm(x, y, 3, octaves, 2.0, 0.5) +
                    Fbm(x - h, y, 3, octaves, 2.0, 0.5));
  };
  for (int i = 0; i < 500; ++i) {
    const double x = 0.37 * i, y = 0.11 * i;
    EXPECT_EQ(Fbm(x, y, 3, 1, 2.0, 0.5), ValueNoise(x, y, 3));
    c1 += curvature(x, y, 1);
    c6 += curvature(x, y, 6);
    EXPECT_GE(Fbm(x, y, 3, 6, 2.0, 0.5), 0.0);
    EXPECT_LE(Fbm(x, y, 3, 6, 2.0, 0.5), 1.0);
  }
  EXPECT_GT(c6, 4 * c1);
}

// The octave loop written plainly with the public ValueNoise: any faster FilteredFbm (octaves or
// pixels in SIMD lanes) must give exactly these bits.
double ReferenceFilteredFbm(double x, double y, std::uint32_t seed, int octaves, double lacunarity,
                            double gain, double footprint) {
  double sum = 0, norm = 0, amp = 1, freq = 1;
  for (int o = 0; o < octaves; ++o) {
    const double keep = footprint <= 0 ? 1.0 : std::clamp((1.0 / freq) / footprint - 1.0, 0.0, 1.0);
    double value = 0.5;
    if (keep > 0)
      value = 0.5 + keep * (ValueNoise(x * freq, y * freq,
                                       seed + 0x9e37u * static_cast<std::uint32_t>(o)) -
                            0.5);
    sum += amp * value;
    norm += amp;
    amp *= gain;
    freq *= lacunarity;
  }
  return norm > 0 ? sum / norm : 0.0;
}

TEST(SimRenderTexture, FilteredFbmHasTheBitsOfThePlainOctaveLoop) {
  std::uint64_t state = 12345;
  auto next = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * (1.0 / 9007199254740992.0);
  };
  int compared = 0;
  for (double range : {3.0, 1e4, 3e9}) {  // 3e9: beyond 32-bit lattice indices
    for (int i = 0; i < 2000; ++i) {
      const double x = (next() - 0.5) * range, y = (next() - 0.5) * range;
      const int octaves = 1 + i % 7;
      const double footprint = i % 3 == 0 ? 0.0 : next() * 0.5;
      const double lac = i % 2 == 0 ? 2.0 : 2.1, gain = i % 4 == 0 ? 0.6 : 0.5;
      const auto seed = static_cast<std::uint32_t>(i);
      const double got = FilteredFbm(x, y, seed, octaves, lac, gain, footprint);
      const double want = ReferenceFilteredFbm(x, y, seed, octaves, lac, gain, footprint);
      ASSERT_EQ(std::memcmp(&got, &want, sizeof got), 0)
          << x << " " << y << " octaves " << octaves << ": " << got << " vs " << want;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 6000);
  // Integer and negative coordinates (floor exactly at and below lattice lines).
  for (double v : {-3.0, -2.5, -1.0, -0.0, 0.0, 1.0, 7.999999999, 1073741823.0, -1073741824.0}) {
    const double got = FilteredFbm(v, -v, 9, 4, 2.0, 0.5, 0.0);
    const double want = ReferenceFilteredFbm(v, -v, 9, 4, 2.0, 0.5, 0.0);
    EXPECT_EQ(std::memcmp(&got, &want, sizeof got), 0) << v;
  }
}

TEST(SimRenderTexture, CheckerBricksAndWoodMasks) {
  scene::TextureLayer checker;
  checker.kind = scene::TextureKind::kChecker;
  checker.scale = 0.5;
  EXPECT_EQ(LayerMask(checker, 0.25, 0.25), 0.0);
  EXPECT_EQ(LayerMask(checker, 0.75, 0.25), 1.0);
  EXPECT_EQ(LayerMask(checker, -0.25, 0.25), 1.0);  // squares continue across zero
  EXPECT_EQ(LayerMask(checker, 0.75, 0.75), 0.0);

  scene::TextureLayer bricks;
  bricks.kind = scene::TextureKind::kBricks;
  bricks.scale = 0.24;
  bricks.aspect = 0.25;  // rows 6 cm high
  bricks.mortar = 0.01;
  EXPECT_EQ(LayerMask(bricks, 0.12, 0.03), 0.0);    // inside a brick
  EXPECT_EQ(LayerMask(bricks, 0.002, 0.03), 1.0);   // vertical joint
  EXPECT_EQ(LayerMask(bricks, 0.12, 0.0601), 1.0);  // bed joint
  // The next row is shifted by half a brick: its joint is at 0.12.
  EXPECT_EQ(LayerMask(bricks, 0.121, 0.09), 1.0);
  EXPECT_EQ(LayerMask(bricks, 0.002, 0.09), 0.0);

  scene::TextureLayer wood;
  wood.kind = scene::TextureKind::kWoodStripes;
  wood.scale = 0.05;
  wood.aspect = 0.0;  // regular rings
  EXPECT_NEAR(LayerMask(wood, 0.0, 0.3), 1.0, 1e-12);
  EXPECT_NEAR(LayerMask(wood, 0.025, 0.3), 0.0, 1e-12);
  EXPECT_NEAR(LayerMask(wood, 0.05, 0.7), 1.0, 1e-12);

  scene::Material m;
  m.diffuse = {1, 1, 1};
  checker.color = {0, 0, 0};
  checker.weight = 0.5;
  m.texture = {checker};
  EXPECT_TRUE(MaterialAlbedo(m, 0.25, 0.25).isApprox(geom::Vec3d(1, 1, 1)));
  EXPECT_TRUE(MaterialAlbedo(m, 0.75, 0.25).isApprox(geom::Vec3d(0.5, 0.5, 0.5)));
}

// Draws the pattern at `px` pixels per cell with a white margin and runs libapriltag on it.
std::vector<int> DetectPattern(const TagPattern& p, apriltag_family_t* family) {
  constexpr int kPx = 8, kMargin = 16;
  const int side = p.cells * kPx + 2 * kMargin;
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(side * side), 255);
  for (int r = 0; r < p.cells * kPx; ++r) {
    for (int c = 0; c < p.cells * kPx; ++c) {
      buf[static_cast<std::size_t>((r + kMargin) * side + c + kMargin)] =
          p.IsWhite(c / kPx, r / kPx) ? 255 : 0;
    }
  }
  image_u8_t im{side, side, side, buf.data()};
  apriltag_detector_t* td = apriltag_detector_create();
  apriltag_detector_add_family(td, family);
  td->quad_decimate = 1.0;
  td->nthreads = 1;
  zarray_t* dets = apriltag_detector_detect(td, &im);
  std::vector<int> ids;
  for (int i = 0; i < zarray_size(dets); ++i) {
    apriltag_detection_t* det = nullptr;
    zarray_get(dets, i, &det);
    if (det->hamming == 0) ids.push_back(det->id);
  }
  apriltag_detections_destroy(dets);
  apriltag_detector_destroy(td);
  return ids;
}

TEST(SimRenderTagPattern, Tag36h11LayoutAndDecode) {
  auto p = MakeTagPattern(scene::TagFamily::kTag36h11, 5);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->cells, 10);
  EXPECT_EQ(p->border_cells, 8);
  for (int i = 0; i < 10; ++i) {
    EXPECT_TRUE(p->IsWhite(i, 0));  // quiet ring
    EXPECT_TRUE(p->IsWhite(0, i));
    if (i >= 1 && i <= 8) {
      EXPECT_FALSE(p->IsWhite(i, 1));  // black border
      EXPECT_FALSE(p->IsWhite(8, i));
    }
  }
  EXPECT_NEAR(p->PrintedEdge(0.16), 0.2, 1e-12);
  apriltag_family_t* fam = tag36h11_create();
  for (int id : {0, 5, 586}) {
    auto q = MakeTagPattern(scene::TagFamily::kTag36h11, id);
    ASSERT_TRUE(q.ok());
    EXPECT_EQ(DetectPattern(*q, fam), std::vector<int>{id});
  }
  tag36h11_destroy(fam);
}

TEST(SimRenderTagPattern, TagStandard41h12Decodes) {
  apriltag_family_t* fam = tagStandard41h12_create();
  for (int id : {0, 42, 2114}) {
    auto q = MakeTagPattern(scene::TagFamily::kTagStandard41h12, id);
    ASSERT_TRUE(q.ok());
    EXPECT_EQ(q->cells, 11);
    EXPECT_EQ(q->border_cells, 5);
    EXPECT_EQ(DetectPattern(*q, fam), std::vector<int>{id});
  }
  tagStandard41h12_destroy(fam);
}

TEST(SimRenderTagPattern, RejectsIdsOutsideTheFamily) {
  auto p = MakeTagPattern(scene::TagFamily::kTag36h11, 587);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find("0..586"), std::string::npos) << p.status().message();
}

TEST(SimRenderTagPattern, WhiteAtMapsTagFrameToCells) {
  auto p = MakeTagPattern(scene::TagFamily::kTag36h11, 1);
  ASSERT_TRUE(p.ok());
  const double size = 0.16, cell = 0.02;
  // Top-left cell (row 0, col 0) is at x = -0.1 .. -0.08, y = 0.08 .. 0.1.
  EXPECT_TRUE(p->WhiteAt(size, -0.09, 0.09));
  EXPECT_FALSE(p->WhiteAt(size, -0.09 + cell, 0.09 - cell));  // border cell (1, 1)
  EXPECT_TRUE(p->WhiteAt(size, 0.5, 0.0));                    // off the tag
  for (int r = 2; r < 8; ++r) {
    for (int c = 2; c < 8; ++c) {
      EXPECT_EQ(p->WhiteAt(size, -0.1 + (c + 0.5) * cell, 0.1 - (r + 0.5) * cell),
                p->IsWhite(c, r));
    }
  }
}

}  // namespace
}  // namespace soi::sim
