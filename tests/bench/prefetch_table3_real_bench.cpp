// Table 3 of vis2002 (prefetching performance) on real containers: each written by `soi compress`
// (its default codec) from a capture at the paper's density, walked by the real Prefetcher on its
// own thread, its reads pread from the file at the paced rate (BandwidthReader on the steady
// clock: it sleeps) and its decodes the container's own (SeaDecoder: JPEG XL, the proxy-warp
// prediction, the residual add) on this machine, while the viewer moves at 30 frames a second of
// wall-clock time and takes whatever the cut holds at each frame. Beside each real walk, the same
// container in the model: the cut on a virtual clock that the reader moves by bytes / rate and
// each decode by its own measured duration, with no thread and no waiting (labelled "model").
//
// Metric (the paper's): over all frames, the mean distance from the viewer to its triangle of
// cached images over the mean distance to its triangle of all captured images (1.0: perfect);
// and the paper's requirement ("at any location within the walkable space we always have a set of
// surrounding images"): frames without a surrounding triple of cached images, expected 0.
//
// Usage: prefetch_table3_real_bench --sea SIZE=FILE [--sea SIZE=FILE ...] [--out DIR]
//          [--walk "x,y x,y ..."] [--budget-mb MB] [--rate MBps] [--no-model] [--speeds a,b,c]
//          [--fetch-threads N]   (the real prefetcher's read-and-decode threads; default 2)
//   SIZE is the row of the table (256, 512 or 1024); the walk defaults to a loop around the
//   middle half of the capture's bounding box. Writes DIR/prefetch_table3_real.json and .svg;
//   DIR defaults to artifacts/bench/prefetch_table3_real_bench in the build tree.
// scripts/bench-table3 makes the containers (a zigzag over the gallery's cabinet) and runs this.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench_out_dir.hpp"
#include "prefetch_table3_common.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/host/prefetch/prefetch_source.hpp"
#include "soi/host/prefetch/prefetcher.hpp"
#include "soi/host/prefetch/sea_tree.hpp"
#include "soi/host/sea/container.hpp"
#include "soi/host/sea/sea.hpp"

namespace fs = std::filesystem;
using namespace soi;

namespace {

struct Args {
  fs::path out = bench::DefaultOutDir();
  std::map<int, fs::path> seas;
  std::vector<geom::Vec2d> walk;
  double budget_mb = 256;
  double rate_mbps = 40;
  bool model = true;
  int fetch_threads = prefetch::PrefetcherOptions{}.fetch_threads;
  std::vector<double> speeds{bench::kSpeeds.begin(), bench::kSpeeds.end()};
};

// A container opened for the walks: its directory, decoder and every captured image's viewpoint.
struct Sea {
  fs::path path;
  std::unique_ptr<sea::SeaFile> file;
  std::unique_ptr<sea::SeaDecoder> decoder;
  std::vector<geom::Vec2d> vp;  // by captured image index
  nav::Delaunay2 all;
  int width = 0;
};

Result<Sea> OpenSea(const fs::path& path) {
  Sea s;
  s.path = path;
  SOI_ASSIGN_OR_RETURN(s.file, sea::SeaFile::Open(path));
  const sea::SeaDirectory& dir = s.file->directory();
  SOI_ASSIGN_OR_RETURN(s.decoder, sea::SeaDecoder::Create(dir));
  s.width = static_cast<int>(dir.header().width);
  bench::CaptureViewpoints(dir, &s.vp, &s.all);
  return s;
}

// The sea's decode, timed: each call's duration is added to the result (and, in the model,
// charged to the virtual clock).
prefetch::DecodeFn TimedDecode(const Sea& s, bench::RunResult& r, ManualClock* clock) {
  const sea::SeaDirectory& dir = s.file->directory();
  prefetch::DecodeFn decode =
      prefetch::SeaBlobDecoder(dir, prefetch::SeaImageDecoder(dir, *s.decoder));
  auto mutex = std::make_shared<std::mutex>();  // the fetch threads decode at once
  return [decode, &r, clock, mutex](
             std::int32_t node, std::span<const std::uint8_t> bytes,
             const prefetch::DecodedImage& ref) -> Result<prefetch::DecodedImage> {
    const auto t0 = std::chrono::steady_clock::now();
    Result<prefetch::DecodedImage> out = decode(node, bytes, ref);
    const auto ns =
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0)
            .count();
    std::lock_guard lock(*mutex);
    if (clock != nullptr) clock->AdvanceBy(ns);
    r.decode_s += static_cast<double>(ns) * 1e-9;
    ++r.decodes;
    return out;
  };
}

