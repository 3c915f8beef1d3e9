// The soak: soi-cartd against soi-sim in lockstep (clock: lockstep, as fast as the machine
// allows) capturing the office run after run for SOI_SOAK_SIM_S seconds of simulator time
// (scripts/soak: 8 hours; the hil sample: a few minutes), stopped every 15 s of simulator time
// in turn by a pause, a stop, an e-stop, a SIGKILL of the daemon and nothing, and resumed after
// each. Sampled after every stop: the daemon's resident memory and open file descriptors, the
// frame rate, the live pose against the truth and the filter's own 3-sigma. Written to
// SOI_SOAK_OUT (soak.csv, soak.svg); asserted: descriptors flat and memory within a bound in
// each life of the daemon, the frame rate at the camera's, the live pose without drift, every
// kind of stop resumed, every committed frame readable.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cartd_harness.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/host/report/html.hpp"

namespace soi::cart {
namespace {

namespace pb = ::soi::v1::cart;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

enum class Stop { kPause, kStopRun, kEstop, kKill, kNone };
constexpr Stop kStops[] = {Stop::kPause, Stop::kStopRun, Stop::kEstop, Stop::kKill, Stop::kNone};
const char* StopName(Stop s) {
  switch (s) {
    case Stop::kPause: return "pause";
    case Stop::kStopRun: return "stop";
    case Stop::kEstop: return "estop";
    case Stop::kKill: return "sigkill";
    case Stop::kNone: return "none";
  }
  return "?";
}

struct Sample {
  double wall_s = 0, sim_s = 0;
  int life = 0;  // which process of the daemon (a SIGKILL starts the next)
  double rss_mb = 0;
  int fds = 0;
  double frame_rate_hz = 0;
  double pose_error_m = -1, bound_m = 0;  // -1: no pose or truth for it
  std::string after;                      // the stop just resumed
};

double RssMb(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0;
}

int OpenFds(pid_t pid) {
  std::error_code ec;
  int n = 0;
  for (auto it = fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec);
       !ec && it != fs::directory_iterator(); it.increment(ec))
    ++n;
  return n;
}

double EnvSeconds(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::atof(v) : fallback;
}

class CartdSoak : public ::testing::Test, protected hil::CartdHarness {
 protected:
  void SetUp() override {
    Open("cartd-soak");
    lockstep_ = true;
  }
  void TearDown() override { Close(HasFailure()); }

