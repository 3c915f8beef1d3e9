// Capture goal: 1024 x 1024 frames at 30 fps sustained for 5 minutes with tracking and JPEG q90
// on 2 cores, with zero dropped frames; CPU per stage.
//
// Frames are rendered ahead (the simulator's renderer, from the cart's camera at poses along
// the gallery's walk path, heading along it) so the renderer is not the limit, then fed through
// an in-bench camera paced at 30 fps on the steady clock, going over the set forwards and
// backwards (the cart drives the path there and back, so consecutive frames stay neighbours).
// A frame the pipeline is too slow to take at its due time is skipped by the camera once its
// 4-buffer ring wraps (a sequence gap), so a blocked camera thread shows up as drops.
//
// Analyzers: `tracker` runs the daemon's Localizer (the live configuration: predicted patches,
// full-frame re-acquisition at decimation 2 every 30 frames), cold: its first fix from a full
// frame, the surveyed map, and wheel odometry from the simulated drive's encoders (the cart is
// driven along the path by the simulator's physics, with slip and encoder noise); the live pose
// is compared with the truth. `placeholder` is a workload of
// about a tracker's size (blur, adaptive threshold and contours at half resolution); `none`
// runs no analyzer.
//
// Baseline in the same run: one TurboJPEG encoder encoding the same frames back to back, alone;
// the pipeline's encode p50 is reported as a ratio to it (1.0 = no slowdown from running
// alongside the other stages).
//
//   capture_bench [--seconds 300] [--frames 60] [--speed 0.4] [--size 1024] [--quality 90]
//                 [--encoders 1] [--analyzer tracker|placeholder|none] [--analyzer-repeat 6]
//                 [--dir DIR] [--preview-hz HZ]
// --preview-hz: with HZ > 0 the sustained run is made twice in the same invocation, without and
// then with the live preview (cart/capture/preview.hpp, a 1024 x 256 panorama at q70 at HZ),
// and the capture figures (drops, fps written, encoder and analyzer p50/p99, CPU per stage) are
// printed for both and as ratios (preview / off). 0 (the default): one run, no preview.
// --speed: the frames are 1/30 s apart at this speed along the path (0.4 m/s: 60 frames cover
// 0.8 m, there and back), so the tracker's prior is as good as on the cart; 0 spreads the set
// over the whole path (0.45 m apart for 60 frames: harder priors, bigger patches).
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <vector>

#include "soi/cart/capture/pipeline.hpp"
#include "soi/cart/capture/preview.hpp"
#include "soi/cart/daemon/localizer.hpp"
#include "soi/cart/daemon/odometry_history.hpp"
#include "soi/common/camera/camera_model.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/common/scene/floor.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/cart_physics.hpp"
#include "soi/hw_sim/render/renderer.hpp"
#include "soi/hw_sim/world/survey.hpp"

namespace {

using namespace soi;
using cart::capture::CaptureCounters;
using cart::capture::DropReason;

struct Args {
  double seconds = 300;
  int frames = 60;
  int size = 1024;
  int quality = 90;
  int encoders = 1;
  std::string analyzer = "placeholder";
  double speed = 0.4;       // m/s along the walk path between frames; 0 spreads the set over it
  int analyzer_repeat = 6;  // ~10 ms per 1024^2 frame here, like AprilTag at decimation 2
  std::string dir;
  double preview_hz = 0;  // > 0: a second run with the preview at this rate, compared
};

Args ParseArgs(int argc, char** argv) {
  Args a;
  CLI::App app{
      "the capture pipeline at the cart's frame rate: frames rendered from the office, "
      "encoded and written by the daemon's pipeline beside an analyzer; drops, fps and "
      "each stage's time and CPU against a lone TurboJPEG encoder"};
  app.add_option("--seconds", a.seconds, "length of the sustained run (s)")->capture_default_str();
  app.add_option("--frames", a.frames, "rendered frames in the set")->capture_default_str();
  app.add_option("--size", a.size, "frame size (px)")->capture_default_str();
  app.add_option("--quality", a.quality, "JPEG quality")->capture_default_str();
  app.add_option("--encoders", a.encoders, "encoder threads")->capture_default_str();
  app.add_option("--analyzer", a.analyzer, "tracker, placeholder or none")->capture_default_str();
  app.add_option("--speed", a.speed, "m/s along the walk path between frames (0: spread)")
      ->capture_default_str();
  app.add_option("--analyzer-repeat", a.analyzer_repeat, "the placeholder's workload")
      ->capture_default_str();
  app.add_option("--dir", a.dir, "the dataset's folder (default: a temporary one, removed)");
  app.add_option("--preview-hz", a.preview_hz,
                 "> 0: a second run with the live preview at this rate")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    std::exit(app.exit(e));
  }
  if (a.seconds <= 0 || a.frames < 1 || a.size < 64 || a.encoders < 1 || a.speed < 0 ||
      a.preview_hz < 0 || a.preview_hz > 60) {
    std::fprintf(stderr,
                 "capture_bench: --seconds > 0, --frames >= 1, --size >= 64, "
                 "--encoders >= 1, --speed >= 0, --preview-hz 0..60\n");
    std::exit(2);
  }
  return a;
}

