// Table 3 of vis2002 (prefetching performance) on the built-in gallery: the mean distance from
// the viewer to the surrounding trio of cached images over the mean distance to the surrounding
// trio of all captured images (1.0 is perfect), for walks along the scene's walk path at 0.25,
// 0.5 and 1.0 m/s with 256, 512 and 1024 px images read at 40 MB/s, a cache of 256 MB of
// decoded images, each fetch charged its read and its decode.
//
// Capture: a zigzag of viewpoints over the walkable floor. Blob sizes and decode times: measured
// here on a real container: the simulator renders 8 gallery frames at each resolution and
// host/sea compresses them as `soi compress` does (the proxy-warp predictor when the build has
// it); the means of its reference and residual blobs are used, and the median time of
// SeaDecoder's reference decode and residual decode (decode, prediction from the decoded
// reference, residual add) over its nodes. Tree: the sea's own (sea::BuildTree over the zigzag,
// references every 5th level, each residual's reference an ancestor), its blobs written as a real
// file (header and CRC per blob) read back with pread. Memory: every cached stored node holds its
// decoded RGB image (size x size x 3 bytes); the budget counts those. Time: a virtual clock that
// the reader moves by bytes / rate on every read and the decode then moves by the measured
// decode time of the node's kind (read and decode run one after the other on the prefetching
// thread, as in Prefetcher), so bandwidth and decoding are modelled without waiting; frames are
// evaluated at 30 Hz of that clock with exactly the fetches finished by then. The walk starts
// once the cut has caught up at its first point (the cached triangle there is the finest).
//
// Usage: prefetch_table3_bench [--out DIR] [--budget-mb MB] [--spacing M] [--rate MBps]
//                              [--predictor proxy-warp|differencing] [--decode-scale X]
//        --decode-scale multiplies the measured decode times (0: decoding free, the old model)
// Writes DIR/prefetch_table3.json and DIR/prefetch_table3.svg (table and the metric along the
// walk).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "prefetch_tree_util.hpp"
#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/common/navspace/delaunay2.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/prefetch/prefetcher.hpp"
#include "soi/host/sea/container.hpp"
#include "soi/host/sea/sea.hpp"
#include "soi/host/sea/tree.hpp"
#include "soi/hw_sim/cart_physics.hpp"
#include "soi/hw_sim/frames/frame_stream.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace fs = std::filesystem;
using namespace soi;
using prefetch::Cut;

