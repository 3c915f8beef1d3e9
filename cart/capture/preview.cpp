#include "soi/cart/capture/preview.hpp"

#include <time.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include "soi/common/camera/panorama.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/core/log.hpp"
#include "soi/common/image/jpeg.hpp"

namespace soi::cart::capture {

namespace {

constexpr int kMinWidth = 8, kMaxWidth = 8192, kMinHeight = 8, kMaxHeight = 4096;

std::int64_t ThreadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNanosPerSecond + ts.tv_nsec;
}

}  // namespace

Status PreviewOptions::Validate() const {
  if (!(hz > 0.0 && hz <= 60.0)) {
    return InvalidArgument("preview.hz: expected (0, 60] frames per second, got " +
                           std::to_string(hz));
  }
  if (width < kMinWidth || width > kMaxWidth) {
    return InvalidArgument("preview.width: expected " + std::to_string(kMinWidth) + " .. " +
                           std::to_string(kMaxWidth) + ", got " + std::to_string(width));
  }
  if (height < kMinHeight || height > kMaxHeight) {
    return InvalidArgument("preview.height: expected " + std::to_string(kMinHeight) + " .. " +
                           std::to_string(kMaxHeight) + ", got " + std::to_string(height));
  }
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    return InvalidArgument("preview.jpeg_quality: expected 1 .. 100, got " +
                           std::to_string(jpeg_quality));
  }
  camera::PanoramaOptions po;
  po.width = width;
  po.height = height;
  po.elevation_min_deg = elevation_min_deg;
  po.elevation_max_deg = elevation_max_deg;
  return po.Validate().WithContext("preview");
}

PreviewOptions ParsePreviewOptions(const config::Node& node) {
  PreviewOptions o;
  if (!node.defined() || node.IsNull()) return o;
  if (!node.ExpectMap({"enabled", "hz", "width", "height", "jpeg_quality", "elevation_min_deg",
                       "elevation_max_deg"}))
    return o;
  o.enabled = node.Bool("enabled", o.enabled);
  o.hz = node.Number("hz", config::NumberSpec{"frames per second", 0.0, 60.0, true, false}, o.hz);
  o.width = static_cast<int>(node.Integer("width", kMinWidth, kMaxWidth, o.width));
  o.height = static_cast<int>(node.Integer("height", kMinHeight, kMaxHeight, o.height));
  o.jpeg_quality = static_cast<int>(node.Integer("jpeg_quality", 1, 100, o.jpeg_quality));
  const config::NumberSpec deg = config::NumberSpec::Range(-90.0, 90.0, "degrees");
  if (node["elevation_min_deg"].defined())
    o.elevation_min_deg = node.Number("elevation_min_deg", deg);
  if (node["elevation_max_deg"].defined())
    o.elevation_max_deg = node.Number("elevation_max_deg", deg);
  if (o.elevation_min_deg.has_value() != o.elevation_max_deg.has_value()) {
    node[o.elevation_min_deg ? "elevation_min_deg" : "elevation_max_deg"].Error(
        "preview elevation_min_deg and elevation_max_deg: expected both or neither");
  } else if (o.elevation_min_deg && !(*o.elevation_min_deg < *o.elevation_max_deg)) {
    node["elevation_min_deg"].Error("elevation_min_deg: expected below elevation_max_deg (" +
                                    std::to_string(*o.elevation_max_deg) + ")");
  }
  return o;
}

struct PreviewEncoder::Impl {
  PreviewOptions options;
  std::optional<camera::CylindricalPanorama> pano;
  image::JpegEncoder encoder;
  std::int64_t period_ns = 0;

  mutable std::mutex mu;
  std::condition_variable cv;
  image::Image mailbox;  // the newest taken frame
  bool full = false;
  bool busy = false;  // the thread holds a frame
  bool stopping = false;
  std::shared_ptr<const PreviewSink> sink;
  std::shared_ptr<const std::string> latest;
  std::int64_t next_due_ns = 0;
  bool have_due = false;