// Cumulative wheel rotation the encoders read (radians, forward positive).
struct Wheels {
  double left = 0, right = 0;
};

// The rendered frame shown at camera sequence k: the set forwards, then backwards, and again.
std::size_t FrameIndex(std::uint64_t k, std::size_t n) {
  if (n < 2) return 0;
  const std::uint64_t period = 2 * (n - 1);
  const std::uint64_t j = k % period;
  return static_cast<std::size_t>(j < n ? j : period - j);
}

// Paced camera: frame k is due at start + k / fps; frames whose time passed while the pipeline
// was busy are skipped, as a real sensor would overwrite them.
class PacedCamera : public hal::CameraSource {
 public:
  PacedCamera(const std::vector<image::Image>* frames, double fps, std::int64_t end_ns)
      : frames_(frames), period_ns_(static_cast<std::int64_t>(1e9 / fps)), end_ns_(end_ns) {}
  std::string name() const override { return "bench:paced"; }
  Result<hal::FrameFormat> Negotiate(const hal::FrameFormat& w) override { return w; }
  Status SetExposure(const hal::Exposure&) override { return Status::Ok(); }
  Status Dequeue(std::int64_t timeout_ns, hal::CameraFrame* frame) override {
    SteadyClock& clock = SteadyClock::Instance();
    if (start_ns_ == 0) start_ns_ = clock.NowNs();
    const std::int64_t now = clock.NowNs();
    // Like a V4L2 device with a ring of kRing buffers: a frame is lost only when the reader is
    // so late that the ring has wrapped over it.
    constexpr std::int64_t kRing = 4;
    std::uint64_t k = next_;
    const std::int64_t oldest = (now - start_ns_) / period_ns_ - kRing + 1;
    if (static_cast<std::int64_t>(k) < oldest) k = static_cast<std::uint64_t>(oldest);
    const std::int64_t due = start_ns_ + static_cast<std::int64_t>(k) * period_ns_;
    if (due >= end_ns_) {
      clock.SleepFor(std::min<std::int64_t>(timeout_ns, 10'000'000));
      return {StatusCode::kTimeout, "bench over"};
    }
    if (due > now + timeout_ns) {
      clock.SleepFor(timeout_ns);
      return {StatusCode::kTimeout, "not due"};
    }
    clock.SleepUntil(due);
    const image::Image& img = (*frames_)[FrameIndex(k, frames_->size())];
    frame->sequence = k;
    frame->stamp_ns = due;
    frame->format = {img.width(), img.height(), hal::PixelFormat::kRgb24, 30.0};
    frame->data = {img.data(), static_cast<std::size_t>(img.width()) * img.height() * 3};
    frame->buffer_id = 0;
    next_ = k + 1;
    return Status::Ok();
  }
  Status Requeue(int) override { return Status::Ok(); }

 protected:
  Status OnConfigure() override { return Status::Ok(); }
  Status OnActivate() override { return Status::Ok(); }
  Status OnDeactivate() override { return Status::Ok(); }
  Status OnCleanup() override { return Status::Ok(); }

