// What the two Table 3 benchmarks of vis2002 share: the walk, the paper's cells, the per-frame
// score (the mean distance from the viewer to its triangle of cached images over the mean
// distance to its triangle of all captured images, and whether the cached triangle surrounds
// the viewer), and the SVG of the table with the metric along each walk.
//   prefetch_table3_bench:      a tree of the sea's shape with measured blob sizes, virtual clock
//   prefetch_table3_real_bench: containers written by `soi compress`, the real prefetcher thread,
//                               paced preads and real decodes on the wall clock
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "soi/common/core/clock.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/navspace/delaunay2.hpp"
#include "soi/host/prefetch/prefetcher.hpp"
#include "soi/host/sea/container.hpp"

namespace soi::bench {

struct Walk {
  std::vector<geom::Vec2d> points;
  std::vector<double> along;  // arc length at each point
  explicit Walk(std::vector<geom::Vec2d> p) : points(std::move(p)) {
    along.push_back(0);
    for (std::size_t i = 1; i < points.size(); ++i) {
      along.push_back(along.back() + (points[i] - points[i - 1]).norm());
    }
  }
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
  // The viewer `t_s` seconds into the walk at `speed`.
  prefetch::ViewerState ViewerAt(double t_s, double speed) const {
    prefetch::ViewerState s;
    geom::Vec2d d;
    At(speed * t_s, &s.position, &d);
    s.velocity = speed * d;
    s.view_direction = std::atan2(d.y(), d.x());
    return s;
  }
};

// vis2002 Table 3: rows 256, 512, 1024 px; columns 0.25, 0.5, 1.0 m/s.
inline const std::map<int, std::array<double, 3>> kPaper = {
    {256, {1.00, 1.04, 1.98}}, {512, {1.03, 1.51, 3.24}}, {1024, {1.38, 2.72, 5.11}}};
inline constexpr std::array<double, 3> kSpeeds = {0.25, 0.5, 1.0};
inline double PaperCell(int size, double speed) {
  const auto it = kPaper.find(size);
  if (it == kPaper.end()) return 0;
  return it->second[speed == 0.25 ? 0 : speed == 0.5 ? 1 : 2];
}

// The convex hull of the viewpoints, counter-clockwise (monotone chain).
inline std::vector<geom::Vec2d> Hull(std::vector<geom::Vec2d> p) {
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

inline double DistanceToPolygon(const std::vector<geom::Vec2d>& poly, const geom::Vec2d& q) {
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

// The walk of `--walk "x,y x,y ..."`; errors name the point.
inline Result<std::vector<geom::Vec2d>> ParseWalk(const std::string& text) {
  std::vector<geom::Vec2d> out;
  std::istringstream in(text);
  std::string pt;
  while (in >> pt) {
    double x = 0, y = 0;
    char comma = 0;
    std::istringstream p(pt);
    if (!(p >> x >> comma >> y) || comma != ',' || !std::isfinite(x) || !std::isfinite(y))
      return InvalidArgument("--walk: '" + pt + "': expected x,y in metres");
    out.emplace_back(x, y);
  }
  if (out.size() < 2) return InvalidArgument("--walk: expected at least two points");
  return out;
}

// `--sea SIZE=FILE` arguments (the row of the table and its container); errors name the argument.
inline Status ParseSeaArgs(const std::vector<std::string>& args,
                           std::map<int, std::filesystem::path>* seas) {
  for (const std::string& v : args) {
    const auto eq = v.find('=');
    int size = 0;
    try {
      size = eq == std::string::npos ? 0 : std::stoi(v.substr(0, eq));
    } catch (const std::exception&) {
    }
    if (size <= 0) return InvalidArgument("--sea " + v + ": expected SIZE=FILE, SIZE in px");
    (*seas)[size] = v.substr(eq + 1);
  }
  return Status::Ok();
}

// Every captured image's viewpoint (indexed by image) and the triangulation of all of them (the
// metric's denominator), from a container's directory.
inline void CaptureViewpoints(const sea::SeaDirectory& dir, std::vector<geom::Vec2d>* vp,
                              nav::Delaunay2* all) {
  std::uint32_t images = 0;
  for (const sea::SeaNode& n : dir.nodes()) images = std::max(images, n.tree.image + 1);
  vp->assign(images, geom::Vec2d::Zero());
  std::vector<nav::Sample2> samples;
  for (const sea::SeaNode& n : dir.nodes()) {
    if (n.blob == sea::kNoNode) continue;
    (*vp)[n.tree.image] = n.tree.position;
    samples.push_back({n.tree.image, n.tree.position});
  }
  all->insert(samples);
}

// A loop around the middle half of the viewpoints' bounding box.
inline std::vector<geom::Vec2d> DefaultWalk(const std::vector<geom::Vec2d>& vp) {
  geom::Vec2d lo = vp.front(), hi = vp.front();
  for (const geom::Vec2d& p : vp) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const geom::Vec2d a = lo + 0.25 * (hi - lo), b = lo + 0.75 * (hi - lo);
  return {a, {b.x(), a.y()}, b, {a.x(), b.y()}, a};
}

// Start-up of a walk on the wall clock: the viewer stands at `v0` until the cut's triangle
// there is that of all images (`all`), at most 10 s; returns the seconds it took.
inline double WaitForStart(prefetch::Prefetcher& pf, const prefetch::ViewerState& v0,
                           const nav::Delaunay2& all, nav::Locator2& locator) {
  pf.SetViewer(v0);
  const nav::Location start = all.locate(v0.position);
  const std::set<std::uint64_t> start_ids(start.ids.begin(), start.ids.begin() + start.size);
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  while (elapsed() < 10) {
    const prefetch::Prefetcher::Frame f = pf.Acquire(v0.position, &locator);
    const prefetch::Surrounding& got = f.surrounding();
    if (got.inside &&
        std::set<std::uint64_t>(got.images.begin(), got.images.begin() + got.size) == start_ids)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return elapsed();
}

// One walk's figures. `vp[i]` is captured image i's viewpoint.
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
  double decode_s = 0, read_s = 0, walk_s = 0;  // time decoding, reading, walking
  double late_frames = 0;  // real clock: frames scored more than one frame period late
  double mean_cached = 0, mean_all = 0;
  std::vector<double> series;  // per frame ratio of trio distances (every 15th frame)
  double sum_cached = 0, sum_all = 0;

  // Scores one frame at `q`: `got` from the cut, `want` the triangle of all captured images;
  // `cached`, when given, the cut's triangulation (for how far a miss fell outside its hull).
  void Score(const geom::Vec2d& q, const prefetch::Surrounding& got, const nav::Location& want,
             const std::vector<geom::Vec2d>& vp, const std::vector<geom::Vec2d>& hull,
             const nav::Delaunay2* cached) {
    auto trio = [&](auto ids, int n) {
      double s = 0;
      for (int k = 0; k < n; ++k) s += (vp[static_cast<std::size_t>(ids(k))] - q).norm();
      return n > 0 ? s / n : 0.0;
    };
    const double dc =
        trio([&](int k) { return got.images[static_cast<std::size_t>(k)]; }, got.size);
    const double da =
        trio([&](int k) { return want.ids[static_cast<std::size_t>(k)]; }, std::min(want.size, 3));
    sum_cached += dc;
    sum_all += da;
    if (want.clamped || want.degenerate) {
      ++frames_outside_capture;
    } else if (!got.inside) {
      ++frames_without_triple;
      if (DistanceToPolygon(hull, q) < 0.2) ++misses_near_hull;
      if (cached != nullptr)
        miss_clamp_m = std::max(miss_clamp_m, cached->locate(q).clamp_distance);
    }
    if (frames % 15 == 0) series.push_back(da > 0 ? dc / da : 1.0);
    ++frames;
  }
  void Finish(const prefetch::CutStats& st) {
    ratio = sum_all > 0 ? sum_cached / sum_all : 0;
    mean_cached = frames > 0 ? sum_cached / static_cast<double>(frames) : 0;
    mean_all = frames > 0 ? sum_all / static_cast<double>(frames) : 0;
    bytes_read = st.bytes_read;
    fetched = st.nodes_fetched;
    evicted = st.nodes_evicted;
    load_errors = st.load_errors;
  }
  bool met() const { return ratio <= PaperCell(size, speed) && frames_without_triple == 0; }

  void Print(const char* label) const {
    const double paper = PaperCell(size, speed);
    std::printf(
        "  %s %4d px %.2f m/s: ratio %.3f (paper %.2f, %s); frames %llu, without a "
        "surrounding triple %llu, outside the capture %llu; start-up %.2f s; read "
        "%.1f MB, fetched %llu, evicted %llu, load errors %llu; walk %.1f s: reading %.1f s, "
        "decoding %.1f s (%llu decodes)\n",
        label, size, speed, ratio, paper, ratio <= paper ? "met" : "NOT met",
        static_cast<unsigned long long>(frames),
        static_cast<unsigned long long>(frames_without_triple),
        static_cast<unsigned long long>(frames_outside_capture), startup_s,
        static_cast<double>(bytes_read) / 1e6, static_cast<unsigned long long>(fetched),
        static_cast<unsigned long long>(evicted), static_cast<unsigned long long>(load_errors),
        walk_s, read_s, decode_s, static_cast<unsigned long long>(decodes));
    if (frames_without_triple > 0) {
      std::printf(
          "    frames without a triple: %llu within 0.2 m of the capture's hull; the cached "
          "images' hull missed the viewer by at most %.2e m\n",
          static_cast<unsigned long long>(misses_near_hull), miss_clamp_m);
    }
  }
  std::string Json(const std::string& clock) const {
    std::ostringstream j;
    const double paper = PaperCell(size, speed);
    j << "{\"clock\": \"" << clock << "\", \"size_px\": " << size
      << ", \"speed_m_per_s\": " << speed << ", \"ratio\": " << ratio << ", \"paper\": " << paper
      << ", \"met\": " << (ratio <= paper ? "true" : "false") << ", \"frames\": " << frames
      << ", \"frames_without_triple\": " << frames_without_triple
      << ", \"frames_outside_capture\": " << frames_outside_capture
      << ", \"late_frames\": " << late_frames << ", \"startup_s\": " << startup_s
      << ", \"mean_trio_distance_cached_m\": " << mean_cached
      << ", \"mean_trio_distance_all_m\": " << mean_all << ", \"bytes_read\": " << bytes_read
      << ", \"nodes_fetched\": " << fetched << ", \"nodes_evicted\": " << evicted
      << ", \"load_errors\": " << load_errors << ", \"decodes\": " << decodes
      << ", \"decode_s\": " << decode_s << ", \"read_s\": " << read_s << ", \"walk_s\": " << walk_s
      << "}";
    return j.str();
  }
};

// The table (measured / paper, per size and speed, one line per clock) and the metric along
// each walk. `runs` are grouped by their label (e.g. "real", "model").
inline void WriteTable3Svg(const std::filesystem::path& path,
                           const std::vector<std::pair<std::string, RunResult>>& runs,
                           const std::string& title, const std::string& subtitle) {
  std::vector<std::string> labels;
  for (const auto& [label, r] : runs) {
    if (std::find(labels.begin(), labels.end(), label) == labels.end()) labels.push_back(label);
  }
  std::ostringstream s;
  const int w = 760;
  const int table_rows = 3 * static_cast<int>(std::max<std::size_t>(1, labels.size()));
  const int py = 110 + table_rows * 22, ph = 320, h = py + ph + 50;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << w << "' height='" << h
    << "' font-family='sans-serif' font-size='13'>\n<rect width='100%' height='100%' "
       "fill='white'/>\n";
  s << "<text x='20' y='24' font-size='16'>" << title << "</text>\n";
  s << "<text x='20' y='40' font-size='11'>" << subtitle << "</text>\n";
  s << "<text x='20' y='64'>px</text>";
  for (int j = 0; j < 3; ++j) {
    s << "<text x='" << 150 + j * 150 << "' y='64'>" << kSpeeds[static_cast<std::size_t>(j)]
      << " m/s</text>";
  }
  int row = 0;
  for (int size : {256, 512, 1024}) {
    for (const std::string& label : labels) {
      const int y = 90 + row * 22;
      s << "<text x='20' y='" << y << "'>" << size << " " << label << "</text>";
      for (const auto& [l, r] : runs) {
        if (l != label || r.size != size) continue;
        const int j = r.speed == 0.25 ? 0 : r.speed == 0.5 ? 1 : 2;
        char buf[96];
        std::snprintf(buf, sizeof buf, "%.2f / %.2f, %llu missed", r.ratio,
                      PaperCell(size, r.speed),
                      static_cast<unsigned long long>(r.frames_without_triple));
        s << "<text x='" << 150 + j * 150 << "' y='" << y << "' fill='"
          << (r.met() ? "#070" : "#b00") << "'>" << buf << "</text>";
      }
      ++row;
    }
  }
  const int px = 60, pw = 660;
  double ymax = 1.5;
  for (const auto& [l, r] : runs) {
    for (double v : r.series) ymax = std::max(ymax, v);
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
  for (const auto& [label, r] : runs) {
    if (label != labels.front()) continue;  // the first clock's walks; the others are in the table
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
  s << "<text x='" << px << "' y='" << py + ph + 24 << "'>" << labels.front()
    << " walks; colour: 256 green, 512 orange, 1024 purple; solid 0.25, dashed 0.5, dotted 1.0 "
       "m/s</text>\n</svg>\n";
  std::ofstream(path) << s.str();
}

// One walk in virtual time (the model): the cut on a ManualClock, the reader moving the clock by
// bytes / rate on each read, `make_decode` the decode that charges its cost to the clock (and
// counts it in the result). Start-up: the viewer stands at the walk's start until the cut has
// caught up there (its cached triangle is that of all captured images), at most 10 s; frames
// then come at 30 Hz of that clock and see exactly the fetches finished by then.
inline Result<RunResult> RunVirtualWalk(
    const prefetch::PrefetchTree& tree, const std::filesystem::path& file,
    const std::vector<geom::Vec2d>& vp, const nav::Delaunay2& all, const Walk& walk, double speed,
    int size, double budget_mb, double rate_mbps,
    const std::function<prefetch::DecodeFn(ManualClock&, RunResult&)>& make_decode) {
  const std::vector<geom::Vec2d> hull = Hull(vp);
  ManualClock clock;
  SOI_ASSIGN_OR_RETURN(auto reader,
                       prefetch::BandwidthReader::Open(file, {rate_mbps * 1e6, true}, clock));
  prefetch::CutOptions o;
  o.budget_mb = budget_mb;
  RunResult r;
  r.size = size;
  r.speed = speed;
  SOI_ASSIGN_OR_RETURN(auto cut,
                       prefetch::Cut::Create(tree, *reader, make_decode(clock, r), o, clock));
  prefetch::ViewerState v = walk.ViewerAt(0, 0);
  cut->Update(v);
  const nav::Location start = all.locate(v.position);
  const std::set<std::uint64_t> start_ids(start.ids.begin(), start.ids.begin() + start.size);
  auto caught_up = [&] {
    const prefetch::Surrounding got = cut->Locate(v.position, nullptr);
    return got.inside &&
           std::set<std::uint64_t>(got.images.begin(), got.images.begin() + got.size) == start_ids;
  };
  while (clock.NowNs() < 10 * kNanosPerSecond && !caught_up() && cut->Step()) {
  }
  r.startup_s = clock.NowSeconds();
  const std::int64_t t0 = clock.NowNs();
  const double frame_s = 1.0 / 30;
  const auto frames = static_cast<std::uint64_t>(walk.length() / speed / frame_s) + 1;
  nav::Locator2 cached_locator(cut->triangulation());
  nav::Locator2 all_locator(all);
  ProgressReporter progress("model walk " + std::to_string(size) + " px at " +
                                std::to_string(speed).substr(0, 4) + " m/s",
                            static_cast<std::int64_t>(frames));
  auto frame_time = [&](std::uint64_t k) {
    return t0 + static_cast<std::int64_t>(std::llround(static_cast<double>(k) * frame_s * 1e9));
  };
  std::uint64_t frame = 0;
  cut->Update(walk.ViewerAt(0, speed));
  while (frame < frames) {
    while (frame < frames && clock.NowNs() >= frame_time(frame)) {
      const prefetch::ViewerState s = walk.ViewerAt(static_cast<double>(frame) * frame_s, speed);
      r.Score(s.position, cut->Locate(s.position, &cached_locator), all_locator.locate(s.position),
              vp, hull, &cut->triangulation());
      ++frame;
      progress.Add();
      if (frame < frames) cut->Update(walk.ViewerAt(static_cast<double>(frame) * frame_s, speed));
    }
    if (frame >= frames) break;
    if (!cut->Step()) clock.AdvanceTo(frame_time(frame));
  }
  progress.Finish();
  r.Finish(cut->stats());
  r.read_s = reader->busy_seconds();
  r.walk_s = clock.NowSeconds() - r.startup_s;
  if (std::string e = cut->CheckInvariants(); !e.empty()) return Internal("cut invariant: " + e);
  return r;
}

}  // namespace soi::bench