namespace {

struct Args {
  fs::path out = ".";
  double budget_mb = 256;
  double spacing = 0.1;
  double rate_mbps = 40;
  std::string predictor = "proxy-warp";
  double decode_scale = 1;
};

struct Sizes {
  double reference = 0, residual = 0;                    // mean blob bytes
  double reference_decode_s = 0, residual_decode_s = 0;  // median decode times, measured
  std::uint64_t decoded_bytes = 0;                       // one decoded image in memory
  std::string predictor;
  int references = 0, residuals = 0;
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Mean reference and residual blob sizes and median decode times of a real container: a 4 x 2
// grid of gallery frames `spacing` apart rendered by the simulator at `size` px and compressed
// by host/sea with its default options and the given predictor.
Result<Sizes> MeasureContainer(const scene::Scene& scene, int size, double spacing,
                               const geom::Vec2d& at, sea::PredictorKind predictor) {
  SOI_ASSIGN_OR_RETURN(auto renderer, sim::SceneRenderer::Create(scene));
  sea::CompressInput in;
  in.camera = camera::NominalParaboloidSpec(size, size);
  SOI_ASSIGN_OR_RETURN(auto cam, camera::CreateCameraModel(in.camera));
  sim::RenderOptions opt;
  opt.threads = 2;
  opt.read_noise = 0.004;
  const sim::CartGeometry g;
  std::vector<image::Image> frames;
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 4; ++i) {
      const geom::SE3d pose =
          sim::CameraPoseOf(g, {at.x() + i * spacing, at.y() + j * spacing, 0.0});
      sim::RenderedFrame f;
      SOI_RETURN_IF_ERROR(renderer->Render(*cam, pose, opt, &f));
      in.poses.push_back(pose);
      in.frame_numbers.push_back(in.frame_numbers.size());
      frames.push_back(f.rgb);
    }
  }
  in.load = [&frames](std::size_t i) -> Result<image::Image> { return frames.at(i); };
  in.proxy = scene.proxy;
  const fs::path path = fs::temp_directory_path() / ("soi_prefetch_sizes_" + std::to_string(size) +
                                                     "_" + std::to_string(::getpid()) + ".soi");
  sea::CompressOptions co;
  co.predictor = predictor;
  SOI_ASSIGN_OR_RETURN(auto summary, sea::Compress(in, co, path));
  SOI_ASSIGN_OR_RETURN(auto file, sea::SeaFile::Open(path));
  const sea::SeaDirectory& dir = file->directory();
  SOI_ASSIGN_OR_RETURN(auto decoder, sea::SeaDecoder::Create(dir));
  Sizes s;
  s.predictor = summary.predictor;
  s.decoded_bytes = static_cast<std::uint64_t>(size) * static_cast<std::uint64_t>(size) * 3;
  std::vector<double> ref_t, res_t;
  // Three rounds over every stored node; the medians resist a busy machine's outliers.
  for (int round = 0; round < 3; ++round) {
    for (std::size_t k = 0; k < dir.nodes().size(); ++k) {
      const sea::SeaNode& n = dir.nodes()[k];
      if (n.blob == sea::kNoNode) continue;
      const auto node = static_cast<std::int32_t>(k);
      SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> blob, file->ReadBlob(n.blob));
      if (n.tree.kind == sea::NodeKind::kReference) {
        const auto t0 = std::chrono::steady_clock::now();
        SOI_ASSIGN_OR_RETURN(image::Image img, decoder->DecodeReference(node, blob));
        ref_t.push_back(
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        if (round == 0) {
          s.reference += static_cast<double>(blob.size());
          ++s.references;
        }
      } else if (n.tree.kind == sea::NodeKind::kResidual) {
        // The reference is resident in the cut (an ancestor), so only the residual is paid.
        SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> rb,
                             file->ReadBlob(dir.node(n.tree.image_node).blob));
        SOI_ASSIGN_OR_RETURN(image::Image ref, decoder->DecodeReference(n.tree.image_node, rb));
        const auto t0 = std::chrono::steady_clock::now();
        SOI_ASSIGN_OR_RETURN(image::Image img, decoder->DecodeResidual(node, ref, blob));
        res_t.push_back(
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        if (round == 0) {
          s.residual += static_cast<double>(blob.size());
          ++s.residuals;
        }
      }
    }
  }
  std::error_code ec;
  fs::remove(path, ec);
  if (s.references == 0 || s.residuals == 0)
    return Internal("the size container has no reference or residual");
  s.reference /= s.references;
  s.residual /= s.residuals;
  s.reference_decode_s = Median(ref_t);
  s.residual_decode_s = Median(res_t);
  return s;
}

// The sea's tree (half-edge collapses of the viewpoints' Delaunay triangulation) with blobs of
// the measured sizes for its references and residuals.
Result<prefetch::PrefetchTree> SeaTree(const std::vector<geom::Vec2d>& vp, const Sizes& sizes) {
  sea::TreeOptions o;
  o.levels_per_reference = 5;
  SOI_ASSIGN_OR_RETURN(sea::Tree tree, sea::BuildTree(vp, o));
  prefetch::PrefetchTree out;
  out.root = tree.root;
  for (const sea::TreeNode& n : tree.nodes) {
    prefetch::PrefetchNode p;
    p.parent = n.parent;
    p.children = n.children;
    p.image = n.image;
    p.position = n.position;
    p.bounds = n.bounds;
    if (n.kind != sea::NodeKind::kPlaceholder) {
      p.blob.size = prefetch::testing::kBlobHeader +
                    static_cast<std::uint64_t>(
                        n.kind == sea::NodeKind::kReference ? sizes.reference : sizes.residual);
      p.memory = sizes.decoded_bytes;
    }
    if (n.kind == sea::NodeKind::kResidual) p.reference = n.image_node;
    out.nodes.push_back(p);
  }
  return out;
}