 private:
  const std::vector<image::Image>* frames_;
  std::int64_t period_ns_;
  std::int64_t end_ns_;
  std::int64_t start_ns_ = 0;
  std::uint64_t next_ = 0;
};

// Placeholder for the tracker: the image work an AprilTag detector does at decimation 2
// (decimate, blur, adaptive threshold, contours). Replace with the real tracker's adapter.
class PlaceholderAnalyzer : public cart::capture::FrameAnalyzer {
 public:
  explicit PlaceholderAnalyzer(int repeat) : repeat_(std::max(1, repeat)) {}
  Status Analyze(const cart::capture::FrameView& frame,
                 cart::capture::FrameAnnotations* out) override {
    for (int i = 0; i < repeat_; ++i) Once(frame, out);
    return Status::Ok();
  }

 private:
  void Once(const cart::capture::FrameView& frame, cart::capture::FrameAnnotations* out) {
    const cv::Mat gray = frame.gray.AsMat();
    cv::resize(gray, half_, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    cv::GaussianBlur(half_, blur_, cv::Size(5, 5), 0.8);
    cv::adaptiveThreshold(blur_, bin_, 255, cv::ADAPTIVE_THRESH_MEAN_C, cv::THRESH_BINARY, 15, 5);
    contours_.clear();
    cv::findContours(bin_, contours_, cv::RETR_LIST, cv::CHAIN_APPROX_SIMPLE);
    out->flags |= contours_.size() > 4 ? 0u : dataset::kFlagFewFiducials;
  }

  int repeat_;
  cv::Mat half_, blur_, bin_;
  std::vector<std::vector<cv::Point>> contours_;
};

// The real tracker stage: the daemon's Localizer (FiducialTracker + PoseFilter + the first fix
// from a full frame) as soi-cartd runs it: it starts cold, with no pose, tracks against the
// surveyed map (soi-sim survey's errors: 1 cm, 1 degree, one tag in twenty misread), and
// predicts with the wheel angles the simulated drive's encoders read (slip and encoder noise
// of CartPhysics). The live pose is compared with the truth. Runs on the pipeline's analyzer
// thread; the figures are read after Stop. The camera model is the one the frames are rendered
// with (an oracle on the intrinsics; the demo measures the calibrated cart).
class TrackerAnalyzer : public cart::capture::FrameAnalyzer {
 public:
  static std::unique_ptr<TrackerAnalyzer> Create(const scene::Scene& scene,
                                                 const camera::CameraModel& cam,
                                                 const sim::CartGeometry& geo,
                                                 std::vector<geom::SE2d> truth,
                                                 std::vector<Wheels> encoders) {
    auto a = std::unique_ptr<TrackerAnalyzer>(new TrackerAnalyzer);
    const Result<sim::SimulatedSurvey> survey = sim::SurveyScene(scene, sim::SurveyOptions{});
    if (!survey.ok()) return nullptr;
    Result<fiducial::FiducialMap> map = survey->survey.Map();
    if (!map.ok()) return nullptr;
    cart::daemon::LocalizerOptions lo;
    // The survey's sigma in the bearings (tracking.map_sigma_m, as the demo's cart sets it).
    lo.tracker.map_sigma_m = survey->survey.sigma_position_m;
    lo.filter.T_cart_camera = geom::SE3d(geo.camera_rotation, geo.camera_offset_m);
    lo.filter.odometry.wheel_diameter_m = lo.wheel_diameter_m = geo.wheel_diameter_m;
    lo.filter.odometry.track_width_m = lo.track_width_m = geo.track_width_m;
    auto l = cart::daemon::Localizer::Create(scene, std::move(map).value(), cam, lo, a->odometry_);
    if (!l.ok()) {
      std::fprintf(stderr, "capture_bench: localizer: %s\n", l.status().ToString().c_str());
      return nullptr;
    }
    a->localizer_ = std::move(l).value();
    a->truth_ = std::move(truth);
    a->encoders_ = std::move(encoders);
    return a;
  }

