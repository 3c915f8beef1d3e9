// The load test of a served sea (docs/serving.md): Debian's nginx, started here on a free
// loopback port with the repo's server block, serves published seas to N headless walkers at
// once. Each walker is what `soi walk URL` runs without its window: its own HTTP reader (its own
// connections), the container's directory read over HTTP, the real Prefetcher with its fetch
// threads, and a viewer that walks the path in real time at 30 frames a second, each walker
// starting at another point of the loop. Per walker: the Table 3 measure of vis2002 (the mean
// distance to the cut's triangle over that to all images' triangle) and the frames without a
// surrounding triple; for the server: bytes/s and requests/s from its access log, and the CPU
// its processes used (/proc).
//
// The walkers check every blob's CRC but do not decode it: on one 2-core machine a hundred
// walkers' JPEG XL decodes would measure this machine's CPU, not the server; a walker's decode
// is a client's own cost, measured per client by prefetch_table3_real_bench. The cut's budget
// still counts each node at its decoded size, so the walkers fetch what a decoding walker would.
//
// Usage: sea_load --sea SIZE=FILE [--sea SIZE=FILE ...] [--walkers 1,10,50,100]
//          [--speeds 0.5,1.0] [--seconds S] [--budget-mb MB] [--workers N] [--out DIR]
//          [--walk "x,y x,y ..."] [--fetch-threads N] [--expect-no-misses]
// Writes DIR/sea_load.json and DIR/sea_load.svg (DIR defaults to
// artifacts/bench/sea_load in the build tree). scripts/load-test runs the full sweep on seas at
// the paper's density; ctest's `load` label runs a short sample.
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench_out_dir.hpp"
#include "prefetch_table3_common.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/host/prefetch/prefetcher.hpp"
#include "soi/host/prefetch/sea_tree.hpp"
#include "soi/host/report/html.hpp"
#include "soi/host/sea/container.hpp"
#include "soi/host/serve/http_source.hpp"
#include "soi/host/serve/nginx.hpp"
#include "soi/host/serve/publish.hpp"

namespace fs = std::filesystem;
using namespace soi;