// One walk on the wall clock with the real prefetching thread.
Result<bench::RunResult> RunRealWalk(const Sea& s, const bench::Walk& walk, double speed, int size,
                                     const Args& args) {
  bench::RunResult r;
  r.size = size;
  r.speed = speed;
  const std::vector<geom::Vec2d> hull = bench::Hull(s.vp);
  const sea::SeaDirectory& dir = s.file->directory();
  Clock& clock = SteadyClock::Instance();
  SOI_ASSIGN_OR_RETURN(
      auto reader, prefetch::BandwidthReader::Open(s.path, {args.rate_mbps * 1e6, false}, clock));
  prefetch::BandwidthReader* reader_view = reader.get();
  prefetch::PrefetcherOptions po;
  po.cut.budget_mb = args.budget_mb;
  po.fetch_threads = args.fetch_threads;
  SOI_ASSIGN_OR_RETURN(
      auto pf, prefetch::Prefetcher::Create(prefetch::FromSeaDirectory(dir), std::move(reader),
                                            TimedDecode(s, r, nullptr), po, clock));
  auto locator = pf->NewLocator();
  nav::Locator2 all_locator(s.all);
  const prefetch::ViewerState v0 = walk.ViewerAt(0, 0);
  r.startup_s = bench::WaitForStart(*pf, v0, s.all, *locator);
  const double frame_s = 1.0 / 30;
  const auto frames = static_cast<std::uint64_t>(walk.length() / speed / frame_s) + 1;
  ProgressReporter progress(
      "real walk " + std::to_string(size) + " px at " + std::to_string(speed).substr(0, 4) + " m/s",
      static_cast<std::int64_t>(frames));
  const auto t0 = std::chrono::steady_clock::now();
  for (std::uint64_t k = 0; k < frames; ++k) {
    const auto due = t0 + std::chrono::nanoseconds(
                              static_cast<std::int64_t>(static_cast<double>(k) * frame_s * 1e9));
    std::this_thread::sleep_until(due);
    if (std::chrono::steady_clock::now() - due > std::chrono::duration<double>(frame_s))
      ++r.late_frames;
    const prefetch::ViewerState v = walk.ViewerAt(static_cast<double>(k) * frame_s, speed);
    pf->SetViewer(v);
    const prefetch::Prefetcher::Frame f = pf->Acquire(v.position, locator.get());
    // The cut's triangulation is the prefetching thread's; its miss distance is not scored here.
    r.Score(v.position, f.surrounding(), all_locator.locate(v.position), s.vp, hull, nullptr);
    progress.Add();
  }
  progress.Finish();
  r.walk_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const prefetch::CutStats st = pf->stats();
  r.read_s = reader_view->busy_seconds();
  const std::string broken = pf->CheckInvariants();
  pf.reset();  // joins the prefetching thread: its decode counts in `r` are final
  r.Finish(st);
  if (!broken.empty()) return Internal("cut invariant: " + broken);
  if (st.load_errors > 0) std::printf("    load errors: %s\n", st.last_error.c_str());
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  static_cast<void>(std::setvbuf(stdout, nullptr, _IOLBF, 0));
  Args args;
  CLI::App app{
      "Table 3 of the sea-of-images paper on containers of `soi compress` at the paper's "
      "density (scripts/bench-table3 makes them): the prefetcher's cut on walks at "
      "each speed"};
  std::string out = args.out.string(), walk_text, speeds_text;
  std::vector<std::string> seas;
  app.add_option("--out", out, "output folder (JSON, SVG)")->capture_default_str();
  app.add_option("--sea", seas, "SIZE=FILE: a container whose images are SIZE px (repeatable)");
  app.add_option("--walk", walk_text,
                 "the walk: \"x,y x,y ...\" (default: a loop around the middle half of the "
                 "capture's bounding box)");
  app.add_option("--budget-mb", args.budget_mb, "the prefetcher's memory budget (MB)")
      ->capture_default_str();
  app.add_option("--rate", args.rate_mbps, "the link's rate (MB/s)")->capture_default_str();
  app.add_option("--fetch-threads", args.fetch_threads, "the prefetcher's read-and-decode threads")
      ->capture_default_str();
  bool no_model = false;
  app.add_flag("--no-model", no_model, "leave out the model run beside the real one");
  app.add_option("--speeds", speeds_text, "walking speeds, comma separated (m/s)");
  CLI11_PARSE(app, argc, argv);
  args.out = out;
  args.model = !no_model;
  if (const Status st = bench::ParseSeaArgs(seas, &args.seas); !st.ok()) {
    std::fprintf(stderr, "%s\n", st.message().c_str());
    return 2;
  }
  if (!walk_text.empty()) {
    auto w = bench::ParseWalk(walk_text);
    if (!w.ok()) {
      std::fprintf(stderr, "%s\n", w.status().message().c_str());
      return 2;
    }
    args.walk = *w;
  }
  if (!speeds_text.empty()) {
    args.speeds.clear();
    std::istringstream in(speeds_text);
    for (std::string t; std::getline(in, t, ',');) {
      try {
        args.speeds.push_back(std::stod(t));
      } catch (const std::exception&) {
        std::fprintf(stderr, "--speeds %s: '%s' is not a number\n", speeds_text.c_str(), t.c_str());
        return 2;
      }
    }
  }
  if (args.seas.empty()) {
    std::fprintf(stderr,
                 "expected at least one --sea SIZE=FILE (scripts/bench-table3 makes them)\n");
    return 2;
  }
  std::error_code ec;
  fs::create_directories(args.out, ec);
  std::vector<std::pair<std::string, bench::RunResult>> runs;
  bool all_met = true;
  std::ostringstream seas_json;
  for (const auto& [size, path] : args.seas) {
    auto s = OpenSea(path);
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.status().ToString().c_str());
      return 1;
    }
    if (s->width != size) {
      std::fprintf(stderr, "--sea %d=%s: the container's images are %d px wide\n", size,
                   path.c_str(), s->width);
      return 2;
    }
    if (args.walk.empty()) args.walk = bench::DefaultWalk(s->vp);
    const bench::Walk walk(args.walk);
    const sea::SeaDirectory& dir = s->file->directory();
    std::size_t refs = 0, residuals = 0;
    for (const sea::SeaNode& n : dir.nodes()) {
      refs += n.tree.kind == sea::NodeKind::kReference;
      residuals += n.tree.kind == sea::NodeKind::kResidual;
    }
    const double decoded_mb = static_cast<double>(size) * size * 3 / 1e6;
    std::printf(
        "%4d px: %s: %zu images (%zu references, %zu residuals), tree depth %d, file %.1f MB; "
        "decoded image %.2f MB, %.0f fit the %.0f MB budget; walk %.1f m; reader %.0f MB/s\n",
        size, path.c_str(), s->vp.size(), refs, residuals, prefetch::TreeDepth(dir),
        static_cast<double>(fs::file_size(path)) / 1e6, decoded_mb,
        std::floor(args.budget_mb / decoded_mb), args.budget_mb, walk.length(), args.rate_mbps);
    seas_json << (seas_json.tellp() > 0 ? "," : "") << "\n    \"" << size << "\": {\"file\": \""
              << fs::path(path).filename().string() << "\", \"images\": " << s->vp.size()
              << ", \"references\": " << refs << ", \"residuals\": " << residuals
              << ", \"depth\": " << prefetch::TreeDepth(dir)
              << ", \"file_bytes\": " << fs::file_size(path) << "}";
    for (const double speed : args.speeds) {
      auto real = RunRealWalk(*s, walk, speed, size, args);
      if (!real.ok()) {
        std::fprintf(stderr, "real walk: %s\n", real.status().ToString().c_str());
        return 1;
      }
      real->Print("real ");
      all_met = all_met && real->met();
      runs.emplace_back("real", std::move(real).value());
      if (!args.model) continue;
      auto model = bench::RunVirtualWalk(
          prefetch::FromSeaDirectory(dir), path, s->vp, s->all, walk, speed, size, args.budget_mb,
          args.rate_mbps,
          [&](ManualClock& clock, bench::RunResult& r) { return TimedDecode(*s, r, &clock); });
      if (!model.ok()) {
        std::fprintf(stderr, "model walk: %s\n", model.status().ToString().c_str());
        return 1;
      }
      model->Print("model");
      runs.emplace_back("model", std::move(model).value());
    }
  }
  std::printf(
      "\nTable 3 (measured / paper), ratio of mean trio distances; frames without a "
      "surrounding triple:\n");
  for (const auto& [label, r] : runs) {
    std::printf("  %-5s %4d px %.2f m/s  %.3f / %.2f  %llu\n", label.c_str(), r.size, r.speed,
                r.ratio, bench::PaperCell(r.size, r.speed),
                static_cast<unsigned long long>(r.frames_without_triple));
  }
  const fs::path json_path = args.out / "prefetch_table3_real.json";
  std::ofstream json(json_path);
  json << "{\n  \"format_version\": 1,\n  \"reader_mb_per_s\": " << args.rate_mbps
       << ",\n  \"budget_mb\": " << args.budget_mb
       << ",\n  \"budget_counts\": \"decoded images\",\n  \"walk_length_m\": "
       << bench::Walk(args.walk).length() << ",\n  \"seas\": {" << seas_json.str()
       << "\n  },\n  \"runs\": [";
  bool first = true;
  for (const auto& [label, r] : runs) {
    json << (first ? "" : ",") << "\n    " << r.Json(label == "real" ? "wall" : "virtual");
    first = false;
  }
  json << "\n  ]\n}\n";
  bench::WriteTable3Svg(
      args.out / "prefetch_table3_real.svg", runs,
      "Prefetching (vis2002 Table 3), real containers: measured / paper",
      "budget " + std::to_string(static_cast<int>(args.budget_mb)) +
          " MB of decoded images, reader " + std::to_string(static_cast<int>(args.rate_mbps)) +
          " MB/s paced preads; real: prefetching thread, wall clock; model: virtual clock");
  std::printf(
      "wrote %s and %s; every real cell at or below the paper with no frame missing its "
      "triple: %s\n",
      json_path.c_str(), (args.out / "prefetch_table3_real.svg").c_str(), all_met ? "yes" : "no");
  return 0;
}