  Status Analyze(const cart::capture::FrameView& frame,
                 cart::capture::FrameAnnotations* out) override {
    const std::size_t i = FrameIndex(frame.sequence, truth_.size());
    // The encoders' reading at this frame: the replay goes there and back, so the wheels turn
    // back by what they turned on the way out.
    if (started_) {
      wheels_.left += encoders_[i].left - encoders_[last_].left;
      wheels_.right += encoders_[i].right - encoders_[last_].right;
    }
    started_ = true;
    last_ = i;
    odometry_.Add({frame.stamp_ns, wheels_.left, wheels_.right, 0, 0});
    const auto t0 = std::chrono::steady_clock::now();
    SOI_RETURN_IF_ERROR(localizer_->Analyze(frame, out));
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const cart::daemon::LivePose live = localizer_->Live();
    const geom::SE2d& t = truth_[i];
    std::lock_guard lock(mu_);
    all_ms_.push_back(ms);
    ++frames_;
    if (!live.valid) {
      ++without_pose_;
      return Status::Ok();
    }
    if (first_fix_frame_ < 0) first_fix_frame_ = static_cast<std::int64_t>(frames_);
    const geom::SE2d& e = live.pose;
    const double dh = geom::SE2d::WrapAngle(e.theta - t.theta);
    if (trace_) {
      std::fprintf(stderr,
                   "trace seq %llu frame %zu: truth (%.3f, %.3f, %.1f) est (%.3f, %.3f, %.1f) "
                   "tags %zu %.1f ms\n",
                   static_cast<unsigned long long>(frame.sequence), i, t.x, t.y,
                   t.theta * 180 / M_PI, e.x, e.y, e.theta * 180 / M_PI, live.visible_ids.size(),
                   ms);
    }
    ++with_pose_;
    se_pos_ += (e.translation() - t.translation()).squaredNorm();
    se_head_ += dh * dh;
    found_ += static_cast<double>(live.visible_ids.size());
    flagged_ += live.source != cart::daemon::LivePoseSource::kFiducials ? 1 : 0;
    return Status::Ok();
  }

  void Print() const {
    std::lock_guard lock(mu_);
    auto pct = [](std::vector<double> v, double q) {
      if (v.empty()) return 0.0;
      std::sort(v.begin(), v.end());
      return v[static_cast<std::size_t>(std::min<double>(v.size() - 1, q * v.size()))];
    };
    const double n = std::max<double>(1, static_cast<double>(with_pose_));
    std::printf(
        "capture_bench: tracker (cold start, surveyed map, encoder odometry) frames=%zu "
        "first_fix_frame=%lld without_pose=%zu tracking_ms p50=%.2f p99=%.2f tags_per_frame=%.2f "
        "frames_on_odometry=%d live_pose_rms pos_mm=%.1f heading_deg=%.3f\n",
        frames_, static_cast<long long>(first_fix_frame_), without_pose_, pct(all_ms_, 0.5),
        pct(all_ms_, 0.99), found_ / n, flagged_, 1e3 * std::sqrt(se_pos_ / n),
        std::sqrt(se_head_ / n) * 180 / M_PI);
  }

 private:
  TrackerAnalyzer() = default;
  cart::daemon::OdometryHistory odometry_{60'000'000'000};
  std::unique_ptr<cart::daemon::Localizer> localizer_;
  std::vector<geom::SE2d> truth_;
  std::vector<Wheels> encoders_;
  Wheels wheels_;
  bool started_ = false;
  bool trace_ = std::getenv("SOI_CAPTURE_BENCH_TRACE") != nullptr;  // a line per frame
  std::size_t last_ = 0;
  mutable std::mutex mu_;
  std::vector<double> all_ms_;
  std::size_t frames_ = 0, with_pose_ = 0, without_pose_ = 0;
  std::int64_t first_fix_frame_ = -1;
  double se_pos_ = 0, se_head_ = 0, found_ = 0;
  int flagged_ = 0;
};

double Percent(std::int64_t cpu_ns, double wall_s) {
  return 100.0 * static_cast<double>(cpu_ns) * 1e-9 / wall_s;
}

// Times the wrapped analyzer (or nothing, for --analyzer none: the pipeline's gray
// conversion and the preview's offer are then all the analyzer thread does).
class TimedAnalyzer : public cart::capture::FrameAnalyzer {
 public:
  explicit TimedAnalyzer(cart::capture::FrameAnalyzer* inner) : inner_(inner) {}
  Status Analyze(const cart::capture::FrameView& frame,
                 cart::capture::FrameAnnotations* out) override {
    const auto t0 = std::chrono::steady_clock::now();
    Status st = inner_ != nullptr ? inner_->Analyze(frame, out) : Status::Ok();
    ms_.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    return st;
  }
  // Called after the pipeline stopped.
  double Quantile(double q) {
    if (ms_.empty()) return 0;
    std::sort(ms_.begin(), ms_.end());
    return ms_[static_cast<std::size_t>(q * static_cast<double>(ms_.size() - 1))];
  }