// Boustrophedon rows `spacing` apart over the walkable floor, a viewpoint every `spacing`.
std::vector<geom::Vec2d> Zigzag(const scene::Scene& scene, double spacing) {
  scene::FloorPlan plan(scene);
  const auto box = plan.Bounds();
  std::vector<geom::Vec2d> out;
  int row = 0;
  for (double y = box.min().y() + spacing / 2; y < box.max().y(); y += spacing, ++row) {
    std::vector<geom::Vec2d> line;
    for (double x = box.min().x() + spacing / 2; x < box.max().x(); x += spacing) {
      if (plan.IsWalkable({x, y})) line.emplace_back(x, y);
    }
    if (row % 2 == 1) std::reverse(line.begin(), line.end());
    out.insert(out.end(), line.begin(), line.end());
  }
  return out;
}

struct Walk {
  std::vector<geom::Vec2d> points;
  std::vector<double> along;  // arc length at each point
  double length() const { return along.back(); }
  // Position and unit direction at arc length s.
  void At(double s, geom::Vec2d* p, geom::Vec2d* dir) const {
    s = std::clamp(s, 0.0, length());
    std::size_t i = 1;
    while (i + 1 < points.size() && along[i] < s) ++i;
    const geom::Vec2d d = points[i] - points[i - 1];
    const double len = d.norm();
    *dir = len > 0 ? geom::Vec2d(d / len) : geom::Vec2d(1, 0);
    const double t = len > 0 ? (s - along[i - 1]) / len : 0;
    *p = points[i - 1] + std::clamp(t, 0.0, 1.0) * d;
  }
};

struct RunResult {
  int size = 0;
  double speed = 0;
  double ratio = 0;
  std::uint64_t frames = 0, frames_without_triple = 0, frames_outside_capture = 0;
  // Of the frames without a triple: within 0.2 m of the capture's hull, and the largest distance
  // the cut's triangulation clamped the viewer by (outside the hull of the cached images).
  std::uint64_t misses_near_hull = 0;
  double miss_clamp_m = 0;
  double startup_s = 0;
  std::uint64_t bytes_read = 0, fetched = 0, evicted = 0, load_errors = 0;
  std::uint64_t decodes = 0;
  double decode_s = 0, read_s = 0, walk_s = 0;  // virtual time decoding, reading, walking
  double mean_cached = 0, mean_all = 0;
  std::vector<double> series;  // per frame ratio of trio distances (decimated)
};

// The convex hull of the viewpoints, counter-clockwise (monotone chain).
std::vector<geom::Vec2d> Hull(std::vector<geom::Vec2d> p) {
  std::sort(p.begin(), p.end(), [](const geom::Vec2d& a, const geom::Vec2d& b) {
    return a.x() != b.x() ? a.x() < b.x() : a.y() < b.y();
  });
  auto cross = [](const geom::Vec2d& o, const geom::Vec2d& a, const geom::Vec2d& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  std::vector<geom::Vec2d> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k > 0 ? k - 1 : 0);
  return h;
}

