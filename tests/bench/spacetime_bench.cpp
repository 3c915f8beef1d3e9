// Spacetime tetrahedra's figures (docs/spacetime.md), every one against the simulator's truth:
//  1. time offsets from audio: RMS error against the truth over several rigs and noise levels,
//     with and without the clap's position (travel time corrected or not);
//  2. novel (view, time) PSNR of spacetime tetrahedra, the nearest frame and a plain cross-fade
//     on the stage filmed by an arc, a row and a grid, for each DIS preset: error against the
//     correspondence fields' run time (spacetime_presets.svg: the gain over the cross-fade), and
//     the colour correction;
//  3. render speed at 940 x 560 on this machine's cores, as a ratio to the cross-fade (which
//     only blends) in the same process;
//  4. precomputation per edge and per minute of video.
// Writes spacetime_bench.json and spacetime_presets.svg next to --benchmark_out (or here).
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <thread>

#include "bench_out_dir.hpp"
#include "soi/common/media/video_file.hpp"
#include "soi/host/eval/spacetime_score.hpp"
#include "soi/host/report/html.hpp"
#include "soi/host/spacetime/capture.hpp"
#include "soi/host/spacetime/trajectory.hpp"
#include "soi/hw_sim/dynamic/multi_video.hpp"

namespace {

using namespace soi;
namespace fs = std::filesystem;
namespace st = soi::spacetime;

[[noreturn]] void Die(const std::string& what) {
  std::fprintf(stderr, "spacetime_bench: %s\n", what.c_str());
  std::exit(1);
}

template <typename T>
T Check(Result<T> r, const std::string& what) {
  if (!r.ok()) Die(what + ": " + r.status().ToString());
  return std::move(*r);
}

void Check(const Status& s, const std::string& what) {
  if (!s.ok()) Die(what + ": " + s.ToString());
}

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

fs::path Capture(const scene::Scene& scene, const sim::MultiVideoOptions& o, const fs::path& dir) {
  fs::remove_all(dir);
  const auto t0 = std::chrono::steady_clock::now();
  Check(sim::CaptureMultiVideo(scene, o, dir), "capture " + dir.string());
  std::printf("  (captured %s in %.0f s)\n", dir.filename().c_str(), Seconds(t0));
  return dir;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Spacetime tetrahedra: offsets, novel-view PSNR against run time, render speed"};
  bool quick = false;
  std::string work = (fs::temp_directory_path() / "soi-spacetime-bench").string();
  app.add_flag("--quick", quick, "smaller captures (a CI-sized sample)");
  app.add_option("--work", work, "scratch directory for the captures");
  std::string parts = "offsets,views,speed";
  app.add_option("--parts", parts, "which figures: offsets, views, speed (comma-separated)");
  app.allow_extras();
  CLI11_PARSE(app, argc, argv);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress shows in a log as it happens
  const fs::path out = bench::BenchOutDir(argc, argv);
  const scene::Scene scene =
      Check(scene::LoadScene(fs::path(SOI_SCENES_DIR) / "stage.yaml"), "stage scene");
  nlohmann::json js;

  auto part = [&](const char* name) {
    return ("," + parts + ",").find(std::string(",") + name + ",") != std::string::npos;
  };
  // 1. Time offsets.
  if (part("offsets")) {
    std::printf("1. time offsets from the clap (48 kHz audio, 25 Hz video)\n");
    double sum2 = 0, sum2_uncorrected = 0, sigma = 0;
    int n = 0, within = 0;
    for (int seed = 1; seed <= (quick ? 2 : 6); ++seed) {
      for (double noise : {0.005, 0.02}) {
        sim::MultiVideoOptions o;
        o.cameras = 6;
        o.width = 32, o.height = 32;
        o.duration_s = 1.0;
        o.probes = 0;
        o.samples_per_pixel = 1;
        o.audio_noise = noise;
        o.seed = static_cast<std::uint64_t>(seed);
        const fs::path dir =
            Capture(scene, o, fs::path(work) / fmt::format("sync_{}_{}", seed, noise));
        st::Rig rig = Check(st::LoadRig(dir), "rig");
        std::vector<media::AudioTrack> tracks;
        for (const st::RigCameraEntry& c : rig.cameras)
          tracks.push_back(Check(media::ReadAudio(c.video), "audio"));
        const eval::SpacetimeTruth truth = Check(eval::LoadSpacetimeTruth(dir), "truth");
        const st::SyncResult r = Check(st::EstimateTimeOffsets(tracks, rig), "offsets");
        rig.sound_source.reset();
        const st::SyncResult u = Check(st::EstimateTimeOffsets(tracks, rig), "offsets");
        const eval::OffsetScore s = eval::ScoreOffsets(r, truth), su = eval::ScoreOffsets(u, truth);
        for (std::size_t i = 1; i < s.errors_s.size(); ++i) {
          sum2 += s.errors_s[i] * s.errors_s[i];
          sum2_uncorrected += su.errors_s[i] * su.errors_s[i];
          sigma += r.offsets[i].sigma_s;
          ++n;
        }
        within += s.within_3_sigma;
      }
    }
    const double rms = std::sqrt(sum2 / n), rms_u = std::sqrt(sum2_uncorrected / n);
    std::printf(
        "   %d camera offsets: RMS error %.3f ms with the travel time corrected (mean stated sigma "
        "%.3f ms, %d within 3 sigma), %.3f ms without; goal <= 1 ms RMS: %s\n",
        n, 1e3 * rms, 1e3 * sigma / n, within, 1e3 * rms_u, rms <= 1e-3 ? "met" : "NOT met");
    js["offsets"] = {{"cameras", n},
                     {"rms_ms", 1e3 * rms},
                     {"rms_uncorrected_ms", 1e3 * rms_u},
                     {"mean_sigma_ms", 1e3 * sigma / n},
                     {"within_3_sigma", within}};
  }

  // 2. Novel (view, time) points: three rigs, three presets.
  if (part("views")) {
    std::printf("2. novel (view, time) PSNR against the truth, per rig and DIS preset\n");
    struct RigCase {
      const char* name;
      sim::RigLayout layout;
      int cameras, rows, cols;
    };
    const RigCase rigs[] = {{"arc", sim::RigLayout::kArc, 6, 1, 6},
                            {"row", sim::RigLayout::kRow, 5, 1, 5},
                            {"grid", sim::RigLayout::kGrid, 0, 3, 4}};
    const char* presets[] = {"ultrafast", "fast", "medium"};
    const char* colours[] = {"#c0392b", "#27ae60", "#2c6fbb"};
    std::vector<report::PlotSeries> series;
    bool best_everywhere = true;
    for (std::size_t ri = 0; ri < std::size(rigs); ++ri) {
      const RigCase& rc = rigs[ri];
      sim::MultiVideoOptions o;
      o.layout = rc.layout;
      o.cameras = rc.cameras;
      o.grid_rows = rc.rows;
      o.grid_cols = rc.cols;
      o.width = quick ? 320 : 480;
      o.height = quick ? 192 : 288;
      o.duration_s = quick ? 1.0 : 2.0;
      o.probes = quick ? 4 : 10;
      const fs::path dir = Capture(scene, o, fs::path(work) / rc.name);
      const eval::SpacetimeTruth truth = Check(eval::LoadSpacetimeTruth(dir), "truth");
      report::PlotSeries ps;
      ps.name = rc.name;
      ps.colour = colours[ri];
      for (const char* preset : presets) {
        st::CaptureOptions co;
        co.flow.preset = preset;
        const auto cap = Check(st::SpacetimeCapture::Load(dir, co), std::string("load ") + rc.name);
        const eval::ProbeScores s =
            Check(eval::ScoreSpacetimeProbes(*cap, truth, {}, false), "probes");
        const eval::ColourScore cs = eval::ScoreColours(*cap->colours(), truth);
        const bool best = s.spacetime_best == static_cast<int>(s.db.size());
        best_everywhere &= best || std::string(preset) != "medium";
        std::printf(
            "   %-4s %-9s fields %5.1f ms/edge (%zu edges): spacetime %.2f dB, nearest %.2f dB, "
            "cross-fade %.2f dB (spacetime best on %d of %zu); colour error %.2f levels "
            "(uncorrected "
            "%.2f), inliers %.1f %%\n",
            rc.name, preset, 1e3 * cap->fields().seconds_per_edge(), cap->fields().reports().size(),
            s.mean_db[0], s.mean_db[1], s.mean_db[2], s.spacetime_best, s.db.size(),
            cs.error_levels, cs.uncorrected_levels, 100 * cap->colours()->inlier_rate);
        ps.x.push_back(1e3 * cap->fields().seconds_per_edge());
        ps.y.push_back(std::max(0.0, s.mean_db[0] - s.mean_db[2]));
        // Precomputation per minute of video: edges grow with the frames.
        const double edges_per_minute = static_cast<double>(cap->fields().reports().size()) /
                                        static_cast<double>(cap->space().frame_count()) *
                                        static_cast<double>(cap->rig().cameras.size()) *
                                        cap->fps() * 60;
        js["rigs"][rc.name][preset] = {{"ms_per_edge", 1e3 * cap->fields().seconds_per_edge()},
                                       {"edges", cap->fields().reports().size()},
                                       {"minutes_of_fields_per_minute_of_video",
                                        edges_per_minute * cap->fields().seconds_per_edge() / 60},
                                       {"spacetime_db", s.mean_db[0]},
                                       {"nearest_db", s.mean_db[1]},
                                       {"cross_fade_db", s.mean_db[2]},
                                       {"spacetime_best", s.spacetime_best},
                                       {"probes", s.db.size()},
                                       {"colour_error_levels", cs.error_levels},
                                       {"colour_uncorrected_levels", cs.uncorrected_levels},
                                       {"colour_inliers", cap->colours()->inlier_rate},
                                       {"colour_diff_before", cap->colours()->diff_before},
                                       {"colour_diff_after", cap->colours()->diff_after}};
        if (std::string(preset) == "medium")
          std::printf(
              "        precomputation: %.1f min of correspondence fields per minute of video\n",
              edges_per_minute * cap->fields().seconds_per_edge() / 60);
      }
      series.push_back(ps);
    }
    std::printf("   spacetime best on every probe of every rig (medium preset): %s\n",
                best_everywhere ? "yes" : "NO");
    js["best_everywhere"] = best_everywhere;
    Check(report::WriteTextFile(
              out / "spacetime_presets.svg",
              report::LinePlotSvg(series,
                                  "spacetime tetrahedra's PSNR over the "
                                  "cross-fade's against the fields' time "
                                  "(DIS ultrafast, fast, medium)",
                                  "ms per edge (both directions)", "dB over the cross-fade")),
          "svg");
  }

  // 3. Render speed at 940 x 560.
  if (part("speed")) {
    std::printf("3. render speed at 940 x 560 (%u hardware threads)\n",
                std::thread::hardware_concurrency());
    sim::MultiVideoOptions o;
    o.cameras = 3;
    o.width = 940, o.height = 560;
    o.duration_s = quick ? 0.9 : 1.2;
    o.max_start_offset_s = 0.2;
    o.probes = 0;
    const fs::path dir = Capture(scene, o, fs::path(work) / "speed");
    const auto cap = Check(st::SpacetimeCapture::Load(dir, {}), "load speed");
    const st::SpacetimeRenderer r = cap->renderer();
    const std::vector<st::NavPoint> path = st::DefaultTrajectory(cap->space(), cap->fps()).Sample();
    double ms[2] = {0, 0};
    const st::Method methods[2] = {st::Method::kSpacetime, st::Method::kCrossFade};
    const std::size_t frames = std::min<std::size_t>(path.size(), quick ? 20 : 60);
    for (int m = 0; m < 2; ++m) {
      st::SpacetimeRenderOptions ro;
      ro.method = methods[m];
      const auto t0 = std::chrono::steady_clock::now();
      for (std::size_t k = 0; k < frames; ++k) Check(r.Render(path[k], ro), "render");
      ms[m] = 1e3 * Seconds(t0) / static_cast<double>(frames);
    }
    std::printf(
        "   spacetime %.1f ms a frame (%.1f fps), cross-fade %.1f ms (ratio %.2f); goal >= 35 fps: "
        "%s (fields at %d x %d)\n",
        ms[0], 1e3 / ms[0], ms[1], ms[0] / ms[1], 1e3 / ms[0] >= 35 ? "met" : "NOT met",
        cap->fields().width(), cap->fields().height());
    js["speed"] = {{"width", 940},
                   {"height", 560},
                   {"spacetime_ms", ms[0]},
                   {"cross_fade_ms", ms[1]},
                   {"ratio_to_cross_fade", ms[0] / ms[1]},
                   {"threads", std::thread::hardware_concurrency()}};
  }
  Check(report::WriteTextFile(out / "spacetime_bench.json", js.dump(2) + "\n"), "json");
  std::printf("wrote %s/spacetime_bench.json and spacetime_presets.svg\n", out.c_str());
  return 0;
}
