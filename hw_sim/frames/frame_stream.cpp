#include "soi/hw_sim/frames/frame_stream.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <string>
#include <utility>

#include "soi/common/core/log.hpp"

namespace soi::sim {

namespace {
constexpr double kReferenceExposureUs = 10000.0;  // shutter 1 in RenderOptions
}  // namespace

Status FrameStreamOptions::Validate() const {
  if (width <= 0 || height <= 0 || width > 4096 || height > 4096) {
    return InvalidArgument("camera size " + std::to_string(width) + "x" + std::to_string(height) +
                           ": expected 1..4096 per side");
  }
  if (!(rate_hz > 0) || rate_hz > 1000)
    return InvalidArgument("camera rate " + std::to_string(rate_hz) + " Hz: expected (0, 1000]");
  if (slots == 0 || slots > kMaxFrameSlots) {
    return InvalidArgument("camera slots " + std::to_string(slots) + ": expected 1.." +
                           std::to_string(kMaxFrameSlots));
  }
  return render.Validate();
}

Result<std::unique_ptr<FrameStream>> FrameStream::Create(World& world,
                                                         const SceneRenderer& renderer,
                                                         FrameStreamOptions options) {
  SOI_RETURN_IF_ERROR(options.Validate());
  if (options.spec.model.empty())
    options.spec = camera::NominalParaboloidSpec(options.width, options.height);
  options.spec.width = options.width;
  options.spec.height = options.height;
  auto model = camera::CreateCameraModel(options.spec);
  if (!model.ok()) return model.status().WithContext("camera model");
  const double period_ns = 1e9 / options.rate_hz;
  if (period_ns < static_cast<double>(world.options().physics_tick_ns)) {
    return InvalidArgument("camera rate " + std::to_string(options.rate_hz) +
                           " Hz: faster than the physics tick");
  }
  const std::size_t max_bytes =
      static_cast<std::size_t>(options.width) * static_cast<std::size_t>(options.height) * 3;
  SOI_ASSIGN_OR_RETURN(FrameRingMapping ring, FrameRingMapping::Create(options.slots, max_bytes));
  return std::unique_ptr<FrameStream>(new FrameStream(world, renderer, std::move(options),
                                                      std::move(model).value(), std::move(ring)));
}

FrameStream::FrameStream(World& world, const SceneRenderer& renderer, FrameStreamOptions options,
                         std::unique_ptr<camera::CameraModel> model, FrameRingMapping ring)
    : world_(world),
      renderer_(renderer),
      options_(std::move(options)),
      model_(std::move(model)),
      ring_(std::move(ring)) {}

FrameStream::~FrameStream() {
  {
    std::lock_guard lock(mu_);
    stop_thread_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

std::int64_t FrameStream::FrameTimeNs(std::int64_t k) const {
  const auto tick = static_cast<double>(world_.options().physics_tick_ns);
  const double t = static_cast<double>(k) * 1e9 / options_.rate_hz;
  return static_cast<std::int64_t>(std::llround(t / tick)) * world_.options().physics_tick_ns;
}

std::int64_t FrameStream::NextIndexAfter(std::int64_t t_ns) const {
  auto k =
      static_cast<std::int64_t>(std::floor(static_cast<double>(t_ns) * options_.rate_hz / 1e9));
  k = std::max<std::int64_t>(k, 0);
  while (k > 0 && FrameTimeNs(k - 1) > t_ns) --k;
  while (FrameTimeNs(k) <= t_ns) ++k;
  return k;
}

std::uint64_t FrameStream::FrameSeed(std::int64_t k) const {
  const std::uint64_t base = options_.seed ? *options_.seed : world_.options().seed;
  return base * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(k);
}

geom::SE3d FrameStream::CameraPoseAt(std::int64_t t_ns) const {
  if (world_.scripted()) return CameraPoseOf(world_.geometry(), world_.options().script->At(t_ns));
  Result<TruthSample> truth = world_.TruthAt(t_ns);
  return truth.ok() ? truth->camera : world_.Truth().camera;
}

Status FrameStream::RenderGrid(std::int64_t k, const geom::SE3d& pose, double exposure_us,
                               double gain, RenderedFrame* frame) const {
  RenderOptions ro = options_.render;
  ro.seed = FrameSeed(k);
  ro.gain = gain;
  ro.shutter = exposure_us / kReferenceExposureUs;
  return renderer_.Render(*model_, pose, ro, frame);
}

Status FrameStream::RenderAhead(std::size_t memory_budget,
                                const std::optional<std::filesystem::path>& dir,
                                ProgressOutput progress) {
  if (!world_.scripted())
    return FailedPrecondition("render-ahead: needs a scripted world (--script)");
  std::int64_t last = 0;
  while (FrameTimeNs(last + 1) <= world_.options().script->end_ns()) ++last;
  if (last == 0) return InvalidArgument("render-ahead: the script ends before the first frame");
  const std::size_t row = static_cast<std::size_t>(options_.width) * 3;
  const std::size_t bytes = row * static_cast<std::size_t>(options_.height);
  SOI_ASSIGN_OR_RETURN(FrameCache cache, FrameCache::Create(static_cast<std::size_t>(last), bytes,
                                                            memory_budget, dir));
  ProgressOptions po;
  po.unit = "frames";
  ProgressReporter reporter("render-ahead", last, std::move(progress), SteadyClock::Instance(), po);
  RenderedFrame frame;
  for (std::int64_t k = 1; k <= last; ++k) {
    SOI_RETURN_IF_ERROR(RenderGrid(k, CameraPoseAt(FrameTimeNs(k)), options_.default_exposure_us,
                                   options_.default_gain, &frame)
                            .WithContext("render-ahead frame " + std::to_string(k)));
    std::uint8_t* dst = cache.frame(static_cast<std::size_t>(k - 1)).data();
    for (int y = 0; y < options_.height; ++y)
      std::memcpy(dst + row * static_cast<std::size_t>(y), frame.rgb.row(y), row);
    reporter.Add();
  }
  reporter.Finish();
  cache_ = std::move(cache);
  return Status::Ok();
}

std::uint64_t FrameStream::cache_hits() const {
  std::lock_guard lock(mu_);
  return cache_hits_;
}

Status FrameStream::StartRealTime() {
  std::lock_guard lock(mu_);
  if (thread_.joinable()) return Status::Ok();
  thread_ = std::thread([this] { RenderLoop(); });
  return Status::Ok();
}

bool FrameStream::Claim() {
  std::lock_guard lock(mu_);
  if (claimed_) return false;
  claimed_ = true;
  notice_sequence_end_ = 0;  // the new owner has been announced nothing yet
  return true;
}

void FrameStream::Unclaim() {
  Stop();
  std::lock_guard lock(mu_);
  claimed_ = false;
}

Status FrameStream::Start(RingPixelFormat format, double exposure_us, double gain) {
  if (!(exposure_us > 0) || !std::isfinite(exposure_us) || !(gain > 0) || !std::isfinite(gain))
    return InvalidArgument("start_camera: exposure_us and gain must be finite and > 0");
  const std::int64_t now = world_.now_ns();
  {
    std::lock_guard lock(mu_);
    streaming_ = true;
    ++generation_;
    format_ = format;
    exposure_us_ = exposure_us;
    gain_ = gain;
    next_k_ = NextIndexAfter(now);
  }
  cv_.notify_all();
  return Status::Ok();
}

void FrameStream::Stop() {
  std::lock_guard lock(mu_);
  streaming_ = false;
  ++generation_;
  notices_.clear();
  // A slot being written is freed by its writer when it sees the generation change.
  for (std::uint32_t i = 0; i < ring_.slot_count(); ++i)
    if (ring_.LoadState(i) != SlotState::kWriting) ring_.StoreState(i, SlotState::kFree);
}

bool FrameStream::streaming() const {
  std::lock_guard lock(mu_);
  return streaming_;
}

Status FrameStream::Release(std::uint32_t slot, std::uint64_t sequence) {
  std::lock_guard lock(mu_);
  const std::uint32_t n = ring_.slot_count();
  if (slot >= n) {
    return InvalidArgument("release_frame.slot: " + std::to_string(slot) + ", expected 0.." +
                           std::to_string(n - 1));
  }
  const SlotState s = ring_.LoadState(slot);
  if (s != SlotState::kReady && s != SlotState::kLent) {
    return InvalidArgument("release_frame: slot " + std::to_string(slot) + " is " +
                           SlotStateName(s) + ", not lent");
  }
  if (ring_.slot(slot).sequence != sequence) {
    return InvalidArgument("release_frame: slot " + std::to_string(slot) + " holds frame " +
                           std::to_string(ring_.slot(slot).sequence) + ", not " +
                           std::to_string(sequence));
  }
  std::erase_if(notices_, [&](const FrameNotice& f) { return f.slot == slot; });
  ring_.StoreState(slot, SlotState::kFree);
  ++stats_.released;
  return Status::Ok();
}

std::int64_t FrameStream::AdvanceWorldTo(std::int64_t t_ns) {
  for (;;) {
    std::int64_t k = 0;
    {
      std::lock_guard lock(mu_);
      if (!streaming_) break;
      k = next_k_;
    }
    const std::int64_t tk = FrameTimeNs(k);
    if (tk > t_ns) break;
    if (world_.AdvanceTo(tk) < tk) break;
    Capture(k);
    std::lock_guard lock(mu_);
    if (next_k_ == k) next_k_ = k + 1;
  }
  return world_.AdvanceTo(t_ns);
}

void FrameStream::Capture(std::int64_t k) {
  const std::int64_t t = FrameTimeNs(k);
  {
    std::lock_guard lock(mu_);
    if (!streaming_) return;
  }
  const FrameFate fate = world_.NextFrameFate(t);
  std::unique_lock lock(mu_);
  if (!streaming_) return;
  if (fate == FrameFate::kStalled) {
    ++stats_.stalled;
    return;
  }
  const std::uint64_t sequence = next_sequence_++;
  ++stats_.captured;
  if (fate == FrameFate::kDrop) {
    ++stats_.dropped_fault;
    return;
  }
  const std::uint32_t n = ring_.slot_count();
  std::uint32_t slot = n;
  for (std::uint32_t j = 0; j < n; ++j) {
    const auto i = static_cast<std::uint32_t>((sequence + j) % n);
    if (ring_.Transition(i, SlotState::kFree, SlotState::kWriting)) {
      slot = i;
      break;
    }
  }
  if (slot == n) {
    ++stats_.dropped_ring_full;
    return;
  }
  const std::uint64_t gen = generation_;
  FrameNotice f;
  f.slot = slot;
  f.sequence = sequence;
  f.stamp_ns = t;
  f.width = options_.width;
  f.height = options_.height;
  f.format = format_;
  f.exposure_us = exposure_us_;
  f.gain = gain_;
  f.black = fate == FrameFate::kBlack;
  f.seed = FrameSeed(k);
  lock.unlock();

  f.camera = CameraPoseAt(t);
  const std::size_t pixels = static_cast<std::size_t>(f.width) * static_cast<std::size_t>(f.height);
  const std::size_t bytes = pixels * static_cast<std::size_t>(BytesPerPixel(f.format));
  std::span<std::uint8_t> out = ring_.pixels(slot);
  bool ok = true;
  bool cache_hit = false;
  if (f.black) {
    std::memset(out.data(), 0, bytes);
  } else {
    const std::size_t row = static_cast<std::size_t>(f.width) * 3;
    // Render-ahead frames hold the default exposure and gain; others are rendered now.
    const bool cached = k >= 1 && static_cast<std::size_t>(k) <= cache_.count() &&
                        f.exposure_us == options_.default_exposure_us &&
                        f.gain == options_.default_gain;
    RenderedFrame frame;
    if (!cached) {
      const Status s = RenderGrid(k, f.camera, f.exposure_us, f.gain, &frame);
      if (!s.ok()) {
        GetLogger("sim.frames")->error("frame {}: {}", sequence, s.message());
        ok = false;
      }
    }
    cache_hit = cached;
    if (cached && f.format == RingPixelFormat::kRgb24) {
      std::memcpy(out.data(), cache_.frame(static_cast<std::size_t>(k - 1)).data(), bytes);
    } else if (ok) {
      const std::size_t out_row =
          static_cast<std::size_t>(f.width) * static_cast<std::size_t>(BytesPerPixel(f.format));
      for (int y = 0; y < f.height; ++y) {
        const std::uint8_t* src = cached ? cache_.frame(static_cast<std::size_t>(k - 1)).data() +
                                               row * static_cast<std::size_t>(y)
                                         : frame.rgb.row(y);
        std::uint8_t* dst = out.data() + static_cast<std::size_t>(y) * out_row;
        if (f.format == RingPixelFormat::kRgb24) {
          std::memcpy(dst, src, row);
        } else {
          for (int x = 0; x < f.width; ++x) {
            const std::uint8_t* p = src + std::ptrdiff_t{3} * x;
            dst[x] = static_cast<std::uint8_t>((77 * p[0] + 150 * p[1] + 29 * p[2] + 128) >> 8);
          }
        }
      }
    }
  }
  FrameSlotHeader& h = ring_.slot(slot);
  h.format = static_cast<std::uint32_t>(f.format);
  h.sequence = sequence;
  h.stamp_ns = t;
  h.width = f.width;
  h.height = f.height;
  h.bytes = bytes;
  h.exposure_us = f.exposure_us;
  h.gain = f.gain;
  const bool garbage = fate == FrameFate::kGarbage;
  if (garbage) {
    // What broken drivers and sensors deliver, in turn: half a frame, the bytes of the frame
    // under another geometry, and a stamp from a clock that jumped back 2 s.
    switch (sequence % 3) {
      case 0: h.bytes = bytes / 2; break;
      case 1:
        h.width = f.width / 2;
        h.height = f.height * 2;
        break;
      default: h.stamp_ns = t - 2 * kNanosPerSecond; break;
    }
  }

  lock.lock();
  if (!ok || gen != generation_ || !streaming_) {
    ring_.StoreState(slot, SlotState::kFree);
    if (!ok) ++stats_.dropped_fault;
    return;
  }
  ring_.StoreState(slot, SlotState::kReady);
  ++stats_.delivered;
  if (cache_hit) ++cache_hits_;
  if (f.black) ++stats_.black;
  if (garbage) ++stats_.garbage;
  notices_.push_back(f);
  notice_sequence_end_ = f.sequence + 1;
}

void FrameStream::RenderLoop() {
  std::unique_lock lock(mu_);
  for (;;) {
    if (stop_thread_) return;
    if (!streaming_) {
      cv_.wait(lock);
      continue;
    }
    const std::int64_t k = next_k_;
    const std::int64_t tk = FrameTimeNs(k);
    const std::int64_t now = world_.now_ns();
    if (now < tk) {
      // The world loop moves every tick; wake near the due time (or on Stop).
      const std::int64_t wait = std::clamp<std::int64_t>(tk - now, 100'000, 5'000'000);
      cv_.wait_for(lock, std::chrono::nanoseconds(wait));
      continue;
    }
    const std::uint64_t gen = generation_;
    lock.unlock();
    Capture(k);
    const std::int64_t after = world_.now_ns();
    lock.lock();
    if (gen != generation_) continue;  // restarted or stopped meanwhile: Start set next_k_
    // The newest frame already due is rendered next; those before it come too late.
    const std::int64_t latest = NextIndexAfter(after) - 1;
    if (latest > k + 1) {
      const auto skipped = static_cast<std::uint64_t>(latest - (k + 1));
      stats_.late += skipped;
      stats_.captured += skipped;
      next_sequence_ += skipped;
    }
    next_k_ = std::max(k + 1, latest);
  }
}

std::vector<FrameNotice> FrameStream::TakeNotices() {
  std::lock_guard lock(mu_);
  return std::exchange(notices_, {});
}

std::uint64_t FrameStream::notice_sequence_end() const {
  std::lock_guard lock(mu_);
  return notice_sequence_end_;
}

FrameStats FrameStream::stats() const {
  std::lock_guard lock(mu_);
  return stats_;
}

}  // namespace soi::sim