  std::atomic<std::uint64_t> offered{0}, skipped_rate{0}, replaced{0}, encoded{0}, errors{0},
      bytes{0};
  std::atomic<std::int64_t> cpu_ns{0};
  std::array<double, 256> times_ms{};
  std::size_t n_times = 0;  // guarded by mu
  double last_ms = 0;       // guarded by mu

  std::thread thread;

  explicit Impl(image::JpegEncoder enc) : encoder(std::move(enc)) {}
  void Loop();
};

void PreviewEncoder::Impl::Loop() {
  image::Image frame, unwrapped;
  std::vector<std::uint8_t> jpeg;
  image::JpegEncodeOptions jopt;
  jopt.quality = options.jpeg_quality;
  for (;;) {
    {
      std::unique_lock lock(mu);
      busy = false;
      cv.notify_all();
      cv.wait(lock, [&] { return stopping || full; });
      if (stopping) return;
      std::swap(frame, mailbox);
      full = false;
      busy = true;
    }
    const auto t0 = std::chrono::steady_clock::now();
    Status st = pano->Unwrap(frame, &unwrapped);
    if (st.ok()) st = encoder.EncodeTo(unwrapped, jopt, &jpeg);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!st.ok()) {
      errors.fetch_add(1, std::memory_order_relaxed);
      GetLogger("cart.preview")->warn("preview frame: {}", st.ToString());
      cpu_ns.store(ThreadCpuNs(), std::memory_order_relaxed);
      continue;
    }
    auto out = std::make_shared<const std::string>(jpeg.begin(), jpeg.end());
    std::shared_ptr<const PreviewSink> s;
    {
      std::lock_guard lock(mu);
      latest = out;
      s = sink;
      times_ms[n_times % times_ms.size()] = ms;
      ++n_times;
      last_ms = ms;
    }
    encoded.fetch_add(1, std::memory_order_relaxed);
    bytes.fetch_add(out->size(), std::memory_order_relaxed);
    if (s && *s) (*s)(out);
    cpu_ns.store(ThreadCpuNs(), std::memory_order_relaxed);
  }
}

Result<std::unique_ptr<PreviewEncoder>> PreviewEncoder::Create(const camera::CameraModel& camera,
                                                               const PreviewOptions& options,
                                                               PreviewSink sink) {
  SOI_RETURN_IF_ERROR(options.Validate());
  if (!options.enabled) return InvalidArgument("preview.enabled is false: no preview encoder");
  camera::PanoramaOptions po;
  po.width = options.width;
  po.height = options.height;
  po.elevation_min_deg = options.elevation_min_deg;
  po.elevation_max_deg = options.elevation_max_deg;
  SOI_ASSIGN_OR_RETURN(camera::CylindricalPanorama pano,
                       camera::CylindricalPanorama::Create(camera, po));
  SOI_ASSIGN_OR_RETURN(image::JpegEncoder enc, image::JpegEncoder::Create());
  auto impl = std::make_unique<Impl>(std::move(enc));
  impl->options = options;
  impl->pano.emplace(std::move(pano));
  impl->period_ns = static_cast<std::int64_t>(1e9 / options.hz);
  impl->sink = std::make_shared<const PreviewSink>(std::move(sink));
  Impl* p = impl.get();
  p->thread = std::thread([p] { p->Loop(); });
  return std::unique_ptr<PreviewEncoder>(new PreviewEncoder(std::move(impl)));
}

