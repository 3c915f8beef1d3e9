// The render kernels: the row sampling and blending's AVX2 path gives the portable path's pixels
// exactly (coverage edges, NaN and out-of-image coordinates, texture borders, 1 to 3 sources,
// rows not a multiple of 8), the portable path's blend is the bilinear sample it claims, and the
// inlined source projection is the camera model's Project and InImage bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "blend_kernel.hpp"
#include "render_test_cameras.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::render::detail {
namespace {

image::Image Noise(int w, int h, std::uint32_t seed) {
  image::Image img;
  EXPECT_TRUE(img.Reset(w, h, image::PixelFormat::kRgb8).ok());
  std::mt19937 rng(seed);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < 3 * w; ++x) img.row(y)[x] = static_cast<std::uint8_t>(rng() & 0xff);
  }
  return img;
}

struct Case {
  std::vector<Texture> textures;
  std::vector<std::vector<float>> mx, my;
  BlendRow row;
};

// Coordinates that are mostly inside (runs of all-covered pixels), with NaN, out-of-image and
// exact-border values sprinkled in so that every branch of the kernel is taken.
Case MakeCase(int sources, int n, std::uint32_t seed) {
  Case c;
  std::mt19937 rng(seed);
  c.textures.resize(sources);
  c.mx.assign(sources, std::vector<float>(n));
  c.my.assign(sources, std::vector<float>(n));
  const double w[3] = {0.5, 0.3, 0.2};
  std::uint32_t sum = 0;
  for (int k = 0; k < sources; ++k) {
    const int tw = 37 + 11 * k, th = 23 + 7 * k;
    c.textures[k].Build(Noise(tw, th, seed + k));
    std::uniform_real_distribution<float> ux(-0.5f, tw - 0.5f), uy(-0.5f, th - 0.5f);
    std::uniform_real_distribution<float> wide(-3.0f, tw + 3.0f);
    for (int x = 0; x < n; ++x) {
      const unsigned r = rng() % 64;
      float fx = ux(rng), fy = uy(rng);
      if (r == 0) fx = std::numeric_limits<float>::quiet_NaN();
      if (r == 1) fy = std::numeric_limits<float>::quiet_NaN();
      if (r == 2) fx = wide(rng);
      if (r == 3) fx = -0.5f;
      if (r == 4) fy = static_cast<float>(th) - 0.5f;
      if (r == 5) fx = static_cast<float>(tw) - 0.5f;
      if (r == 6) fx = std::nextafter(-0.5f, -1.0f);
      if (r == 7) fx = std::numeric_limits<float>::infinity();
      c.mx[k][x] = fx;
      c.my[k][x] = fy;
    }
    c.row.textures[k] = &c.textures[k];
    c.row.map_x[k] = c.mx[k].data();
    c.row.map_y[k] = c.my[k].data();
    c.row.weights[k] = static_cast<float>(w[k] / (sources == 1 ? 0.5 : sources == 2 ? 0.8 : 1.0));
    c.row.wfix[k] = static_cast<std::uint32_t>(std::lround(c.row.weights[k] * 256.0));
    sum += c.row.wfix[k];
  }
  c.row.wfix[0] += 256 - sum;
  c.row.sources = sources;
  // A block of 8 that no source covers, and one that every source covers.
  for (int k = 0; k < sources && n >= 32; ++k) {
    for (int x = 8; x < 16; ++x) c.mx[k][x] = std::numeric_limits<float>::quiet_NaN();
    for (int x = 16; x < 24; ++x) c.mx[k][x] = c.my[k][x] = 3.25f;
  }
  return c;
}

TEST(RenderBlendKernel, Avx2MatchesPortablePixelForPixel) {
  if (!HaveAvx2()) GTEST_SKIP() << "the processor has no AVX2";
  for (int sources = 1; sources <= 3; ++sources) {
    for (int n : {1, 7, 8, 9, 31, 64, 333}) {
      Case c = MakeCase(sources, n, static_cast<std::uint32_t>(17 * sources + n));
      std::vector<std::uint8_t> a(3 * n + 32, 7), b(3 * n + 32, 7), ma(n, 9), mb(n, 9);
      const std::size_t ca = SampleBlendRowPortable(c.row, n, a.data(), ma.data());
      const std::size_t cb = SampleBlendRowAvx2(c.row, n, b.data(), mb.data());
      EXPECT_EQ(ca, cb) << sources << " sources, " << n << " pixels";
      for (int i = 0; i < 3 * n + 32; ++i) {
        ASSERT_EQ(a[i], b[i]) << "byte " << i << " of " << n << " pixels, " << sources
                              << " sources (bytes past the row must stay untouched)";
      }
      for (int i = 0; i < n; ++i) ASSERT_EQ(ma[i], mb[i]) << "mask " << i;
      // Without a mask too.
      std::vector<std::uint8_t> d(3 * n + 32, 7);
      EXPECT_EQ(SampleBlendRowAvx2(c.row, n, d.data(), nullptr), ca);
      EXPECT_EQ(d, a);
    }
  }
}