 private:
  cart::capture::FrameAnalyzer* inner_;
  std::vector<double> ms_;  // the analyzer thread's only
};

struct RunResult {
  double preview_hz = 0;
  CaptureCounters c;
  cart::capture::PreviewCounters preview;
  Status stop;
  double wall = 0;
  double proc_cpu_pct = 0;
  std::uint64_t dropped = 0;
  double fps_written = 0;
  double analyze_p50 = 0, analyze_p99 = 0;
  std::unique_ptr<TrackerAnalyzer> tracker;

  double CpuPct(std::int64_t ns) const { return Percent(ns, wall); }
  void Print(const Args& args, double base_p50) const {
    std::string reasons;
    for (int i = 0; i < cart::capture::kDropReasonCount; ++i) {
      if (c.dropped[i] != 0) {
        reasons += " " + std::string(DropReasonName(static_cast<DropReason>(i))) + "=" +
                   std::to_string(c.dropped[i]);
      }
    }
    std::printf(
        "capture_bench: size=%d fps=30 seconds=%.1f frames_set=%d quality=%d encoders=%d "
        "analyzer=%s preview_hz=%.1f captured=%llu written=%llu dropped=%llu%s%s cpu_pct "
        "capture=%.1f analyze=%.1f encode=%.1f write=%.1f process=%.1f encode_ms p50=%.2f "
        "p99=%.2f analyze_ms p50=%.2f p99=%.2f baseline_encode_ms p50=%.2f encode_ratio=%.2f "
        "write_MBps=%.1f fps_written=%.2f goal=%s\n",
        args.size, wall, args.frames, args.quality, args.encoders, args.analyzer.c_str(),
        preview_hz, static_cast<unsigned long long>(c.captured),
        static_cast<unsigned long long>(c.written), static_cast<unsigned long long>(dropped),
        reasons.empty() ? "" : " (", reasons.empty() ? "" : (reasons + " )").c_str(),
        CpuPct(c.cpu.capture_ns), CpuPct(c.cpu.analyze_ns), CpuPct(c.cpu.encode_ns),
        CpuPct(c.cpu.write_ns), proc_cpu_pct, c.encode_ms_p50, c.encode_ms_p99, analyze_p50,
        analyze_p99, base_p50, c.encode_ms_p50 / base_p50,
        static_cast<double>(c.bytes_written) / 1e6 / wall, fps_written,
        dropped == 0 && stop.ok() ? "met" : "missed");
    if (preview_hz > 0) {
      std::printf(
          "capture_bench: preview hz=%.1f offered=%llu encoded=%llu skipped=%llu (rate %llu, "
          "replaced %llu) errors=%llu encode_ms p50=%.2f p99=%.2f cpu_pct=%.1f kB_per_frame=%.1f\n",
          preview_hz, static_cast<unsigned long long>(preview.offered),
          static_cast<unsigned long long>(preview.encoded),
          static_cast<unsigned long long>(preview.skipped()),
          static_cast<unsigned long long>(preview.skipped_rate),
          static_cast<unsigned long long>(preview.replaced),
          static_cast<unsigned long long>(preview.errors), preview.encode_ms_p50,
          preview.encode_ms_p99, CpuPct(preview.cpu_ns),
          preview.encoded > 0
              ? static_cast<double>(preview.bytes) / 1e3 / static_cast<double>(preview.encoded)
              : 0.0);
    }
    if (tracker != nullptr) {
      std::printf("capture_bench: analyze_errors=%llu\n",
                  static_cast<unsigned long long>(c.analyze_errors));
      tracker->Print();
    }
  }
};

// One sustained run of args.seconds; preview_hz 0: no preview encoder.
std::optional<RunResult> SustainedRun(const Args& args, double preview_hz,
                                      const std::vector<image::Image>& frames,
                                      const std::vector<geom::SE2d>& truth,
                                      const std::vector<Wheels>& encoders,
                                      const scene::Scene& scene, const camera::CameraModel& cam,
                                      const sim::CartGeometry& geo) {
  RunResult res;
  res.preview_hz = preview_hz;
  const std::filesystem::path dir = args.dir.empty()
                                        ? std::filesystem::temp_directory_path() /
                                              ("soi-capture-bench-" + std::to_string(getpid()))
                                        : std::filesystem::path(args.dir);
  std::filesystem::remove_all(dir);
  std::unique_ptr<cart::capture::PreviewEncoder> preview;
  if (preview_hz > 0) {
    cart::capture::PreviewOptions po;
    po.hz = preview_hz;
    auto p = cart::capture::PreviewEncoder::Create(cam, po);
    if (!p.ok()) {
      std::fprintf(stderr, "capture_bench: preview: %s\n", p.status().ToString().c_str());
      return std::nullopt;
    }
    preview = std::move(*p);
  }
  const std::int64_t start = SteadyClock::Instance().NowNs();
  const std::int64_t end = start + static_cast<std::int64_t>(args.seconds * 1e9);
  PacedCamera camera(&frames, 30.0, end);
  (void)camera.Configure();
  (void)camera.Activate();
  PlaceholderAnalyzer analyzer(args.analyzer_repeat);
  cart::capture::FrameAnalyzer* inner = nullptr;
  if (args.analyzer == "placeholder") {
    inner = &analyzer;
  } else if (args.analyzer == "tracker") {
    res.tracker = TrackerAnalyzer::Create(scene, cam, geo, truth, encoders);
    if (res.tracker == nullptr) {
      std::fprintf(stderr, "capture_bench: cannot create the tracker\n");
      return std::nullopt;
    }
    inner = res.tracker.get();
  } else if (args.analyzer != "none") {
    std::fprintf(stderr, "capture_bench: --analyzer must be tracker, placeholder or none\n");
    std::exit(2);
  }
  TimedAnalyzer timed(inner);
  cart::capture::PipelineDeps deps;
  deps.camera = &camera;
  deps.analyzer = &timed;
  deps.preview = preview.get();
  cart::capture::CaptureOptions opt;
  opt.jpeg_quality = args.quality;
  opt.encoder_threads = args.encoders;
  opt.disk_reserve_bytes = std::uint64_t{1} << 30;
  opt.durability.every_frames = 30;  // one commit a second
  timespec cpu0{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu0);
  auto pipeline = cart::capture::CapturePipeline::Start(
      dir, {}, {args.size, args.size, hal::PixelFormat::kRgb24, 30.0}, opt, deps);
  if (!pipeline.ok()) {
    std::fprintf(stderr, "capture_bench: %s\n", pipeline.status().ToString().c_str());
    return std::nullopt;
  }
  int last_report = 0;
  while (SteadyClock::Instance().NowNs() < end &&
         (*pipeline)->stop_info().reason == cart::capture::StopReason::kNone) {
    SteadyClock::Instance().SleepFor(200'000'000);
    const int el = static_cast<int>((SteadyClock::Instance().NowNs() - start) / kNanosPerSecond);
    if (el / 30 > last_report) {
      last_report = el / 30;
      const CaptureCounters c = (*pipeline)->counters();
      std::fprintf(
          stderr, "capture_bench: %d s: captured %llu written %llu dropped %llu\n", el,
          static_cast<unsigned long long>(c.captured), static_cast<unsigned long long>(c.written),
          static_cast<unsigned long long>(c.dropped_total() + c.drops(DropReason::kCameraGap)));
    }
  }
  res.stop = (*pipeline)->Stop();
  if (preview) {
    preview->Stop();
    res.preview = preview->counters();
  }
  res.wall = static_cast<double>(SteadyClock::Instance().NowNs() - start) * 1e-9;
  timespec cpu1{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu1);
  const double proc_cpu = static_cast<double>(cpu1.tv_sec - cpu0.tv_sec) +
                          static_cast<double>(cpu1.tv_nsec - cpu0.tv_nsec) * 1e-9;
  res.proc_cpu_pct = 100.0 * proc_cpu / res.wall;
  res.c = (*pipeline)->counters();
  std::filesystem::remove_all(dir);
  if (!res.stop.ok())
    std::fprintf(stderr, "capture_bench: stop: %s\n", res.stop.ToString().c_str());
  res.dropped = res.c.dropped_total() + res.c.drops(DropReason::kCameraGap);
  res.fps_written = static_cast<double>(res.c.written) / res.wall;
  res.analyze_p50 = timed.Quantile(0.50);
  res.analyze_p99 = timed.Quantile(0.99);
  return res;
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = ParseArgs(argc, argv);

  // --- frames rendered ahead along the gallery's walk path
  auto scene = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
  if (!scene.ok()) {
    std::fprintf(stderr, "capture_bench: %s\n", scene.status().ToString().c_str());
    return 1;
  }
  const double r = args.size / 2.0;
  auto cam = camera::CreateCameraModel({"paraboloid",
                                        1,
                                        args.size,
                                        args.size,
                                        {{"focal_radius", r}, {"cx", r - 0.5}, {"cy", r - 0.5}}});
  auto renderer = sim::SceneRenderer::Create(*scene);
  if (!cam.ok() || !renderer.ok() || !scene->walk_path || scene->walk_path->points.size() < 2) {
    std::fprintf(stderr, "capture_bench: cannot set up the renderer or the walk path\n");
    return 1;
  }
  const auto& pts = scene->walk_path->points;
  std::vector<double> cum{0};
  for (std::size_t i = 1; i < pts.size(); ++i)
    cum.push_back(cum.back() + (pts[i] - pts[i - 1]).norm());
  std::vector<image::Image> frames;
  std::vector<geom::SE2d> truth;
  std::vector<Wheels> encoders;
  const sim::CartGeometry geo;
  const auto t_render = std::chrono::steady_clock::now();
  sim::RenderOptions ropt;
  ropt.threads = 2;
  ropt.read_noise = 0.01;
  // The cart is driven along the path by the simulator's physics, which slips (1 % +- 0.5 %) and
  // whose encoders are noisy: the truth is where it went, the encoders what it read.
  std::optional<sim::CartPhysics> physics;
  sim::SlipModel slip;
  slip.mean = 0.01;
  slip.stddev = 0.005;
  slip.encoder_noise_rad = 0.0005;
  Wheels read;
  for (int k = 0; k < args.frames; ++k) {
    const double s = args.speed > 0 ? std::fmod(args.speed * k / 30.0, cum.back())
                                    : cum.back() * k / args.frames;
    std::size_t i = 1;
    while (i + 1 < cum.size() && cum[i] < s) ++i;
    const double t = (s - cum[i - 1]) / std::max(1e-9, cum[i] - cum[i - 1]);
    const geom::Vec2d p = pts[i - 1] + t * (pts[i] - pts[i - 1]);
    const geom::Vec2d dir = pts[i] - pts[i - 1];
    const geom::SE2d target{p.x(), p.y(), std::atan2(dir.y(), dir.x())};
    if (!physics) {
      physics.emplace(geo, std::vector<sim::Segment2>{}, target, 2026);
      physics->SetSlip(slip);
    } else {
      // Wheel speeds that would take the cart from where it is to the path's next point in a
      // frame period (turn, then drive, then turn), in 10 physics steps each.
      const geom::SE2d from = physics->pose();
      const geom::Vec2d d(target.x - from.x, target.y - from.y);
      double turn1 = 0, drive = d.norm();
      if (drive > 1e-9) turn1 = geom::SE2d::WrapAngle(std::atan2(d.y(), d.x()) - from.theta);
      const double turn2 = geom::SE2d::WrapAngle(target.theta - from.theta - turn1);
      const double rad = 0.5 * geo.wheel_diameter_m, half_w = 0.5 * geo.track_width_m;
      const double dt = 1.0 / 30.0 / 30.0;
      for (const auto& [wl, wr] : {std::pair{-turn1 * half_w / rad, turn1 * half_w / rad},
                                   std::pair{drive / rad, drive / rad},
                                   std::pair{-turn2 * half_w / rad, turn2 * half_w / rad}}) {
        for (int step = 0; step < 10; ++step) {
          const sim::StepResult st = physics->Step(dt, wl / (10 * dt), wr / (10 * dt));
          read.left += st.left_wheel_rad;
          read.right += st.right_wheel_rad;
        }
      }
    }
    truth.push_back(physics->pose());
    encoders.push_back(read);
    ropt.seed = static_cast<std::uint64_t>(k);
    sim::RenderedFrame rf;
    if (!(*renderer)->Render(**cam, sim::CameraPoseOf(geo, truth.back()), ropt, &rf).ok()) {
      std::fprintf(stderr, "capture_bench: render failed\n");
      return 1;
    }
    frames.push_back(std::move(rf.rgb));
  }
  const double render_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_render).count();
  std::fprintf(stderr, "capture_bench: rendered %d frames of %dx%d in %.1f s\n", args.frames,
               args.size, args.size, render_s);

