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
// walk); DIR defaults to artifacts/bench/prefetch_table3_bench in the build tree.
#include <unistd.h>

#include <CLI/CLI.hpp>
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

#include "bench_out_dir.hpp"
#include "prefetch_table3_common.hpp"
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
  fs::path out = bench::DefaultOutDir();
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

// The decode of the model: the blob checked (header, CRC, a residual's reference resident), the
// node kind's measured decode time charged to the virtual clock.
prefetch::DecodeFn ChargedDecode(const prefetch::PrefetchTree& tree, const Sizes& sizes,
                                 double scale, ManualClock& clock, bench::RunResult& r) {
  const auto ref_ns = static_cast<std::int64_t>(sizes.reference_decode_s * scale * 1e9);
  const auto res_ns = static_cast<std::int64_t>(sizes.residual_decode_s * scale * 1e9);
  prefetch::DecodeFn decode = prefetch::testing::ReferenceCheckingDecoder(tree);
  return [&tree, &clock, &r, ref_ns, res_ns, decode](
             std::int32_t node, std::span<const std::uint8_t> bytes,
             const prefetch::DecodedImage& ref) -> Result<prefetch::DecodedImage> {
    const bool residual = tree.nodes[static_cast<std::size_t>(node)].reference != prefetch::kNoNode;
    const std::int64_t dt = residual ? res_ns : ref_ns;
    clock.AdvanceBy(dt);
    r.decode_s += static_cast<double>(dt) * 1e-9;
    ++r.decodes;
    return decode(node, bytes, ref);
  };
}

}  // namespace

int main(int argc, char** argv) {
  // Lines appear as runs finish, also in a pipe (if the mode cannot be set, they appear later).
  static_cast<void>(std::setvbuf(stdout, nullptr, _IOLBF, 0));
  Args args;
  CLI::App app{
      "Table 3 of the sea-of-images paper (the prefetcher's cut against walking speed) on "
      "the simulator's gallery, the blob sizes and decode times measured on its images"};
  std::string out = args.out.string();
  app.add_option("--out", out, "output folder (JSON, SVG)")->capture_default_str();
  app.add_option("--budget-mb", args.budget_mb, "the prefetcher's memory budget (MB)")
      ->capture_default_str();
  app.add_option("--spacing", args.spacing, "capture spacing (m)")->capture_default_str();
  app.add_option("--rate", args.rate_mbps, "the reader's rate (MB/s)")->capture_default_str();
  app.add_option("--predictor", args.predictor,
                 "the residuals' predictor: proxy-warp or differencing")
      ->capture_default_str();
  app.add_option("--decode-scale", args.decode_scale,
                 "multiplies the measured decode times (0: decoding free, the old model)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  args.out = out;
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
  const bench::Walk walk(scene->walk_path->points);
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
  std::vector<std::pair<std::string, bench::RunResult>> runs;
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
    for (const double speed : bench::kSpeeds) {
      auto r = bench::RunVirtualWalk(
          *tree, file, vp, all, walk, speed, size, args.budget_mb, args.rate_mbps,
          [&](ManualClock& clock, bench::RunResult& res) {
            return ChargedDecode(*tree, *measured, args.decode_scale, clock, res);
          });
      if (!r.ok()) {
        std::fprintf(stderr, "walk: %s\n", r.status().ToString().c_str());
        fs::remove(file, ec);
        return 1;
      }
      all_met = all_met && r->met();
      r->Print("model");
      runs.emplace_back("model", std::move(r).value());
    }
    fs::remove(file, ec);
  }
  std::printf("\nTable 3 (measured / paper), ratio of mean trio distances:\n");
  for (const auto& [label, r] : runs) {
    std::printf("  %4d px %.2f m/s  %.3f / %.2f\n", r.size, r.speed, r.ratio,
                bench::PaperCell(r.size, r.speed));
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
  for (const auto& [label, r] : runs) {
    json << (first ? "" : ",") << "\n    " << r.Json("virtual");
    first = false;
  }
  json << "\n  ]\n}\n";
  bench::WriteTable3Svg(args.out / "prefetch_table3.svg", runs,
                        "Prefetching (vis2002 Table 3) on the gallery: measured / paper, a model",
                        "budget " + std::to_string(static_cast<int>(args.budget_mb)) +
                            " MB of decoded images, "
                            "reader " +
                            std::to_string(static_cast<int>(args.rate_mbps)) +
                            " MB/s, decode times measured and charged to a virtual clock");
  std::printf(
      "wrote %s and %s; every cell at or below the paper with no frame missing its "
      "triple: %s\n",
      (args.out / "prefetch_table3.json").c_str(), (args.out / "prefetch_table3.svg").c_str(),
      all_met ? "yes" : "no");
  return 0;
}