double DistanceToPolygon(const std::vector<geom::Vec2d>& poly, const geom::Vec2d& q) {
  double best = 1e300;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const geom::Vec2d& a = poly[i];
    const geom::Vec2d& b = poly[(i + 1) % poly.size()];
    const geom::Vec2d ab = b - a;
    const double t =
        ab.squaredNorm() > 0 ? std::clamp((q - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0;
    best = std::min(best, (a + t * ab - q).norm());
  }
  return best;
}

double TrioDistance(const geom::Vec2d& q, const std::vector<geom::Vec2d>& vp,
                    const std::array<std::uint32_t, 3>& ids, int n) {
  if (n <= 0) return 0;
  double s = 0;
  for (int k = 0; k < n; ++k) s += (vp[ids[static_cast<std::size_t>(k)]] - q).norm();
  return s / n;
}

Result<RunResult> RunWalk(const prefetch::PrefetchTree& tree, const fs::path& file,
                          const std::vector<geom::Vec2d>& vp, const nav::Delaunay2& all,
                          const Walk& walk, double speed, const Args& args, int size,
                          const Sizes& sizes) {
  const std::vector<geom::Vec2d> hull = Hull(vp);
  ManualClock clock;
  SOI_ASSIGN_OR_RETURN(auto reader,
                       prefetch::BandwidthReader::Open(file, {args.rate_mbps * 1e6, true}, clock));
  prefetch::CutOptions o;
  o.budget_mb = args.budget_mb;
  RunResult r;
  // The blob is checked (header, CRC) and the decode charged to the clock after the read, by the
  // node's kind; a residual without its reference fails (it never does: the cut holds it).
  const auto ref_ns = static_cast<std::int64_t>(sizes.reference_decode_s * args.decode_scale * 1e9);
  const auto res_ns = static_cast<std::int64_t>(sizes.residual_decode_s * args.decode_scale * 1e9);
  prefetch::DecodeFn decode = prefetch::testing::ReferenceCheckingDecoder(tree);
  prefetch::DecodeFn charged =
      [&](std::int32_t node, std::span<const std::uint8_t> bytes,
          const prefetch::DecodedImage& ref) -> Result<prefetch::DecodedImage> {
    const bool residual = tree.nodes[static_cast<std::size_t>(node)].reference != prefetch::kNoNode;
    const std::int64_t dt = residual ? res_ns : ref_ns;
    clock.AdvanceBy(dt);
    r.decode_s += static_cast<double>(dt) * 1e-9;
    ++r.decodes;
    return decode(node, bytes, ref);
  };
  SOI_ASSIGN_OR_RETURN(auto cut, Cut::Create(tree, *reader, charged, o, clock));
  r.size = size;
  r.speed = speed;
  // Start-up: the viewer stands at the start until the cut has caught up there (the cached
  // triangle around it is that of all captured images), at most 10 s; the walk starts then,
  // with the rest of the cut still to come.
  prefetch::ViewerState v;
  geom::Vec2d dir;
  walk.At(0, &v.position, &dir);
  v.view_direction = std::atan2(dir.y(), dir.x());
  cut->Update(v);
  const nav::Location start = all.locate(v.position);
  std::set<std::uint64_t> start_ids(start.ids.begin(), start.ids.begin() + start.size);
  auto caught_up = [&] {
    const prefetch::Surrounding got = cut->Locate(v.position, nullptr);
    return got.inside &&
           std::set<std::uint64_t>(got.images.begin(), got.images.begin() + got.size) == start_ids;
  };
  const std::int64_t startup_end = 10 * kNanosPerSecond;
  while (clock.NowNs() < startup_end && !caught_up() && cut->Step()) {
  }
  r.startup_s = clock.NowSeconds();
  const std::int64_t t0 = clock.NowNs();
  const double frame_s = 1.0 / 30;
  const auto frames = static_cast<std::uint64_t>(walk.length() / speed / frame_s) + 1;
  nav::Locator2 cached_locator(cut->triangulation());
  nav::Locator2 all_locator(all);
  double sum_cached = 0, sum_all = 0;
  ProgressReporter progress(
      "walk " + std::to_string(size) + " px at " + std::to_string(speed).substr(0, 4) + " m/s",
      static_cast<std::int64_t>(frames));
  std::uint64_t frame = 0;
  auto frame_time = [&](std::uint64_t k) {
    return t0 + static_cast<std::int64_t>(std::llround(k * frame_s * 1e9));
  };
  auto viewer_at = [&](std::uint64_t k) {
    prefetch::ViewerState s;
    geom::Vec2d d;
    walk.At(speed * k * frame_s, &s.position, &d);
    s.velocity = speed * d;
    s.view_direction = std::atan2(d.y(), d.x());
    return s;
  };
  cut->Update(viewer_at(0));
  while (frame < frames) {
    // Every frame whose time has come sees exactly the reads finished by then.
    while (frame < frames && clock.NowNs() >= frame_time(frame)) {
      const prefetch::ViewerState s = viewer_at(frame);
      const prefetch::Surrounding got = cut->Locate(s.position, &cached_locator);
      const nav::Location want = all_locator.locate(s.position);
      std::array<std::uint32_t, 3> want_ids{};
      for (int k = 0; k < std::min(want.size, 3); ++k) {
        want_ids[static_cast<std::size_t>(k)] =
            static_cast<std::uint32_t>(want.ids[static_cast<std::size_t>(k)]);
      }
      const bool capture_inside = !want.clamped && !want.degenerate;
      const double dc = TrioDistance(s.position, vp, got.images, got.size);
      const double da = TrioDistance(s.position, vp, want_ids, std::min(want.size, 3));
      sum_cached += dc;
      sum_all += da;
      if (!capture_inside) {
        ++r.frames_outside_capture;
      } else if (!got.inside) {
        ++r.frames_without_triple;
        if (DistanceToPolygon(hull, s.position) < 0.2) ++r.misses_near_hull;
        const nav::Location cl = cut->triangulation().locate(s.position);
        r.miss_clamp_m = std::max(r.miss_clamp_m, cl.clamp_distance);
      }
      if (frame % 15 == 0) r.series.push_back(da > 0 ? dc / da : 1.0);
      ++frame;
      progress.Add();
      if (frame < frames) cut->Update(viewer_at(frame));
    }
    if (frame >= frames) break;
    if (!cut->Step()) clock.AdvanceTo(frame_time(frame));
  }
  progress.Finish();
  r.frames = frames;
  r.ratio = sum_all > 0 ? sum_cached / sum_all : 0;
  r.mean_cached = sum_cached / static_cast<double>(frames);
  r.mean_all = sum_all / static_cast<double>(frames);
  const auto st = cut->stats();
  r.bytes_read = st.bytes_read;
  r.fetched = st.nodes_fetched;
  r.evicted = st.nodes_evicted;
  r.load_errors = st.load_errors;
  r.read_s = reader->busy_seconds();
  r.walk_s = clock.NowSeconds() - r.startup_s;
  if (std::string e = cut->CheckInvariants(); !e.empty()) return Internal("cut invariant: " + e);
  return r;
}

const std::map<int, std::array<double, 3>> kPaper = {
    {256, {1.00, 1.04, 1.98}}, {512, {1.03, 1.51, 3.24}}, {1024, {1.38, 2.72, 5.11}}};
const std::array<double, 3> kSpeeds = {0.25, 0.5, 1.0};

void WriteSvg(const fs::path& path, const std::vector<RunResult>& runs, const Args& args) {
  std::ostringstream s;
  const int w = 760, h = 560;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << w << "' height='" << h
    << "' font-family='sans-serif' font-size='13'>\n<rect width='100%' height='100%' "
       "fill='white'/>\n";
  s << "<text x='20' y='24' font-size='16'>Prefetching (vis2002 Table 3) on the gallery: "
       "measured / paper</text>\n";
  s << "<text x='20' y='40' font-size='11'>budget " << args.budget_mb
    << " MB of decoded images, reader " << args.rate_mbps << " MB/s, decode times x "
    << args.decode_scale << " (measured), virtual clock</text>\n";
  s << "<text x='20' y='56'>px</text>";
  for (int j = 0; j < 3; ++j) {
    s << "<text x='" << 90 + j * 150 << "' y='56'>" << kSpeeds[static_cast<std::size_t>(j)]
      << " m/s</text>";
  }
  int row = 0;
  for (int size : {256, 512, 1024}) {
    const int y = 84 + row * 26;
    s << "<text x='20' y='" << y << "'>" << size << "</text>";
    for (int j = 0; j < 3; ++j) {
      for (const auto& r : runs) {
        if (r.size != size || r.speed != kSpeeds[static_cast<std::size_t>(j)]) continue;
        const double paper = kPaper.at(size)[static_cast<std::size_t>(j)];
        s << "<text x='" << 90 + j * 150 << "' y='" << y << "' fill='"
          << (r.ratio <= paper ? "#070" : "#b00") << "'>";
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.2f / %.2f", r.ratio, paper);
        s << buf << "</text>";
      }
    }
    ++row;
  }
  // The metric along the walk (per half second), one line per run.
  const int px = 60, py = 190, pw = 660, ph = 320;
  double ymax = 1.5;
  std::size_t xmax = 1;
  for (const auto& r : runs) {
    for (double v : r.series) ymax = std::max(ymax, v);
    xmax = std::max(xmax, r.series.size());
  }
  ymax = std::min(ymax, 12.0);
  s << "<rect x='" << px << "' y='" << py << "' width='" << pw << "' height='" << ph
    << "' fill='none' stroke='#888'/>\n";
  s << "<text x='" << px << "' y='" << py - 8
    << "'>trio distance ratio along the walk (x: walk fraction)</text>\n";
  for (double t = 1; t <= ymax; t += 1) {
    const double yy = py + ph - (t / ymax) * ph;
    s << "<line x1='" << px << "' x2='" << px + pw << "' y1='" << yy << "' y2='" << yy
      << "' stroke='#eee'/><text x='" << px - 24 << "' y='" << yy + 4 << "'>" << t << "</text>\n";
  }
  const char* colors[] = {"#1b9e77", "#d95f02", "#7570b3"};
  const double dash[] = {0, 4, 1.5};
  for (const auto& r : runs) {
    const int ci = r.size == 256 ? 0 : r.size == 512 ? 1 : 2;
    const int si = r.speed == 0.25 ? 0 : r.speed == 0.5 ? 1 : 2;
    s << "<polyline fill='none' stroke='" << colors[ci] << "' stroke-width='1.2'"
      << (dash[si] > 0 ? " stroke-dasharray='" + std::to_string(dash[si] * 2) + "'" : "")
      << " points='";
    for (std::size_t k = 0; k < r.series.size(); ++k) {
      const double xx =
          px + pw * static_cast<double>(k) / std::max<std::size_t>(1, r.series.size() - 1);
      const double yy = py + ph - std::min(r.series[k], ymax) / ymax * ph;
      s << xx << ',' << yy << ' ';
    }
    s << "'/>\n";
  }
  s << "<text x='" << px << "' y='" << py + ph + 24
    << "'>colour: 256 green, 512 orange, 1024 purple; solid 0.25, dashed 0.5, dotted 1.0 "
       "m/s</text>\n</svg>\n";
  std::ofstream(path) << s.str();
}

}  // namespace