namespace {

struct Args {
  fs::path out = bench::DefaultOutDir();
  std::map<int, fs::path> seas;
  std::vector<int> walkers{1, 10, 50, 100};
  std::vector<double> speeds{1.0};
  double seconds = 20;
  double budget_mb = 256;
  int workers = 2;
  int fetch_threads = 2;
  std::vector<geom::Vec2d> walk;
};

// What every walker of one sea shares, read once from the local file: the viewpoints, the
// triangulation of all images (the metric's denominator) and the capture's hull.
struct SeaInfo {
  int size = 0;
  std::string url;
  std::vector<geom::Vec2d> vp;
  nav::Delaunay2 all;
  std::vector<geom::Vec2d> hull;
  std::vector<geom::Vec2d> walk;
};

struct WalkerResult {
  bench::RunResult run;
  sea::ByteSourceStats http;
  std::string error;
};

struct Cell {
  int size = 0, walkers = 0;
  double speed = 0, wall_s = 0;
  std::vector<WalkerResult> results;
  serve::AccessLogSummary log;
  double server_cpu_s = 0, client_cpu_s = 0;
  // Summaries over the walkers that ran.
  int failed = 0, with_misses = 0;
  std::uint64_t frames = 0, frames_without_triple = 0, late_frames = 0;
  double ratio_mean = 0, ratio_max = 0, per_walker_bytes_s = 0, startup_max_s = 0;
  double bytes_s() const { return log.last_s > log.first_s ? log.bytes_sent / wall_s : 0; }
  double requests_s() const { return wall_s > 0 ? static_cast<double>(log.requests) / wall_s : 0; }
  double server_cores() const { return wall_s > 0 ? server_cpu_s / wall_s : 0; }
};

double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

Result<SeaInfo> ReadSeaInfo(const fs::path& path, int size) {
  SOI_ASSIGN_OR_RETURN(auto file, sea::SeaFile::Open(path));
  const sea::SeaDirectory& dir = file->directory();
  if (static_cast<int>(dir.header().width) != size) {
    return InvalidArgument("--sea " + std::to_string(size) + "=" + path.string() +
                           ": its images are " + std::to_string(dir.header().width) + " px wide");
  }
  SeaInfo s;
  s.size = size;
  bench::CaptureViewpoints(dir, &s.vp, &s.all);
  s.hull = bench::Hull(s.vp);
  return s;
}

// One walker: open the sea by URL, wait at its start for the triangle of all images (at most
// 10 s), then walk the loop from `phase` (0..1 of its length) for `seconds` in real time.
WalkerResult Walk(const SeaInfo& s, double speed, double phase, const Args& args) {
  WalkerResult out;
  bench::RunResult& r = out.run;
  r.size = s.size;
  r.speed = speed;
  serve::HttpOptions http;
  http.max_in_flight = args.fetch_threads;
  auto src = serve::HttpSource::Open(s.url, http);
  if (!src.ok()) {
    out.error = src.status().ToString();
    return out;
  }
  std::shared_ptr<sea::ByteSource> source = std::move(*src);
  auto file = sea::SeaFile::Open(source);
  if (!file.ok()) {
    out.error = file.status().ToString();
    return out;
  }
  const sea::SeaDirectory& dir = (*file)->directory();
  Clock& clock = SteadyClock::Instance();
  auto reader = prefetch::BandwidthReader::Create(source, {0, false}, clock);
  prefetch::PrefetcherOptions po;
  po.cut.budget_mb = args.budget_mb;
  po.fetch_threads = args.fetch_threads;
  auto pf = prefetch::Prefetcher::Create(prefetch::FromSeaDirectory(dir), std::move(*reader),
                                         prefetch::SeaBlobDecoder(dir), po, clock);
  if (!pf.ok()) {
    out.error = pf.status().ToString();
    return out;
  }
  const bench::Walk walk(s.walk);
  const double loop_s = walk.length() / speed;
  auto viewer_at = [&](double t) {
    return walk.ViewerAt(std::fmod(phase * loop_s + t, loop_s), speed);
  };
  auto locator = (*pf)->NewLocator();
  nav::Locator2 all_locator(s.all);
  const prefetch::ViewerState v0 = viewer_at(0);
  r.startup_s = bench::WaitForStart(**pf, v0, s.all, *locator);
  const double frame_s = 1.0 / 30;
  const auto frames = static_cast<std::uint64_t>(args.seconds / frame_s);
  const auto t0 = std::chrono::steady_clock::now();
  for (std::uint64_t k = 0; k < frames; ++k) {
    const auto due = t0 + std::chrono::nanoseconds(
                              static_cast<std::int64_t>(static_cast<double>(k) * frame_s * 1e9));
    std::this_thread::sleep_until(due);
    if (std::chrono::steady_clock::now() - due > std::chrono::duration<double>(frame_s))
      ++r.late_frames;
    const prefetch::ViewerState v = viewer_at(static_cast<double>(k) * frame_s);
    (*pf)->SetViewer(v);
    const prefetch::Prefetcher::Frame f = (*pf)->Acquire(v.position, locator.get());
    r.Score(v.position, f.surrounding(), all_locator.locate(v.position), s.vp, s.hull, nullptr);
  }
  r.walk_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const prefetch::CutStats st = (*pf)->stats();
  if (std::string broken = (*pf)->CheckInvariants(); !broken.empty())
    out.error = "cut invariant: " + broken;
  pf->reset();
  r.Finish(st);
  out.http = source->stats();
  if (st.load_errors > 0 && out.error.empty()) out.error = "load errors: " + st.last_error;
  return out;
}

Cell RunCell(const SeaInfo& s, double speed, int n, const Args& args, serve::NginxServer& server) {
  Cell c;
  c.size = s.size;
  c.speed = speed;
  c.walkers = n;
  std::error_code ec;
  const std::uint64_t log_from =
      fs::exists(server.access_log(), ec) ? fs::file_size(server.access_log(), ec) : 0;
  const double cpu0 = server.cpu_seconds(), self0 = ProcessCpuSeconds();
  const auto t0 = std::chrono::steady_clock::now();
  c.results.resize(static_cast<std::size_t>(n));
  std::vector<std::thread> threads;
  for (int k = 0; k < n; ++k) {
    threads.emplace_back([&, k] {
      c.results[static_cast<std::size_t>(k)] = Walk(s, speed, static_cast<double>(k) / n, args);
    });
  }
  for (std::thread& t : threads) t.join();
  c.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  c.server_cpu_s = server.cpu_seconds() - cpu0;
  c.client_cpu_s = ProcessCpuSeconds() - self0;
  // nginx writes its log line when a request ends: they are all in once the walkers are done.
  auto log = serve::ReadAccessLog(server.access_log(), log_from);
  if (log.ok()) c.log = *log;
  double bytes_per_s = 0;
  int ran = 0;
  for (const WalkerResult& w : c.results) {
    if (w.run.frames == 0) {
      ++c.failed;
      continue;
    }
    ++ran;
    c.frames += w.run.frames;
    c.frames_without_triple += w.run.frames_without_triple;
    c.late_frames += static_cast<std::uint64_t>(w.run.late_frames);
    if (w.run.frames_without_triple > 0) ++c.with_misses;
    c.ratio_mean += w.run.ratio;
    c.ratio_max = std::max(c.ratio_max, w.run.ratio);
    c.startup_max_s = std::max(c.startup_max_s, w.run.startup_s);
    bytes_per_s += static_cast<double>(w.http.bytes) / (w.run.walk_s + w.run.startup_s);
  }
  if (ran > 0) {
    c.ratio_mean /= ran;
    c.per_walker_bytes_s = bytes_per_s / ran;
  }
  return c;
}

std::string CellJson(const Cell& c) {
  std::ostringstream j;
  j << "{\"size_px\": " << c.size << ", \"speed_m_per_s\": " << c.speed
    << ", \"walkers\": " << c.walkers << ", \"failed\": " << c.failed
    << ", \"walkers_with_frames_without_triple\": " << c.with_misses << ", \"frames\": " << c.frames
    << ", \"frames_without_triple\": " << c.frames_without_triple
    << ", \"late_frames\": " << c.late_frames << ", \"ratio_mean\": " << c.ratio_mean
    << ", \"ratio_max\": " << c.ratio_max << ", \"paper\": " << bench::PaperCell(c.size, c.speed)
    << ", \"startup_max_s\": " << c.startup_max_s
    << ", \"per_walker_bytes_per_s\": " << c.per_walker_bytes_s << ", \"wall_s\": " << c.wall_s
    << ", \"server\": {\"requests\": " << c.log.requests << ", \"ranged\": " << c.log.ranged
    << ", \"bytes_sent\": " << c.log.bytes_sent << ", \"bytes_per_s\": " << c.bytes_s()
    << ", \"requests_per_s\": " << c.requests_s() << ", \"connections\": " << c.log.connections
    << ", \"cpu_s\": " << c.server_cpu_s << ", \"cores\": " << c.server_cores()
    << ", \"request_time_max_s\": " << c.log.request_time_max_s << ", \"status\": {";
  bool first = true;
  for (const auto& [code, count] : c.log.by_status) {
    j << (first ? "" : ", ") << "\"" << code << "\": " << count;
    first = false;
  }
  j << "}}, \"client_cpu_s\": " << c.client_cpu_s << ", \"walker_errors\": [";
  first = true;
  for (const WalkerResult& w : c.results) {
    if (w.error.empty()) continue;
    std::string e = w.error;
    std::replace(e.begin(), e.end(), '"', '\'');
    j << (first ? "" : ", ") << "\"" << e << "\"";
    first = false;
  }
  j << "]}";
  return j.str();
}

}  // namespace