PreviewEncoder::PreviewEncoder(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

PreviewEncoder::~PreviewEncoder() {
  Stop();
}

bool PreviewEncoder::Offer(image::ConstImageView frame, std::int64_t stamp_ns) {
  Impl& m = *impl_;
  m.offered.fetch_add(1, std::memory_order_relaxed);
  if (frame.empty() || frame.width != m.pano->source_width() ||
      frame.height != m.pano->source_height() ||
      (frame.format != image::PixelFormat::kGray8 && frame.format != image::PixelFormat::kRgb8)) {
    m.errors.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  std::unique_lock lock(m.mu);
  if (m.stopping) return false;
  // A twentieth of a period of slack keeps a 30 Hz camera's stamps from missing a 5 Hz due
  // time by a rounding error (and the rate from falling to one frame in seven).
  if (m.have_due && stamp_ns + m.period_ns / 20 < m.next_due_ns) {
    m.skipped_rate.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  // Due times advance by whole periods; after a pause (or a stamp far ahead) they restart.
  m.next_due_ns = (m.have_due && stamp_ns - m.next_due_ns < m.period_ns)
                      ? m.next_due_ns + m.period_ns
                      : stamp_ns + m.period_ns;
  m.have_due = true;
  if (m.full) m.replaced.fetch_add(1, std::memory_order_relaxed);
  // The copy (one frame, a few times a second) reuses the mailbox's buffer.
  if (!m.mailbox.Reset(frame.width, frame.height, frame.format).ok()) {
    m.errors.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const std::size_t row = static_cast<std::size_t>(frame.width) *
                          static_cast<std::size_t>(image::BytesPerPixel(frame.format));
  for (int y = 0; y < frame.height; ++y) std::memcpy(m.mailbox.row(y), frame.row(y), row);
  m.full = true;
  lock.unlock();
  m.cv.notify_all();
  return true;
}

void PreviewEncoder::SetSink(PreviewSink sink) {
  auto s = std::make_shared<const PreviewSink>(std::move(sink));
  std::lock_guard lock(impl_->mu);
  impl_->sink = std::move(s);
}

std::shared_ptr<const std::string> PreviewEncoder::latest() const {
  std::lock_guard lock(impl_->mu);
  return impl_->latest;
}

PreviewCounters PreviewEncoder::counters() const {
  const Impl& m = *impl_;
  PreviewCounters c;
  c.offered = m.offered.load(std::memory_order_relaxed);
  c.skipped_rate = m.skipped_rate.load(std::memory_order_relaxed);
  c.replaced = m.replaced.load(std::memory_order_relaxed);
  c.encoded = m.encoded.load(std::memory_order_relaxed);
  c.errors = m.errors.load(std::memory_order_relaxed);
  c.bytes = m.bytes.load(std::memory_order_relaxed);
  c.cpu_ns = m.cpu_ns.load(std::memory_order_relaxed);
  std::vector<double> t;
  {
    std::lock_guard lock(m.mu);
    c.encode_ms_last = m.last_ms;
    const std::size_t n = std::min(m.n_times, m.times_ms.size());
    t.assign(m.times_ms.begin(), m.times_ms.begin() + static_cast<std::ptrdiff_t>(n));
  }
  if (!t.empty()) {
    std::sort(t.begin(), t.end());
    auto q = [&](double f) {
      return t[static_cast<std::size_t>(f * static_cast<double>(t.size() - 1))];
    };
    c.encode_ms_p50 = q(0.50);
    c.encode_ms_p99 = q(0.99);
  }
  return c;
}

const PreviewOptions& PreviewEncoder::options() const {
  return impl_->options;
}
int PreviewEncoder::width() const {
  return impl_->pano->width();
}
int PreviewEncoder::height() const {
  return impl_->pano->height();
}
double PreviewEncoder::elevation_min_deg() const {
  return impl_->pano->elevation_min_deg();
}
double PreviewEncoder::elevation_max_deg() const {
  return impl_->pano->elevation_max_deg();
}

void PreviewEncoder::WaitIdle() {
  std::unique_lock lock(impl_->mu);
  impl_->cv.wait(lock, [&] { return impl_->stopping || (!impl_->full && !impl_->busy); });
}

void PreviewEncoder::Stop() {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mu);
    if (m.stopping && !m.thread.joinable()) return;
    if (!m.stopping && m.full) m.replaced.fetch_add(1, std::memory_order_relaxed);
    m.stopping = true;
    m.full = false;
  }
  m.cv.notify_all();
  if (m.thread.joinable() && m.thread.get_id() != std::this_thread::get_id()) m.thread.join();
}

}  // namespace soi::cart::capture