int main(int argc, char** argv) {
  // Lines appear as runs finish, also in a pipe (if the mode cannot be set, they appear later).
  static_cast<void>(std::setvbuf(stdout, nullptr, _IOLBF, 0));
  Args args;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--out") {
      args.out = argv[i + 1];
    } else if (k == "--budget-mb") {
      args.budget_mb = std::stod(argv[i + 1]);
    } else if (k == "--spacing") {
      args.spacing = std::stod(argv[i + 1]);
    } else if (k == "--rate") {
      args.rate_mbps = std::stod(argv[i + 1]);
    } else if (k == "--predictor") {
      args.predictor = argv[i + 1];
    } else if (k == "--decode-scale") {
      args.decode_scale = std::stod(argv[i + 1]);
    } else {
      std::fprintf(stderr, "unknown option %s\n", k.c_str());
      return 2;
    }
  }
  auto scene = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
  if (!scene.ok() || !scene->walk_path) {
    std::fprintf(stderr, "gallery: %s\n", scene.status().ToString().c_str());
    return 1;
  }
  const std::vector<geom::Vec2d> vp = Zigzag(*scene, args.spacing);
  nav::Delaunay2 all;
  {
    std::vector<nav::Sample2> samples;
    for (std::size_t i = 0; i < vp.size(); ++i) samples.push_back({i, vp[i]});
    all.insert(samples);
  }
  Walk walk;
  walk.points = scene->walk_path->points;
  walk.along.push_back(0);
  for (std::size_t i = 1; i < walk.points.size(); ++i) {
    walk.along.push_back(walk.along.back() + (walk.points[i] - walk.points[i - 1]).norm());
  }
  sea::PredictorKind predictor = sea::PredictorKind::kDifferencing;
  if (args.predictor == "proxy-warp") {
    if (!sea::ProxyWarpAvailable() || !scene->proxy) {
      std::fprintf(stderr, "--predictor proxy-warp: not in this build or no proxy in the scene\n");
      return 2;
    }
    predictor = sea::PredictorKind::kProxyWarp;
  } else if (args.predictor != "differencing") {
    std::fprintf(stderr, "--predictor %s: expected proxy-warp or differencing\n",
                 args.predictor.c_str());
    return 2;
  }
  std::printf(
      "gallery: %zu viewpoints on a zigzag %.2f m apart; walk path %.1f m; reader %.0f "
      "MB/s (virtual clock); cache budget %.0f MB of decoded images; decode times x %.2f\n",
      vp.size(), args.spacing, walk.length(), args.rate_mbps, args.budget_mb, args.decode_scale);
  std::error_code ec;
  fs::create_directories(args.out, ec);
  std::vector<RunResult> runs;
  std::map<int, Sizes> sizes;
  bool all_met = true;
  for (int size : {256, 512, 1024}) {
    auto measured = MeasureContainer(*scene, size, args.spacing, walk.points[0], predictor);
    if (!measured.ok()) {
      std::fprintf(stderr, "measuring blob sizes: %s\n", measured.status().ToString().c_str());
      return 1;
    }
    sizes[size] = *measured;
    auto tree = SeaTree(vp, *measured);
    if (!tree.ok()) {
      std::fprintf(stderr, "building the tree: %s\n", tree.status().ToString().c_str());
      return 1;
    }
    const fs::path file =
        fs::temp_directory_path() /
        ("soi_prefetch_table3_" + std::to_string(size) + "_" + std::to_string(::getpid()) + ".bin");
    if (!prefetch::testing::WriteTreeFile(file, *tree)) {
      std::fprintf(stderr, "cannot write %s\n", file.c_str());
      return 1;
    }
    std::printf(
        "%4d px: reference %.1f KB, residual %.1f KB (mean blobs of a sea container of "
        "8 rendered frames, %s predictor); decode %.1f ms a reference, %.1f ms a residual "
        "(median of %d and %d, measured here); decoded image %.2f MB, %.0f fit the budget; "
        "tree %zu nodes, file %.1f MB\n",
        size, measured->reference / 1e3, measured->residual / 1e3, measured->predictor.c_str(),
        measured->reference_decode_s * 1e3, measured->residual_decode_s * 1e3,
        3 * measured->references, 3 * measured->residuals,
        static_cast<double>(measured->decoded_bytes) / 1e6,
        std::floor(args.budget_mb * 1e6 / static_cast<double>(measured->decoded_bytes)),
        tree->nodes.size(), static_cast<double>(fs::file_size(file)) / 1e6);
    for (std::size_t j = 0; j < kSpeeds.size(); ++j) {
      auto r = RunWalk(*tree, file, vp, all, walk, kSpeeds[j], args, size, *measured);
      if (!r.ok()) {
        std::fprintf(stderr, "walk: %s\n", r.status().ToString().c_str());
        fs::remove(file, ec);
        return 1;
      }
      const double paper = kPaper.at(size)[j];
      all_met = all_met && r->ratio <= paper && r->frames_without_triple == 0;
      std::printf(
          "  %4d px %.2f m/s: ratio %.3f (paper %.2f, %s); frames %llu, without a "
          "surrounding triple %llu, outside the capture %llu; start-up %.2f s; read "
          "%.1f MB, fetched %llu, evicted %llu, load errors %llu; walk %.1f s: reading %.1f s, "
          "decoding %.1f s (%llu decodes)\n",
          size, kSpeeds[j], r->ratio, paper, r->ratio <= paper ? "met" : "NOT met",
          static_cast<unsigned long long>(r->frames),
          static_cast<unsigned long long>(r->frames_without_triple),
          static_cast<unsigned long long>(r->frames_outside_capture), r->startup_s,
          static_cast<double>(r->bytes_read) / 1e6, static_cast<unsigned long long>(r->fetched),
          static_cast<unsigned long long>(r->evicted),
          static_cast<unsigned long long>(r->load_errors), r->walk_s, r->read_s, r->decode_s,
          static_cast<unsigned long long>(r->decodes));
      if (r->frames_without_triple > 0) {
        std::printf(
            "    frames without a triple: %llu within 0.2 m of the capture's hull; the cached "
            "images' hull missed the viewer by at most %.2e m\n",
            static_cast<unsigned long long>(r->misses_near_hull), r->miss_clamp_m);
      }
      runs.push_back(std::move(r).value());
    }
    fs::remove(file, ec);
  }
  std::printf(
      "\nTable 3 (measured / paper), ratio of mean trio distances:\n  px    0.25 m/s     "
      "0.5 m/s      1.0 m/s\n");
  for (int size : {256, 512, 1024}) {
    std::printf("  %4d", size);
    for (const auto& r : runs) {
      if (r.size == size) {
        std::printf("  %.3f / %.2f", r.ratio,
                    kPaper.at(size)[r.speed == 0.25  ? 0
                                    : r.speed == 0.5 ? 1
                                                     : 2]);
      }
    }
    std::printf("\n");
  }
  std::ofstream json(args.out / "prefetch_table3.json");
  json << "{\n  \"format_version\": 1,\n  \"viewpoints\": " << vp.size()
       << ",\n  \"spacing_m\": " << args.spacing << ",\n  \"walk_length_m\": " << walk.length()
       << ",\n  \"reader_mb_per_s\": " << args.rate_mbps << ",\n  \"budget_mb\": " << args.budget_mb
       << ",\n  \"budget_counts\": \"decoded images\",\n  \"decode_scale\": " << args.decode_scale
       << ",\n  \"clock\": \"virtual\",\n  \"blob_sizes\": {";
  bool first = true;
  for (const auto& [size, s] : sizes) {
    json << (first ? "" : ",") << "\n    \"" << size << "\": {\"reference_bytes\": " << s.reference
         << ", \"residual_bytes\": " << s.residual << ", \"predictor\": \"" << s.predictor
         << "\", \"reference_decode_s\": " << s.reference_decode_s
         << ", \"residual_decode_s\": " << s.residual_decode_s
         << ", \"decoded_image_bytes\": " << s.decoded_bytes << "}";
    first = false;
  }
  json << "\n  },\n  \"runs\": [";
  first = true;
  for (const auto& r : runs) {
    const double paper = kPaper.at(r.size)[r.speed == 0.25 ? 0 : r.speed == 0.5 ? 1 : 2];
    json << (first ? "" : ",") << "\n    {\"size_px\": " << r.size
         << ", \"speed_m_per_s\": " << r.speed << ", \"ratio\": " << r.ratio
         << ", \"paper\": " << paper << ", \"met\": " << (r.ratio <= paper ? "true" : "false")
         << ", \"frames\": " << r.frames
         << ", \"frames_without_triple\": " << r.frames_without_triple
         << ", \"frames_outside_capture\": " << r.frames_outside_capture
         << ", \"startup_s\": " << r.startup_s
         << ", \"mean_trio_distance_cached_m\": " << r.mean_cached
         << ", \"mean_trio_distance_all_m\": " << r.mean_all << ", \"bytes_read\": " << r.bytes_read
         << ", \"nodes_fetched\": " << r.fetched << ", \"nodes_evicted\": " << r.evicted
         << ", \"load_errors\": " << r.load_errors << ", \"decodes\": " << r.decodes
         << ", \"decode_s\": " << r.decode_s << ", \"read_s\": " << r.read_s
         << ", \"walk_s\": " << r.walk_s << "}";
    first = false;
  }
  json << "\n  ]\n}\n";
  WriteSvg(args.out / "prefetch_table3.svg", runs, args);
  std::printf(
      "wrote %s and %s; every cell at or below the paper with no frame missing its "
      "triple: %s\n",
      (args.out / "prefetch_table3.json").c_str(), (args.out / "prefetch_table3.svg").c_str(),
      all_met ? "yes" : "no");
  return 0;
}