int main(int argc, char** argv) {
  static_cast<void>(std::setvbuf(stdout, nullptr, _IOLBF, 0));
  Args args;
  CLI::App app{
      "Load test of a served sea: Debian's nginx on a free loopback port serves published seas "
      "to N headless walkers at once (real prefetchers over HTTP, real time, no decode)"};
  std::string out = args.out.string(), walk_text;
  std::vector<std::string> seas;
  app.add_option("--out", out, "output folder (JSON, SVG, the publication, nginx's logs)")
      ->capture_default_str();
  app.add_option("--sea", seas, "SIZE=FILE: a container whose images are SIZE px (repeatable)")
      ->required();
  app.add_option("--walkers", args.walkers, "walker counts, comma separated")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--speeds", args.speeds, "walking speeds (m/s), comma separated")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--seconds", args.seconds, "seconds each walker walks in each cell")
      ->check(CLI::Range(1.0, 600.0))
      ->capture_default_str();
  app.add_option("--budget-mb", args.budget_mb, "each walker's cut budget (MB of decoded images)")
      ->capture_default_str();
  app.add_option("--workers", args.workers, "nginx worker processes")->capture_default_str();
  app.add_option("--fetch-threads", args.fetch_threads,
                 "each walker's fetch threads (= its requests in flight)")
      ->capture_default_str();
  app.add_option("--walk", walk_text,
                 "the loop: \"x,y x,y ...\" (default: around the middle half)");
  bool expect_no_misses = false;
  app.add_flag("--expect-no-misses", expect_no_misses,
               "exit 1 when any walker had a frame without a surrounding triple");
  CLI11_PARSE(app, argc, argv);
  args.out = out;
  if (const Status st = bench::ParseSeaArgs(seas, &args.seas); !st.ok()) {
    std::fprintf(stderr, "%s\n", st.message().c_str());
    return 2;
  }
  for (int n : args.walkers) {
    if (n < 1 || n > 1000) {
      std::fprintf(stderr, "--walkers: %d is not in [1, 1000]\n", n);
      return 2;
    }
  }
  if (!walk_text.empty()) {
    auto w = bench::ParseWalk(walk_text);
    if (!w.ok()) {
      std::fprintf(stderr, "%s\n", w.status().message().c_str());
      return 2;
    }
    args.walk = *w;
  }
  std::error_code ec;
  const fs::path www = args.out / "www";
  fs::create_directories(www, ec);
  std::vector<SeaInfo> infos;
  for (const auto& [size, path] : args.seas) {
    auto info = ReadSeaInfo(path, size);
    if (!info.ok()) {
      std::fprintf(stderr, "%s\n", info.status().ToString().c_str());
      return 2;
    }
    serve::PublishOptions po;
    po.verify_blobs = false;  // the walkers check every blob they read
    auto pub = serve::Publish(path, www / std::to_string(size), po);
    if (!pub.ok()) {
      std::fprintf(stderr, "%s\n", pub.status().ToString().c_str());
      return 1;
    }
    info->walk = args.walk.size() >= 2 ? args.walk : bench::DefaultWalk(info->vp);
    infos.push_back(std::move(*info));
  }
  serve::NginxOptions no;
  no.root = www;
  no.prefix = args.out / "nginx";
  no.workers = args.workers;
  fs::remove(no.prefix / "logs" / "access.log", ec);
  auto server = serve::NginxServer::Start(no);
  if (!server.ok()) {
    std::fprintf(stderr, "%s\n", server.status().ToString().c_str());
    return 1;
  }
  std::printf("nginx %s (%d workers, pid %d) serving %s\n", (*server)->url().c_str(), args.workers,
              (*server)->pid(), www.c_str());
  for (SeaInfo& s : infos) s.url = (*server)->url() + "/" + std::to_string(s.size) + "/sea.soi";

  std::vector<Cell> cells;
  const std::size_t total = infos.size() * args.speeds.size() * args.walkers.size();
  for (const SeaInfo& s : infos) {
    for (double speed : args.speeds) {
      for (int n : args.walkers) {
        std::printf("[%zu/%zu] %d px, %.2f m/s, %d walkers for %.0f s ...\n", cells.size() + 1,
                    total, s.size, speed, n, args.seconds);
        Cell c = RunCell(s, speed, n, args, **server);
        std::printf(
            "  ratio mean %.3f max %.3f (paper %.2f); frames without a triple %llu of %llu (%d "
            "walkers); late frames %llu; start-up max %.2f s; %d failed\n"
            "  per walker %.2f MB/s; server %.1f MB/s, %.0f requests/s, %.2f cores of nginx, "
            "slowest request %.3f s; this process %.2f cores\n",
            c.ratio_mean, c.ratio_max, bench::PaperCell(s.size, speed),
            static_cast<unsigned long long>(c.frames_without_triple),
            static_cast<unsigned long long>(c.frames), c.with_misses,
            static_cast<unsigned long long>(c.late_frames), c.startup_max_s, c.failed,
            c.per_walker_bytes_s / 1e6, c.bytes_s() / 1e6, c.requests_s(), c.server_cores(),
            c.log.request_time_max_s, c.client_cpu_s / c.wall_s);
        for (const WalkerResult& w : c.results) {
          if (!w.error.empty()) {
            std::printf("  walker error: %s\n", w.error.c_str());
            break;
          }
        }
        cells.push_back(std::move(c));
      }
    }
  }
  (*server)->Stop();

  // On paper: a walker's demand (bytes/s, requests/s) from the cell with the fewest walkers (no
  // walker starved by the others' client CPU), nginx's CPU a request from the cell with the
  // most (the cost amortised best); walkers one 2-core server carries by CPU, and what 1,000
  // walkers need of the network and of nginx.
  std::ostringstream j;
  j << "{\"bench\": \"sea_load\", \"seconds\": " << args.seconds
    << ", \"budget_mb\": " << args.budget_mb << ", \"nginx_workers\": " << args.workers
    << ", \"decode\": \"CRC check only (a walker's decode is the client's cost)\", \"cells\": [";
  for (std::size_t k = 0; k < cells.size(); ++k) j << (k ? ", " : "") << CellJson(cells[k]);
  j << "], \"extrapolation\": [";
  bool first = true;
  std::vector<report::PlotSeries> plot_ratio, plot_bw;
  const char* colours[] = {"#4a7bd0", "#d0504a", "#4aa05a", "#a05ad0"};
  int colour = 0;
  std::printf("\nextrapolation on paper:\n");
  for (const SeaInfo& s : infos) {
    for (double speed : args.speeds) {
      const Cell* big = nullptr;
      report::PlotSeries r, b;
      r.name = b.name =
          std::to_string(s.size) + " px, " + std::to_string(speed).substr(0, 4) + " m/s";
      r.colour = b.colour = colours[colour++ % 4];
      for (const Cell& c : cells) {
        if (c.size != s.size || c.speed != speed) continue;
        if (big == nullptr || c.walkers > big->walkers) big = &c;
        r.x.push_back(c.walkers);
        r.y.push_back(c.ratio_max);
        b.x.push_back(c.walkers);
        b.y.push_back(c.bytes_s() / 1e6);
      }
      plot_ratio.push_back(r);
      plot_bw.push_back(b);
      const Cell* small = nullptr;
      for (const Cell& c : cells) {
        if (c.size != s.size || c.speed != speed) continue;
        if (small == nullptr || c.walkers < small->walkers) small = &c;
      }
      if (big == nullptr || small == nullptr || big->log.requests == 0 || small->walkers == 0)
        continue;
      const double cpu_per_request = big->server_cpu_s / static_cast<double>(big->log.requests);
      const double walker_bytes_s = small->bytes_s() / small->walkers;
      const double walker_requests_s = small->requests_s() / small->walkers;
      const double walkers_2_cores =
          cpu_per_request > 0 ? 2.0 / (cpu_per_request * walker_requests_s) : 0;
      std::printf(
          "  %d px %.2f m/s: a walker asks %.2f MB/s in %.0f requests/s (at %d walkers); nginx "
          "spends %.1f us a request (at %d) -> about %.0f walkers on 2 cores by CPU; 1,000 "
          "walkers need %.0f MB/s (%.1f Gbit/s), %.0f requests/s, %.1f cores of nginx\n",
          s.size, speed, walker_bytes_s / 1e6, walker_requests_s, small->walkers,
          cpu_per_request * 1e6, big->walkers, walkers_2_cores, 1000 * walker_bytes_s / 1e6,
          1000 * walker_bytes_s * 8 / 1e9, 1000 * walker_requests_s,
          1000 * walker_requests_s * cpu_per_request);
      j << (first ? "" : ", ") << "{\"size_px\": " << s.size << ", \"speed_m_per_s\": " << speed
        << ", \"demand_from_walkers\": " << small->walkers
        << ", \"cost_from_walkers\": " << big->walkers
        << ", \"walker_bytes_per_s\": " << walker_bytes_s
        << ", \"walker_requests_per_s\": " << walker_requests_s
        << ", \"nginx_cpu_s_per_request\": " << cpu_per_request
        << ", \"walkers_on_2_cores_by_cpu\": " << walkers_2_cores
        << ", \"bytes_per_s_for_1000\": " << 1000 * walker_bytes_s
        << ", \"requests_per_s_for_1000\": " << 1000 * walker_requests_s
        << ", \"nginx_cores_for_1000\": " << 1000 * walker_requests_s * cpu_per_request << "}";
      first = false;
    }
  }
  j << "]}\n";
  if (Status st = report::WriteTextFile(args.out / "sea_load.json", j.str()); !st.ok()) {
    std::fprintf(stderr, "%s\n", st.ToString().c_str());
    return 1;
  }
  std::string svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1300\" height=\"460\">";
  svg += "<g>" +
         report::LinePlotSvg(plot_ratio, "worst walker's Table 3 ratio (1 = every triangle exact)",
                             "walkers", "ratio") +
         "</g><g transform=\"translate(650,0)\">" +
         report::LinePlotSvg(plot_bw, "nginx's bytes out", "walkers", "MB/s") + "</g></svg>\n";
  if (Status st = report::WriteTextFile(args.out / "sea_load.svg", svg); !st.ok()) {
    std::fprintf(stderr, "%s\n", st.ToString().c_str());
    return 1;
  }
  std::printf("wrote %s and %s\n", (args.out / "sea_load.json").c_str(),
              (args.out / "sea_load.svg").c_str());
  int failed = 0;
  std::uint64_t misses = 0;
  for (const Cell& c : cells) {
    failed += c.failed;
    misses += c.frames_without_triple;
  }
  if (failed > 0) std::printf("FAILED: %d walkers could not walk (their errors above)\n", failed);
  if (expect_no_misses && misses > 0)
    std::printf("FAILED: %llu frames without a surrounding triple\n",
                static_cast<unsigned long long>(misses));
  return failed > 0 || (expect_no_misses && misses > 0) ? 1 : 0;
}