  double SimSeconds() {
    auto t = simc_->Now();
    EXPECT_TRUE(t.ok()) << t.status().ToString();
    return t.ok() ? static_cast<double>(*t) * 1e-9 : 0;
  }
  // Waits until the simulator is `seconds` further on, or the run leaves RUNNING.
  pb::Status RunFor(double seconds) {
    const double until = SimSeconds() + seconds;
    pb::Status s;
    const auto deadline = std::chrono::steady_clock::now() + 600s;
    while (std::chrono::steady_clock::now() < deadline) {
      s = GetStatus();
      if (s.run() != pb::RUN_STATE_RUNNING || SimSeconds() >= until) return s;
      std::this_thread::sleep_for(50ms);
    }
    ADD_FAILURE() << "the simulator did not move " << seconds << " s in 600 s";
    return s;
  }
  Sample Take(const pb::Status& s, int life, const std::string& after, double wall_s) {
    Sample x;
    x.wall_s = wall_s;
    x.sim_s = SimSeconds();
    x.life = life;
    x.rss_mb = RssMb(cartd_->pid());
    x.fds = OpenFds(cartd_->pid());
    x.frame_rate_hz = s.capture().frame_rate_hz();
    x.after = after;
    auto truth = simc_->TruthAt(s.time_ns());
    if (s.pose_source() != pb::POSE_SOURCE_NONE && truth.ok() && s.pose().covariance_size() == 9) {
      x.pose_error_m = std::hypot(s.pose().x() - truth->cart.x, s.pose().y() - truth->cart.y);
      x.bound_m = 3 * std::sqrt(s.pose().covariance(0) + s.pose().covariance(4));
    }
    return x;
  }
};

TEST_F(CartdSoak, RunAfterRunWithEveryKindOfStopStaysFlat) {
  const double target_s = EnvSeconds("SOI_SOAK_SIM_S", 240);
  const char* out_env = std::getenv("SOI_SOAK_OUT");
  const fs::path out =
      out_env != nullptr && *out_env != '\0' ? fs::path(out_env) : fs::path(Path("out"));
  fs::create_directories(out);
  ASSERT_NO_FATAL_FAILURE(Start());
  const auto t0 = std::chrono::steady_clock::now();
  auto wall = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  int run = 0, life = 0, cycle = 0;
  std::string name = "soak-0";
  StartRun(name);
  WaitMoving();
  std::vector<Sample> samples;
  std::map<std::string, int> resumed;
  const double sim0 = SimSeconds();
  while (SimSeconds() - sim0 < target_s && !HasFailure()) {
    pb::Status s = RunFor(15);
    // Near a run's end a stop could race the run finishing: let it finish instead.
    while (s.run() == pb::RUN_STATE_RUNNING && s.rows_total() - s.rows_done() < 2) s = RunFor(15);
    if (s.run() == pb::RUN_STATE_DONE) {
      // A whole office covered: the next run.
      name = "soak-" + std::to_string(++run);
      StartRun(name);
      WaitMoving();
      continue;
    }
    ASSERT_EQ(s.run(), pb::RUN_STATE_RUNNING) << s.run_end_reason() << " " << s.stop_reason();
    const Stop stop = kStops[cycle++ % std::size(kStops)];
    samples.push_back(Take(s, life, "", wall()));
    switch (stop) {
      case Stop::kPause: {
        pb::Request p;
        p.mutable_pause_run();
        ASSERT_TRUE(CallStatus(p).ok());
        WaitFor([](const pb::Status& x) { return x.run() == pb::RUN_STATE_PAUSED; }, 30s,
                "the pause");
        EnableAndResume();
        break;
      }
      case Stop::kStopRun: {
        pb::Request p;
        p.mutable_stop_run();
        ASSERT_TRUE(CallStatus(p).ok());
        WaitFor([](const pb::Status& x) { return x.run() == pb::RUN_STATE_STOPPED; }, 30s,
                "the stop");
        StartRun(name, /*resume=*/true);
        WaitMoving();
        break;
      }
      case Stop::kEstop: {
        Inject("failure estop press");
        WaitFor([](const pb::Status& x) { return x.safety() == pb::SAFETY_STATE_ESTOP_LATCHED; },
                30s, "the e-stop latch");
        Inject("failure estop release");
        pb::Request r;
        r.mutable_rearm();
        WaitFor([&](const pb::Status&) { return CallStatus(r).ok(); }, 30s, "the re-arm");
        EnableAndResume();
        break;
      }
      case Stop::kKill: {
        api_.reset();
        kill(cartd_->pid(), SIGKILL);
        cartd_->Wait();
        ++life;
        ASSERT_NO_FATAL_FAILURE(StartCartd());
        StartRun(name, /*resume=*/true);
        WaitMoving();
        break;
      }
      case Stop::kNone: break;
    }
    ++resumed[StopName(stop)];
    samples.push_back(Take(GetStatus(), life, StopName(stop), wall()));
    if (samples.size() % 20 == 0) {
      std::printf("soak: %.0f of %.0f s of simulator time, %.0f s wall, run %d, life %d\n",
                  SimSeconds() - sim0, target_s, wall(), run, life);
      std::fflush(stdout);
    }
  }
  // The curve, as numbers and as a picture (also when the soak stopped short: what it saw).
  std::ofstream csv(out / "soak.csv");
  csv << "wall_s,sim_s,life,rss_mb,fds,frame_rate_hz,pose_error_m,bound_m,after\n";
  report::PlotSeries rss{"resident memory (MB)", "#4a7bd0", {}, {}};
  report::PlotSeries fds{"open descriptors", "#d07b4a", {}, {}};
  for (const Sample& x : samples) {
    csv << x.wall_s << ',' << x.sim_s << ',' << x.life << ',' << x.rss_mb << ',' << x.fds << ','
        << x.frame_rate_hz << ',' << x.pose_error_m << ',' << x.bound_m << ',' << x.after << '\n';
    rss.x.push_back((x.sim_s - sim0) / 3600);
    rss.y.push_back(x.rss_mb);
    fds.x.push_back((x.sim_s - sim0) / 3600);
    fds.y.push_back(x.fds);
  }
  csv.close();
  ASSERT_TRUE(
      report::WriteTextFile(out / "soak.svg",
                            report::LinePlotSvg({rss, fds}, "soi-cartd over a lockstep soak",
                                                "simulator time (h)", "MB / count"))
          .ok());
  ASSERT_FALSE(HasFailure()) << "the soak stopped after " << SimSeconds() - sim0
                             << " s of simulator time; its samples so far are in " << out;

  // Flat within each life of the daemon: descriptors to within two (a client's socket), memory
  // within 32 MB of its value after the first stop (the slots and codecs are allocated by then).
  double worst_growth_mb = 0;
  int worst_fds = 0;
  for (int l = 0; l <= life; ++l) {
    std::vector<const Sample*> in;
    for (const Sample& x : samples)
      if (x.life == l && !x.after.empty()) in.push_back(&x);
    if (in.size() < 2) continue;
    int lo = in.front()->fds, hi = lo;
    for (const Sample* x : in) {
      lo = std::min(lo, x->fds);
      hi = std::max(hi, x->fds);
      worst_growth_mb = std::max(worst_growth_mb, x->rss_mb - in.front()->rss_mb);
    }
    worst_fds = std::max(worst_fds, hi - lo);
  }
  int rate_ok = 0, rate_n = 0, within = 0;
  std::vector<double> errors;  // while moving, in order
  for (const Sample& x : samples) {
    if (!x.after.empty()) continue;  // while moving, before a stop
    ++rate_n;
    rate_ok += x.frame_rate_hz >= 9.0 && x.frame_rate_hz <= 11.0;
    if (x.pose_error_m < 0) continue;
    errors.push_back(x.pose_error_m);
    within += x.pose_error_m <= x.bound_m;
  }
  const std::size_t third = errors.size() / 3;
  auto mean = [&](std::size_t a, std::size_t b) {
    double m = 0;
    for (std::size_t i = a; i < b; ++i) m += errors[i];
    return b > a ? m / static_cast<double>(b - a) : 0.0;
  };
  const double first_mm = 1e3 * mean(0, third);
  const double last_mm = 1e3 * mean(errors.size() - third, errors.size());
  const double worst_mm =
      errors.empty() ? 0.0 : 1e3 * *std::max_element(errors.begin(), errors.end());
  std::printf(
      "soak: %.0f s of simulator time in %.0f s wall (%.2f x real time), %d runs, %d lives of "
      "the daemon, %zu samples; memory growth at most %.1f MB, descriptors within %d; frame "
      "rate at 10 Hz in %d of %d; live pose error %.1f mm in the first third, %.1f mm in the "
      "last, %.1f mm at worst; within the filter's own 3-sigma in %d of %zu\n",
      SimSeconds() - sim0, wall(), (SimSeconds() - sim0) / wall(), run + 1, life + 1,
      samples.size(), worst_growth_mb, worst_fds, rate_ok, rate_n, first_mm, last_mm, worst_mm,
      within, errors.size());
  for (const auto& [k, n] : resumed) std::printf("soak: resumed after %s %d times\n", k.c_str(), n);
  EXPECT_LE(worst_fds, 2);
  EXPECT_LE(worst_growth_mb, 32.0);
  EXPECT_GE(rate_ok * 10, rate_n * 9);
  // No drift: the live pose is as good at the end as at the start (the survey's errors are
  // common to every frame, so the filter's own 3-sigma, which treats them as white, is not a
  // bound; it is reported), and never beyond 5 cm (the hil run's goal is 3 cm RMS).
  EXPECT_LE(last_mm, first_mm + 10.0);
  EXPECT_LE(worst_mm, 50.0);
  if (target_s >= 15 * 5 * 1.5) {
    for (Stop k : kStops) EXPECT_GE(resumed[StopName(k)], 1) << StopName(k);
  }
  // Every run's committed frames read back.
  for (int r = 0; r <= run; ++r) {
    auto check = dataset::CheckDataset(Path("runs/soak-" + std::to_string(r) + "/dataset"));
    ASSERT_TRUE(check.ok()) << check.status().ToString();
    EXPECT_TRUE(check->issues.empty()) << "run " << r;
  }
}

}  // namespace
}  // namespace soi::cart