  // --- baseline: one encoder alone on the same frames
  auto enc = image::JpegEncoder::Create();
  image::JpegEncodeOptions jopt;
  jopt.quality = args.quality;
  std::vector<double> base_ms;
  std::vector<std::uint8_t> out;
  for (int rep = 0; rep < 2; ++rep) {
    for (const image::Image& img : frames) {
      const auto t0 = std::chrono::steady_clock::now();
      if (!enc->EncodeTo(img, jopt, &out).ok()) return 1;
      base_ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  std::sort(base_ms.begin(), base_ms.end());
  const double base_p50 = base_ms[base_ms.size() / 2];

  // --- the sustained runs: without the preview, then (--preview-hz > 0) with it
  std::vector<RunResult> results;
  for (const double hz :
       args.preview_hz > 0 ? std::vector<double>{0.0, args.preview_hz} : std::vector<double>{0.0}) {
    std::optional<RunResult> run =
        SustainedRun(args, hz, frames, truth, encoders, *scene, **cam, geo);
    if (!run) return 1;
    run->Print(args, base_p50);
    results.push_back(std::move(*run));
  }
  if (results.size() == 2) {
    const RunResult& off = results[0];
    const RunResult& on = results[1];
    auto ratio = [](double a, double b) { return b > 0 ? a / b : 0.0; };
    std::printf(
        "capture_bench: preview %.1f Hz vs off: dropped %llu vs %llu, fps_written ratio=%.3f, "
        "encode_ms p50 ratio=%.3f p99 ratio=%.3f, analyze_ms p50 ratio=%.3f p99 ratio=%.3f, "
        "cpu ratio capture=%.2f analyze=%.2f encode=%.2f write=%.2f process=%.2f; preview "
        "thread cpu_pct=%.1f\n",
        args.preview_hz, static_cast<unsigned long long>(on.dropped),
        static_cast<unsigned long long>(off.dropped), ratio(on.fps_written, off.fps_written),
        ratio(on.c.encode_ms_p50, off.c.encode_ms_p50),
        ratio(on.c.encode_ms_p99, off.c.encode_ms_p99), ratio(on.analyze_p50, off.analyze_p50),
        ratio(on.analyze_p99, off.analyze_p99),
        ratio(on.CpuPct(on.c.cpu.capture_ns), off.CpuPct(off.c.cpu.capture_ns)),
        ratio(on.CpuPct(on.c.cpu.analyze_ns), off.CpuPct(off.c.cpu.analyze_ns)),
        ratio(on.CpuPct(on.c.cpu.encode_ns), off.CpuPct(off.c.cpu.encode_ns)),
        ratio(on.CpuPct(on.c.cpu.write_ns), off.CpuPct(off.c.cpu.write_ns)),
        ratio(on.proc_cpu_pct, off.proc_cpu_pct), on.CpuPct(on.preview.cpu_ns));
  }
  return 0;
}
