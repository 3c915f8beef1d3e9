// Capture goal: 1024 x 1024 frames at 30 fps sustained for 5 minutes with tracking and JPEG q90
// on 2 cores, with zero dropped frames; CPU per stage.
//
// Frames are rendered ahead (the simulator's renderer, gallery walk path) so the renderer is not
// the limit, then fed through an in-bench camera paced at 30 fps on the steady clock, looping
// over the set. A frame the pipeline is too slow to take at its due time is skipped by the
// camera once its 4-buffer ring wraps (a sequence gap), so a blocked camera thread shows up as
// drops. The analyzer stage runs
// a placeholder workload of about a tracker's size (blur, adaptive threshold and contours at half
// resolution) until the real tracker is plugged in through the same FrameAnalyzer interface.
//
// Baseline in the same run: one TurboJPEG encoder encoding the same frames back to back, alone;
// the pipeline's encode p50 is reported as a ratio to it (1.0 = no slowdown from running
// alongside the other stages).
//
//   capture_bench [--seconds 300] [--frames 60] [--size 1024] [--quality 90] [--encoders 1]
//                 [--analyzer placeholder|none] [--analyzer-repeat 6] [--dir DIR]
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "soi/cart/capture/pipeline.hpp"
#include "soi/common/camera/camera_model.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/render/renderer.hpp"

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
  int analyzer_repeat = 6;  // ~10 ms per 1024^2 frame here, like AprilTag at decimation 2
  std::string dir;
};

Args ParseArgs(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    const char* v = i + 1 < argc ? argv[i + 1] : nullptr;
    auto need = [&] {
      if (!v) {
        std::fprintf(stderr, "capture_bench: %s needs a value\n", k.c_str());
        std::exit(2);
      }
      ++i;
      return std::string(v);
    };
    if (k == "--seconds")
      a.seconds = std::atof(need().c_str());
    else if (k == "--frames")
      a.frames = std::atoi(need().c_str());
    else if (k == "--size")
      a.size = std::atoi(need().c_str());
    else if (k == "--quality")
      a.quality = std::atoi(need().c_str());
    else if (k == "--encoders")
      a.encoders = std::atoi(need().c_str());
    else if (k == "--analyzer")
      a.analyzer = need();
    else if (k == "--dir")
      a.dir = need();
    else {
      std::fprintf(stderr, "capture_bench: unknown argument '%s'\n", k.c_str());
      std::exit(2);
    }
  }
  if (a.seconds <= 0 || a.frames < 1 || a.size < 64 || a.encoders < 1) {
    std::fprintf(stderr,
                 "capture_bench: --seconds > 0, --frames >= 1, --size >= 64, "
                 "--encoders >= 1\n");
    std::exit(2);
  }
  return a;
}