TEST(RenderBlendKernel, PortableIsTheBilinearBlendAndBlackWhereNothingCovers) {
  Case c = MakeCase(3, 64, 5);
  std::vector<std::uint8_t> rgb(3 * 64), mask(64);
  SampleBlendRowPortable(c.row, 64, rgb.data(), mask.data());
  for (int x = 0; x < 64; ++x) {
    double acc[3] = {0, 0, 0}, wsum = 0;
    for (int k = 0; k < 3; ++k) {
      const float fx = c.mx[k][x], fy = c.my[k][x];
      const Texture& t = c.textures[k];
      if (!(fx >= -0.5f && fy >= -0.5f && fx <= t.width - 0.5f && fy <= t.height - 0.5f)) continue;
      // The texture's border repeats the edge: clamp the taps.
      const double cx = std::clamp<double>(fx, 0, t.width - 1),
                   cy = std::clamp<double>(fy, 0, t.height - 1);
      const int x0 = static_cast<int>(cx), y0 = static_cast<int>(cy);
      const int x1 = std::min(x0 + 1, t.width - 1), y1 = std::min(y0 + 1, t.height - 1);
      const double ax = cx - x0, ay = cy - y0;
      const auto tex = [&](int xx, int yy, int ch) {
        return static_cast<double>(
            (t.texels[static_cast<std::size_t>(yy + 1) * t.stride + xx + 1] >> (8 * ch)) & 0xff);
      };
      for (int ch = 0; ch < 3; ++ch) {
        const double top = tex(x0, y0, ch) + ax * (tex(x1, y0, ch) - tex(x0, y0, ch));
        const double bot = tex(x0, y1, ch) + ax * (tex(x1, y1, ch) - tex(x0, y1, ch));
        acc[ch] += c.row.weights[k] * (top + ay * (bot - top));
      }
      wsum += c.row.weights[k];
    }
    if (wsum == 0) {
      EXPECT_EQ(mask[x], 0);
      EXPECT_EQ(rgb[3 * x] | rgb[3 * x + 1] | rgb[3 * x + 2], 0) << "pixel " << x;
      continue;
    }
    EXPECT_EQ(mask[x], 255);
    // Fixed point: 1/128-pixel taps, 1/256 weights, three roundings.
    for (int ch = 0; ch < 3; ++ch) {
      EXPECT_NEAR(rgb[3 * x + ch], acc[ch] / wsum, 4.0) << "pixel " << x << " channel " << ch;
    }
  }
}

TEST(RenderSourceProjector, IsTheModelsProjectAndInImageBitForBit) {
  std::vector<std::unique_ptr<camera::CameraModel>> cams;
  cams.push_back(testing::Omni(128));
  for (double max_deg : {60.0, 90.0, 120.0}) {
    auto c = camera::CreateCameraModel(
        {"paraboloid",
         1,
         200,
         150,
         {{"focal_radius", 70.0}, {"cx", 99.5}, {"cy", 74.25}, {"max_field_angle_deg", max_deg}}});
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    cams.push_back(std::move(c.value()));
  }
  auto pin = camera::CreateCameraModel(
      {"pinhole_radtan", 1, 64, 48, {{"fx", 50.0}, {"fy", 50.0}, {"cx", 31.5}, {"cy", 23.5}}});
  ASSERT_TRUE(pin.ok()) << pin.status().ToString();
  cams.push_back(std::move(pin.value()));
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (const auto& cam : cams) {
    SourceProjector p;
    p.Set(cam.get());
    EXPECT_EQ(p.paraboloid, std::string(cam->ModelName()) == "paraboloid");
    std::vector<Eigen::Vector3d> pts = {{0, 0, 0},
                                        {0, 0, 1},
                                        {0, 0, -1},
                                        {1, 0, 0},
                                        {0, -1, 0},
                                        {1e-300, 0, -1e-300},
                                        {1e300, 1e300, -1e300}};
    // Every pixel's own ray (the rim and image edges included), then random directions.
    for (int y = 0; y < cam->height(); y += 3) {
      for (int x = 0; x < cam->width(); x += 3) {
        camera::Ray r;
        if (cam->Unproject({x, y}, &r)) pts.push_back(r.direction * (1.0 + 0.1 * (x % 7)));
      }
    }
    for (int i = 0; i < 2000; ++i) pts.emplace_back(n(rng), n(rng), n(rng));
    int seen = 0;
    for (const Eigen::Vector3d& q : pts) {
      Eigen::Vector2d ref;
      const bool want = cam->Project(q, &ref) && cam->InImage(ref);
      double u = 0, v = 0;
      const bool got = p.Project(q, &u, &v);
      ASSERT_EQ(got, want) << cam->ModelName() << " at " << q.transpose();
      if (!want) continue;
      ++seen;
      EXPECT_EQ(u, ref.x()) << cam->ModelName() << " at " << q.transpose();
      EXPECT_EQ(v, ref.y()) << cam->ModelName() << " at " << q.transpose();
    }
    EXPECT_GT(seen, 100) << cam->ModelName();
  }
}

TEST(RenderSourceProjector, BatchedAvx2AgreesWithTheScalarProjection) {
  if (!HaveAvx2()) GTEST_SKIP() << "the processor has no AVX2";
  auto cam = testing::Omni(256);
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 2.0);
  for (bool at_infinity : {false, true}) {
    SourceGrid s;
    Grid g;
    InitGrid(*cam, 8, at_infinity, &g);
    const geom::SE3d pose(
        Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.1, 0.2, 1.0).normalized())),
        {1.1, 2.05, 1.62});
    InitSource(g, {cam.get(), at_infinity ? geom::SE3d(pose.rotation(), {0, 0, 0}) : pose}, &s);
    std::vector<Eigen::Vector3f> pts;
    for (int i = 0; i < 4001; ++i) {
      pts.emplace_back(static_cast<float>(1.0 + n(rng)), static_cast<float>(2.0 + n(rng)),
                       static_cast<float>(1.6 + n(rng)));
      if (i % 97 == 0) pts.back() = Eigen::Vector3f::Constant(kNaN);
      if (i % 89 == 0) pts.back() = s.T_camera_world.inverse().translation().cast<float>();
    }
    std::vector<float> ax(pts.size()), ay(pts.size()), bx(pts.size()), by(pts.size());
    ProjectPointsScalar(s, at_infinity, pts.data(), pts.size(), ax.data(), ay.data());
    ProjectPointsAvx2(s, at_infinity, pts.data(), pts.size(), bx.data(), by.data());
    int seen = 0, boundary = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const bool a = ax[i] == ax[i], b = bx[i] == bx[i];
      if (a != b) {
        // Only a point within rounding of the rim or the image edge may fall either way.
        const float u = a ? ax[i] : bx[i], v = a ? ay[i] : by[i];
        const float edge = std::min({u + 0.5f, v + 0.5f, 255.5f - u, 255.5f - v,
                                     std::abs(std::hypot(u - 127.5f, v - 127.5f) - 128.0f)});
        EXPECT_LT(edge, 1e-2f) << "point " << i << " at " << pts[i].transpose();
        ++boundary;
        continue;
      }
      if (!a) continue;
      ++seen;
      EXPECT_NEAR(ax[i], bx[i], 2e-3f) << "point " << i;
      EXPECT_NEAR(ay[i], by[i], 2e-3f) << "point " << i;
    }
    EXPECT_GT(seen, 500);  // the lower hemisphere of the source
    EXPECT_LT(boundary, 5);
  }
}