// Paced camera: frame k is due at start + k / fps; frames whose time passed while the pipeline
// was busy are skipped, as a real sensor would overwrite them.
class PacedCamera : public cart::hal::CameraSource {
 public:
  PacedCamera(const std::vector<image::Image>* frames, double fps, std::int64_t end_ns)
      : frames_(frames), period_ns_(static_cast<std::int64_t>(1e9 / fps)), end_ns_(end_ns) {}
  std::string name() const override { return "bench:paced"; }
  Result<cart::hal::FrameFormat> Negotiate(const cart::hal::FrameFormat& w) override { return w; }
  Status SetExposure(const cart::hal::Exposure&) override { return Status::Ok(); }
  Status Dequeue(std::int64_t timeout_ns, cart::hal::CameraFrame* frame) override {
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
    const image::Image& img = (*frames_)[k % frames_->size()];
    frame->sequence = k;
    frame->stamp_ns = due;
    frame->format = {img.width(), img.height(), cart::hal::PixelFormat::kRgb24, 30.0};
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

double Percent(std::int64_t cpu_ns, double wall_s) {
  return 100.0 * static_cast<double>(cpu_ns) * 1e-9 / wall_s;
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
  const auto t_render = std::chrono::steady_clock::now();
  sim::RenderOptions ropt;
  ropt.threads = 2;
  ropt.read_noise = 0.01;
  for (int k = 0; k < args.frames; ++k) {
    const double s = cum.back() * k / args.frames;
    std::size_t i = 1;
    while (i + 1 < cum.size() && cum[i] < s) ++i;
    const double t = (s - cum[i - 1]) / std::max(1e-9, cum[i] - cum[i - 1]);
    const geom::Vec2d p = pts[i - 1] + t * (pts[i] - pts[i - 1]);
    ropt.seed = static_cast<std::uint64_t>(k);
    sim::RenderedFrame rf;
    if (!(*renderer)->Render(**cam, geom::SE3d::Translation({p.x(), p.y(), 1.6}), ropt, &rf).ok()) {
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
  for (int rep = 0; rep < 2; ++rep)
    for (const image::Image& img : frames) {
      const auto t0 = std::chrono::steady_clock::now();
      if (!enc->EncodeTo(img, jopt, &out).ok()) return 1;
      base_ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
  std::sort(base_ms.begin(), base_ms.end());
  const double base_p50 = base_ms[base_ms.size() / 2];

  // --- the sustained run
  const std::filesystem::path dir = args.dir.empty()
                                        ? std::filesystem::temp_directory_path() /
                                              ("soi-capture-bench-" + std::to_string(getpid()))
                                        : std::filesystem::path(args.dir);
  std::filesystem::remove_all(dir);
  const std::int64_t start = SteadyClock::Instance().NowNs();
  const std::int64_t end = start + static_cast<std::int64_t>(args.seconds * 1e9);
  PacedCamera camera(&frames, 30.0, end);
  (void)camera.Configure();
  (void)camera.Activate();
  PlaceholderAnalyzer analyzer(args.analyzer_repeat);
  cart::capture::PipelineDeps deps;
  deps.camera = &camera;
  if (args.analyzer == "placeholder") deps.analyzer = &analyzer;
  cart::capture::CaptureOptions opt;
  opt.jpeg_quality = args.quality;
  opt.encoder_threads = args.encoders;
  opt.disk_reserve_bytes = std::uint64_t{1} << 30;
  opt.durability.every_frames = 30;  // one commit a second
  timespec cpu0{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu0);
  auto pipeline = cart::capture::CapturePipeline::Start(
      dir, {}, {args.size, args.size, cart::hal::PixelFormat::kRgb24, 30.0}, opt, deps);
  if (!pipeline.ok()) {
    std::fprintf(stderr, "capture_bench: %s\n", pipeline.status().ToString().c_str());
    return 1;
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
  const Status st = (*pipeline)->Stop();
  const double wall = static_cast<double>(SteadyClock::Instance().NowNs() - start) * 1e-9;
  timespec cpu1{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu1);
  const double proc_cpu = static_cast<double>(cpu1.tv_sec - cpu0.tv_sec) +
                          static_cast<double>(cpu1.tv_nsec - cpu0.tv_nsec) * 1e-9;
  const CaptureCounters c = (*pipeline)->counters();
  std::filesystem::remove_all(dir);
  if (!st.ok()) std::fprintf(stderr, "capture_bench: stop: %s\n", st.ToString().c_str());

  const std::uint64_t dropped = c.dropped_total() + c.drops(DropReason::kCameraGap);
  std::string reasons;
  for (int i = 0; i < cart::capture::kDropReasonCount; ++i)
    if (c.dropped[i] != 0)
      reasons += " " + std::string(DropReasonName(static_cast<DropReason>(i))) + "=" +
                 std::to_string(c.dropped[i]);
  std::printf(
      "capture_bench: size=%d fps=30 seconds=%.1f frames_set=%d quality=%d encoders=%d "
      "analyzer=%s captured=%llu written=%llu dropped=%llu%s%s cpu_pct capture=%.1f "
      "analyze=%.1f encode=%.1f write=%.1f process=%.1f encode_ms p50=%.2f p99=%.2f "
      "baseline_encode_ms p50=%.2f encode_ratio=%.2f write_MBps=%.1f fps_written=%.2f goal=%s\n",
      args.size, wall, args.frames, args.quality, args.encoders, args.analyzer.c_str(),
      static_cast<unsigned long long>(c.captured), static_cast<unsigned long long>(c.written),
      static_cast<unsigned long long>(dropped), reasons.empty() ? "" : " (",
      reasons.empty() ? "" : (reasons + " )").c_str(), Percent(c.cpu.capture_ns, wall),
      Percent(c.cpu.analyze_ns, wall), Percent(c.cpu.encode_ns, wall),
      Percent(c.cpu.write_ns, wall), 100.0 * proc_cpu / wall, c.encode_ms_p50, c.encode_ms_p99,
      base_p50, c.encode_ms_p50 / base_p50, static_cast<double>(c.bytes_written) / 1e6 / wall,
      static_cast<double>(c.written) / wall, dropped == 0 && st.ok() ? "met" : "missed");
  return 0;
}