// The band of a frame of the gallery: its cell rows' coordinates as maps only, and as maps plus
// linear blocks; the blocks hold exactly the coordinates the maps would, and the row kernels
// give the same bytes either way.
TEST(RenderBlendKernel, LinearBlocksAreTheMapsTheyReplace) {
  auto scene = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  auto proxy = ProxyGeometry::Build(*scene->proxy);
  ASSERT_TRUE(proxy.ok()) << proxy.status().ToString();
  auto cam = testing::Omni(256);
  const View target{cam.get(), geom::SE3d::Translation({4.07, 2.06, 1.6})};
  const View views[3] = {{cam.get(), geom::SE3d::Translation({4.0, 2.0, 1.6})},
                         {cam.get(), geom::SE3d::Translation({4.2, 2.0, 1.6})},
                         {cam.get(), geom::SE3d::Translation({4.1, 2.17, 1.6})}};
  const WarpOptions options;
  Grid g;
  InitGrid(*cam, options.grid_step, false, &g);
  std::vector<SourceGrid> sources(3);
  for (int k = 0; k < 3; ++k) InitSource(g, views[k], &sources[k]);
  CastGridRows(&*proxy, target, options, 0, g.grid_h, &g, sources);
  ClassifyCellRows(options, 0, g.cells_y(), &g);
  const std::size_t pixels = static_cast<std::size_t>(g.width) * g.height;
  std::vector<std::vector<float>> ax(3, std::vector<float>(pixels, -7.0f)), ay = ax, bx = ax,
                                                                            by = ax;
  float* pax[3] = {ax[0].data(), ax[1].data(), ax[2].data()};
  float* pay[3] = {ay[0].data(), ay[1].data(), ay[2].data()};
  float* pbx[3] = {bx[0].data(), bx[1].data(), bx[2].data()};
  float* pby[3] = {by[0].data(), by[1].data(), by[2].data()};
  LinearBlocks lin;
  lin.blocks = (g.width + 7) / 8;
  std::vector<std::uint8_t> flags(static_cast<std::size_t>(lin.blocks) * g.height, 0);
  std::vector<float> params(flags.size() * 12, 0.0f);
  lin.linear = flags.data();
  lin.params = params.data();
  FillBand(&*proxy, target, options, g, sources, 0, g.cells_y(), 0, pax, pay);
  FillBand(&*proxy, target, options, g, sources, 0, g.cells_y(), 0, pbx, pby, nullptr, &lin);
  std::size_t linear_blocks = 0;
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      const std::size_t o = static_cast<std::size_t>(y) * g.width + x;
      const std::size_t b = static_cast<std::size_t>(y) * lin.blocks + x / 8;
      for (int k = 0; k < 3; ++k) {
        float fx = bx[k][o], fy = by[k][o];
        if (flags[b] != 0) {
          const float* p = params.data() + 12 * b + 4 * k;
          const float u = static_cast<float>(x % 8);
          fx = p[0] + u * p[1];
          fy = p[2] + u * p[3];
        }
        // Bit for bit, NaN included.
        ASSERT_EQ(std::memcmp(&fx, &ax[k][o], 4), 0)
            << "pixel " << x << "," << y << " source " << k;
        ASSERT_EQ(std::memcmp(&fy, &ay[k][o], 4), 0)
            << "pixel " << x << "," << y << " source " << k;
      }
    }
  }
  for (std::uint8_t f : flags) linear_blocks += f;
  EXPECT_GT(linear_blocks, flags.size() / 2);
  // The row kernels over both.
  image::Image img = Noise(256, 256, 9);
  Texture tex;
  tex.Build(img);
  BlendRow a, b;
  a.sources = b.sources = 3;
  const std::uint32_t wfix[3] = {103, 77, 76};
  for (int k = 0; k < 3; ++k) {
    a.textures[k] = b.textures[k] = &tex;
    a.wfix[k] = b.wfix[k] = wfix[k];
    a.weights[k] = b.weights[k] = static_cast<float>(wfix[k]) / 256.0f;
  }
  std::vector<std::uint8_t> ra(3 * 256), rb(3 * 256), rc(3 * 256);
  for (int y = 0; y < g.height; ++y) {
    const std::size_t o = static_cast<std::size_t>(y) * g.width;
    for (int k = 0; k < 3; ++k) {
      a.map_x[k] = ax[k].data() + o;
      a.map_y[k] = ay[k].data() + o;
      b.map_x[k] = bx[k].data() + o;
      b.map_y[k] = by[k].data() + o;
    }
    b.linear = flags.data() + static_cast<std::size_t>(y) * lin.blocks;
    b.params = params.data() + static_cast<std::size_t>(y) * lin.blocks * 12;
    SampleBlendRowPortable(a, g.width, ra.data(), nullptr);
    SampleBlendRowPortable(b, g.width, rb.data(), nullptr);
    ASSERT_EQ(ra, rb) << "row " << y << " (portable)";
    if (HaveAvx2()) {
      SampleBlendRowAvx2(b, g.width, rc.data(), nullptr);
      ASSERT_EQ(ra, rc) << "row " << y << " (AVX2)";
    }
  }
}

}  // namespace
}  // namespace soi::render::detail
