#include "shim_device.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/eventfd.h>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <deque>
#include <memory>
#include <mutex>
#include <numeric>
#include <string>
#include <thread>
#include <vector>

#include "soi/common/image/jpeg.hpp"
#include "soi/proto/frame_ring.hpp"
#include "soi/proto/sim_link.hpp"

namespace soi::sim::v4l2_shim {
namespace {

namespace pb = ::soi::v1::sim;

constexpr std::uint32_t kMjpeg = V4L2_PIX_FMT_MJPEG;
constexpr std::uint32_t kYuyv = V4L2_PIX_FMT_YUYV;
constexpr std::uint32_t kMaxBuffers = 32;

// Controls: UVC-like ranges. Exposure in 100 us units; gain in hundredths (100 = unity).
constexpr std::int32_t kExposureMin = 1, kExposureMax = 10000, kExposureDefault = 100;
constexpr std::int32_t kGainMin = 100, kGainMax = 1600, kGainDefault = 100;

void Log(const std::string& message) {
  std::fprintf(stderr, "soi-v4l2-shim: %s\n", message.c_str());
}

int Fail(int err) {
  errno = err;
  return -1;
}

std::int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

int RealClose(int fd) {
  return static_cast<int>(::syscall(SYS_close, fd));
}

std::string DevicePath() {
  const char* p = std::getenv("SOI_V4L2_SHIM_DEVICE");
  return p && *p ? p : "/dev/video-soi-sim";
}

// Full-range BT.601 (JFIF) RGB -> YUYV 4:2:2, integer arithmetic in 16.16 fixed point; each
// pair's chroma is that of the pair's mean colour. docs/simulator.md "V4L2 shim" gives the
// formulas (the hil test checks Y exactly against them).
void RgbToYuyv(const std::uint8_t* rgb, int width, int height, std::uint8_t* out) {
  auto y_of = [](int r, int g, int b) { return (19595 * r + 38470 * g + 7471 * b + 32768) >> 16; };
  auto clamp8 = [](int v) { return static_cast<std::uint8_t>(std::clamp(v, 0, 255)); };
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  for (std::size_t i = 0; i < n; i += 2) {
    const std::uint8_t* p0 = rgb + 3 * i;
    const std::uint8_t* p1 = i + 1 < n ? p0 + 3 : p0;
    const int r = (p0[0] + p1[0] + 1) / 2, g = (p0[1] + p1[1] + 1) / 2, b = (p0[2] + p1[2] + 1) / 2;
    std::uint8_t* o = out + 2 * i;
    o[0] = clamp8(y_of(p0[0], p0[1], p0[2]));
    o[1] = clamp8((-11059 * r - 21709 * g + 32768 * b + 8421376) >> 16);
    o[2] = clamp8(y_of(p1[0], p1[1], p1[2]));
    o[3] = clamp8((32768 * r - 27439 * g - 5329 * b + 8421376) >> 16);
  }
}

class Device {
 public:
  // Connects to soi-sim and claims its camera; -1 with errno (and a line on stderr) when not.
  int Open(int flags) {
    std::lock_guard lock(mu_);
    if (fd_ >= 0) {
      Log(DevicePath() + " is already open (the shim serves one open at a time)");
      return Fail(EBUSY);
    }
    const char* sock = std::getenv("SOI_V4L2_SHIM_SIM_SOCKET");
    if (!sock || !*sock) {
      Log("SOI_V4L2_SHIM_SIM_SOCKET is not set: no simulator to take frames from");
      return Fail(ENODEV);
    }
    auto client = SimLink::Connect(sock, "v4l2-shim");
    if (!client.ok()) {
      Log(client.status().ToString());
      return Fail(ENODEV);
    }
    UniqueFd ring_fd;
    auto info = (*client)->OpenCamera(&ring_fd);
    if (!info.ok()) {
      Log("OpenCamera: " + info.status().ToString());
      return Fail(info.status().code() == StatusCode::kFailedPrecondition ? EBUSY : ENODEV);
    }
    auto ring = FrameRingMapping::Map(std::move(ring_fd));
    if (!ring.ok()) {
      Log("frame ring: " + ring.status().ToString());
      return Fail(ENODEV);
    }
    auto now = (*client)->Now();
    if (!now.ok()) {
      Log("Now: " + now.status().ToString());
      return Fail(ENODEV);
    }
    // Simulator time -> CLOCK_MONOTONIC, a whole number of microseconds (timeval resolution).
    mono_offset_ns_ = (MonotonicNs() - *now) / 1000 * 1000;
    const int efd =
        ::eventfd(0, EFD_SEMAPHORE | EFD_CLOEXEC | ((flags & O_NONBLOCK) ? EFD_NONBLOCK : 0));
    if (efd < 0) return -1;
    client_ = std::move(client).value();
    ring_ = std::move(ring).value();
    info_ = *info;
    width_ = info_.width();
    height_ = info_.height();
    pixelformat_ = kMjpeg;
    exposure_auto_ = V4L2_EXPOSURE_APERTURE_PRIORITY;
    exposure_ = kExposureDefault;
    gain_ = kGainDefault;
    sequence_ = 0;
    fd_ = efd;
    fd_published_.store(efd, std::memory_order_release);
    return efd;
  }

  bool Is(int fd) const { return fd >= 0 && fd == fd_published_.load(std::memory_order_acquire); }

  int Close() {
    StopStreaming();
    std::lock_guard lock(mu_);
    FreeBuffers();
    client_.reset();  // gives the camera back
    ring_ = FrameRingMapping();
    const int fd = fd_;
    fd_ = -1;
    fd_published_.store(-1, std::memory_order_release);
    return RealClose(fd);
  }

  ssize_t Read() { return Fail(EINVAL); }  // no V4L2_CAP_READWRITE, as uvcvideo

  void* Mmap(std::size_t length, int prot, int flags, off_t offset) {
    std::lock_guard lock(mu_);
    if (!(flags & MAP_SHARED) || buffers_.empty() || offset < 0 ||
        static_cast<std::size_t>(offset) % buf_len_ != 0 ||
        static_cast<std::size_t>(offset) / buf_len_ >= buffers_.size() || length > buf_len_) {
      errno = EINVAL;
      return MAP_FAILED;
    }
    return ::mmap(nullptr, length, prot, flags, mem_fd_, offset);
  }

  int Ioctl(unsigned long request, void* arg) {
    if (request == VIDIOC_STREAMOFF) {
      if (*static_cast<int*>(arg) != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
      return StopStreaming();
    }
    if (request == VIDIOC_DQBUF) return Dequeue(static_cast<v4l2_buffer*>(arg));
    std::lock_guard lock(mu_);
    switch (request) {
      case VIDIOC_QUERYCAP: return QueryCap(static_cast<v4l2_capability*>(arg));
      case VIDIOC_ENUM_FMT: return EnumFmt(static_cast<v4l2_fmtdesc*>(arg));
      case VIDIOC_ENUM_FRAMESIZES: return EnumSizes(static_cast<v4l2_frmsizeenum*>(arg));
      case VIDIOC_ENUM_FRAMEINTERVALS: return EnumIntervals(static_cast<v4l2_frmivalenum*>(arg));
      case VIDIOC_G_FMT: return Fmt(static_cast<v4l2_format*>(arg), false, false);
      case VIDIOC_TRY_FMT: return Fmt(static_cast<v4l2_format*>(arg), true, false);
      case VIDIOC_S_FMT: return Fmt(static_cast<v4l2_format*>(arg), true, true);
      case VIDIOC_G_PARM:
      case VIDIOC_S_PARM: return Parm(static_cast<v4l2_streamparm*>(arg));
      case VIDIOC_QUERYCTRL: return QueryCtrl(static_cast<v4l2_queryctrl*>(arg));
      case VIDIOC_QUERYMENU: return QueryMenu(static_cast<v4l2_querymenu*>(arg));
      case VIDIOC_G_CTRL: return GetCtrl(static_cast<v4l2_control*>(arg));
      case VIDIOC_S_CTRL: return SetCtrl(static_cast<v4l2_control*>(arg));
      case VIDIOC_REQBUFS: return ReqBufs(static_cast<v4l2_requestbuffers*>(arg));
      case VIDIOC_QUERYBUF: return QueryBuf(static_cast<v4l2_buffer*>(arg));
      case VIDIOC_QBUF: return Queue(static_cast<v4l2_buffer*>(arg));
      case VIDIOC_STREAMON: return StreamOn(static_cast<int*>(arg));
      default: return Fail(ENOTTY);  // what the V4L2 core answers for an unknown ioctl
    }
  }

 private:
  enum class BufState { kDequeued, kQueued, kDone };
  struct Buffer {
    BufState state = BufState::kDequeued;
    v4l2_buffer done{};  // what DQBUF returns
  };

  std::size_t FrameBytes() const {
    return static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 2;
  }
  std::uint32_t RateNum() const { return 1000; }
  std::uint32_t RateDen() const {
    return static_cast<std::uint32_t>(std::lround(info_.rate_hz() * 1000));
  }

  int QueryCap(v4l2_capability* c) const {
    *c = {};
    std::snprintf(reinterpret_cast<char*>(c->driver), sizeof(c->driver), "soi-v4l2-shim");
    std::snprintf(reinterpret_cast<char*>(c->card), sizeof(c->card), "soi-sim camera");
    std::snprintf(reinterpret_cast<char*>(c->bus_info), sizeof(c->bus_info), "soi-sim");
    c->version = (6u << 16) | (1u << 8);
    c->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
    c->capabilities = c->device_caps | V4L2_CAP_DEVICE_CAPS;
    return 0;
  }

  int EnumFmt(v4l2_fmtdesc* f) const {
    if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || f->index > 1) return Fail(EINVAL);
    const std::uint32_t index = f->index;
    *f = {};
    f->index = index;
    f->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f->pixelformat = index == 0 ? kMjpeg : kYuyv;
    f->flags = index == 0 ? V4L2_FMT_FLAG_COMPRESSED : 0;
    std::snprintf(reinterpret_cast<char*>(f->description), sizeof(f->description), "%s",
                  index == 0 ? "Motion-JPEG" : "YUYV 4:2:2");
    return 0;
  }

  int EnumSizes(v4l2_frmsizeenum* s) const {
    if (s->index != 0 || (s->pixel_format != kMjpeg && s->pixel_format != kYuyv))
      return Fail(EINVAL);
    s->type = V4L2_FRMSIZE_TYPE_DISCRETE;
    s->discrete.width = static_cast<std::uint32_t>(width_);
    s->discrete.height = static_cast<std::uint32_t>(height_);
    return 0;
  }

  int EnumIntervals(v4l2_frmivalenum* s) const {
    if (s->index != 0 || (s->pixel_format != kMjpeg && s->pixel_format != kYuyv) ||
        s->width != static_cast<std::uint32_t>(width_) ||
        s->height != static_cast<std::uint32_t>(height_))
      return Fail(EINVAL);
    s->type = V4L2_FRMIVAL_TYPE_DISCRETE;
    s->discrete.numerator = RateNum();
    s->discrete.denominator = RateDen();
    return 0;
  }

  // Like uvcvideo: an unknown pixel format becomes the default (MJPEG), any size the nearest
  // offered (there is one).
  int Fmt(v4l2_format* f, bool adjust, bool set) {
    if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
    std::uint32_t pf = pixelformat_;
    if (adjust) pf = f->fmt.pix.pixelformat == kYuyv ? kYuyv : kMjpeg;
    if (set) {
      if (streaming_ || !buffers_.empty()) return Fail(EBUSY);
      pixelformat_ = pf;
    }
    v4l2_pix_format& p = f->fmt.pix;
    p = {};
    p.width = static_cast<std::uint32_t>(width_);
    p.height = static_cast<std::uint32_t>(height_);
    p.pixelformat = pf;
    p.field = V4L2_FIELD_NONE;
    p.bytesperline = pf == kYuyv ? p.width * 2 : 0;
    p.sizeimage = static_cast<std::uint32_t>(FrameBytes());
    p.colorspace = pf == kYuyv ? V4L2_COLORSPACE_SRGB : V4L2_COLORSPACE_JPEG;
    return 0;
  }

  // The simulator's rate is fixed: S_PARM answers it, as a driver picks its nearest interval.
  int Parm(v4l2_streamparm* p) const {
    if (p->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
    p->parm.capture = {};
    p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
    p->parm.capture.timeperframe.numerator = RateNum();
    p->parm.capture.timeperframe.denominator = RateDen();
    p->parm.capture.readbuffers = 0;
    const std::uint32_t g = std::gcd(RateNum(), RateDen());
    if (g > 1) {
      p->parm.capture.timeperframe.numerator /= g;
      p->parm.capture.timeperframe.denominator /= g;
    }
    return 0;
  }

  int QueryCtrl(v4l2_queryctrl* q) const {
    const std::uint32_t id = q->id;
    *q = {};
    q->id = id;
    switch (id) {
      case V4L2_CID_EXPOSURE_AUTO:
        q->type = V4L2_CTRL_TYPE_MENU;
        std::snprintf(reinterpret_cast<char*>(q->name), sizeof(q->name), "Auto Exposure");
        q->minimum = 0;
        q->maximum = 3;
        q->step = 1;
        q->default_value = V4L2_EXPOSURE_APERTURE_PRIORITY;
        return 0;
      case V4L2_CID_EXPOSURE_ABSOLUTE:
        q->type = V4L2_CTRL_TYPE_INTEGER;
        std::snprintf(reinterpret_cast<char*>(q->name), sizeof(q->name), "Exposure Time, Absolute");
        q->minimum = kExposureMin;
        q->maximum = kExposureMax;
        q->step = 1;
        q->default_value = kExposureDefault;
        return 0;
      case V4L2_CID_GAIN:
        q->type = V4L2_CTRL_TYPE_INTEGER;
        std::snprintf(reinterpret_cast<char*>(q->name), sizeof(q->name), "Gain");
        q->minimum = kGainMin;
        q->maximum = kGainMax;
        q->step = 1;
        q->default_value = kGainDefault;
        return 0;
      default: return Fail(EINVAL);
    }
  }

  int QueryMenu(v4l2_querymenu* m) const {
    if (m->id != V4L2_CID_EXPOSURE_AUTO) return Fail(EINVAL);
    const char* name = m->index == V4L2_EXPOSURE_MANUAL              ? "Manual Mode"
                       : m->index == V4L2_EXPOSURE_APERTURE_PRIORITY ? "Aperture Priority Mode"
                                                                     : nullptr;
    if (!name) return Fail(EINVAL);
    std::snprintf(reinterpret_cast<char*>(m->name), sizeof(m->name), "%s", name);
    return 0;
  }

  int GetCtrl(v4l2_control* c) const {
    switch (c->id) {
      case V4L2_CID_EXPOSURE_AUTO: c->value = exposure_auto_; return 0;
      case V4L2_CID_EXPOSURE_ABSOLUTE: c->value = exposure_; return 0;
      case V4L2_CID_GAIN: c->value = gain_; return 0;
      default: return Fail(EINVAL);
    }
  }

  // Values take effect at the next STREAMON (the simulator takes exposure with StartCamera).
  int SetCtrl(const v4l2_control* c) {
    switch (c->id) {
      case V4L2_CID_EXPOSURE_AUTO:
        if (c->value != V4L2_EXPOSURE_MANUAL && c->value != V4L2_EXPOSURE_APERTURE_PRIORITY)
          return Fail(EINVAL);
        exposure_auto_ = c->value;
        return 0;
      case V4L2_CID_EXPOSURE_ABSOLUTE:
        if (c->value < kExposureMin || c->value > kExposureMax) return Fail(ERANGE);
        exposure_ = c->value;
        return 0;
      case V4L2_CID_GAIN:
        if (c->value < kGainMin || c->value > kGainMax) return Fail(ERANGE);
        gain_ = c->value;
        return 0;
      default: return Fail(EINVAL);
    }
  }

  void FreeBuffers() {
    buffers_.clear();
    if (mem_fd_ >= 0) RealClose(mem_fd_);
    mem_fd_ = -1;
    if (mem_ != nullptr) ::munmap(mem_, mem_len_);
    mem_ = nullptr;
    mem_len_ = 0;
  }

  int ReqBufs(v4l2_requestbuffers* r) {
    if (r->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
    if (r->memory != V4L2_MEMORY_MMAP) return Fail(EINVAL);
    if (streaming_) return Fail(EBUSY);
    FreeBuffers();
    std::memset(r->reserved, 0, sizeof(r->reserved));
    r->capabilities = V4L2_BUF_CAP_SUPPORTS_MMAP;
    if (r->count == 0) return 0;
    const std::uint32_t n = std::clamp<std::uint32_t>(r->count, 2, kMaxBuffers);
    const auto page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
    buf_len_ = (FrameBytes() + page - 1) / page * page;
    mem_len_ = buf_len_ * n;
    mem_fd_ = ::memfd_create("soi-v4l2-shim-buffers", MFD_CLOEXEC);
    if (mem_fd_ < 0 || ::ftruncate(mem_fd_, static_cast<off_t>(mem_len_)) != 0) {
      FreeBuffers();
      return Fail(ENOMEM);
    }
    void* p = ::mmap(nullptr, mem_len_, PROT_READ | PROT_WRITE, MAP_SHARED, mem_fd_, 0);
    if (p == MAP_FAILED) {
      FreeBuffers();
      return Fail(ENOMEM);
    }
    mem_ = static_cast<std::uint8_t*>(p);
    buffers_.resize(n);
    r->count = n;
    return 0;
  }

  void Describe(std::uint32_t i, v4l2_buffer* b) const {
    b->index = i;
    b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b->memory = V4L2_MEMORY_MMAP;
    b->m.offset = static_cast<std::uint32_t>(i * buf_len_);
    b->length = static_cast<std::uint32_t>(buf_len_);
    b->field = V4L2_FIELD_NONE;
    b->flags |= V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
    if (buffers_[i].state == BufState::kQueued) b->flags |= V4L2_BUF_FLAG_QUEUED;
    if (buffers_[i].state == BufState::kDone) b->flags |= V4L2_BUF_FLAG_DONE;
  }

  int QueryBuf(v4l2_buffer* b) const {
    if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP ||
        b->index >= buffers_.size())
      return Fail(EINVAL);
    const std::uint32_t i = b->index;
    *b = {};
    Describe(i, b);
    return 0;
  }

  int Queue(v4l2_buffer* b) {
    if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP ||
        b->index >= buffers_.size() || buffers_[b->index].state != BufState::kDequeued)
      return Fail(EINVAL);
    buffers_[b->index].state = BufState::kQueued;
    queued_.push_back(b->index);
    const std::uint32_t i = b->index;
    b->flags = 0;
    Describe(i, b);
    return 0;
  }

  int Dequeue(v4l2_buffer* b) {
    std::unique_lock lock(mu_);
    if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP)
      return Fail(EINVAL);
    const bool nonblock = (::fcntl(fd_, F_GETFL) & O_NONBLOCK) != 0;
    for (;;) {
      if (!streaming_) return Fail(EINVAL);
      if (!done_.empty()) break;
      if (nonblock) return Fail(EAGAIN);
      cv_.wait(lock);
    }
    const std::uint32_t i = done_.front();
    done_.pop_front();
    eventfd_t one = 0;
    ::eventfd_read(fd_, &one);  // one fewer buffer ready (semaphore mode)
    buffers_[i].state = BufState::kDequeued;
    *b = buffers_[i].done;
    return 0;
  }

  int StreamOn(const int* type) {
    if (*type != V4L2_BUF_TYPE_VIDEO_CAPTURE || buffers_.empty()) return Fail(EINVAL);
    if (streaming_) return 0;
    const bool manual = exposure_auto_ == V4L2_EXPOSURE_MANUAL;
    const Status s =
        client_->StartCamera(pb::CAMERA_PIXEL_FORMAT_RGB24, manual ? exposure_ * 100.0 : 0.0,
                             manual ? gain_ / 100.0 : 0.0);
    if (!s.ok()) {
      Log("StartCamera: " + s.ToString());
      return Fail(EIO);
    }
    streaming_ = true;
    stop_ = false;
    thread_ = std::thread([this] { FrameLoop(); });
    return 0;
  }

  int StopStreaming() {
    std::thread t;
    {
      std::lock_guard lock(mu_);
      if (!streaming_) return 0;
      stop_ = true;
      t = std::move(thread_);
    }
    if (t.joinable()) t.join();
    std::lock_guard lock(mu_);
    streaming_ = false;
    const Status s = client_->StopCamera();
    if (!s.ok()) Log("StopCamera: " + s.ToString());
    // Every buffer back to the application, as STREAMOFF does.
    for (Buffer& b : buffers_) b.state = BufState::kDequeued;
    queued_.clear();
    eventfd_t one = 0;
    for (std::size_t k = 0; k < done_.size(); ++k) ::eventfd_read(fd_, &one);
    done_.clear();
    cv_.notify_all();
    return 0;
  }

  // The frame thread: owns client_ while streaming (the application thread touches it only
  // when the thread is stopped).
  void FrameLoop() {
    auto encoder = image::JpegEncoder::Create();
    if (!encoder.ok()) Log(encoder.status().ToString());
    const char* q = std::getenv("SOI_V4L2_SHIM_JPEG_QUALITY");
    image::JpegEncodeOptions jo;
    jo.quality = q ? std::clamp(std::atoi(q), 1, 100) : 90;
    jo.subsampling = image::ChromaSubsampling::k422;  // what UVC MJPEG cameras send
    for (;;) {
      {
        std::lock_guard lock(mu_);
        if (stop_) return;
      }
      auto events = client_->TakeEvents(std::chrono::milliseconds(5));
      if (!events.ok()) {
        // The simulator is gone: no more frames (the application sees a stalled camera).
        Log("frame stream: " + events.status().ToString());
        return;
      }
      for (const pb::Event& e : *events)
        if (e.has_frame_ready()) Deliver(e.frame_ready(), encoder.ok() ? &*encoder : nullptr, jo);
    }
  }

  void Deliver(const pb::FrameReady& f, image::JpegEncoder* encoder,
               const image::JpegEncodeOptions& jo) {
    const std::uint32_t slot = f.slot();
    if (slot >= ring_.slot_count() || !ring_.Transition(slot, SlotState::kReady, SlotState::kLent))
      return;
    const FrameSlotHeader h = ring_.slot(slot);
    const bool usable = h.sequence == f.sequence() && h.width == width_ && h.height == height_ &&
                        static_cast<RingPixelFormat>(h.format) == RingPixelFormat::kRgb24 &&
                        h.bytes <= ring_.slot_bytes();
    std::unique_lock lock(mu_);
    if (!usable || queued_.empty() || stop_) {
      // No buffer queued: the frame is lost, as on a real camera (the sequence shows the gap).
      ring_.StoreState(slot, SlotState::kFree);
      return;
    }
    const std::uint32_t i = queued_.front();
    queued_.pop_front();
    lock.unlock();  // the buffer is ours until it goes on done_
    std::uint8_t* dst = mem_ + i * buf_len_;
    const std::uint8_t* rgb = ring_.pixels(slot).data();
    std::size_t used = 0;
    bool error = false;
    if (pixelformat_ == kYuyv) {
      RgbToYuyv(rgb, width_, height_, dst);
      used = FrameBytes();
    } else {
      image::ConstImageView view{rgb, width_, height_, static_cast<std::size_t>(width_) * 3,
                                 image::PixelFormat::kRgb8};
      auto jpeg = encoder ? encoder->Encode(view, jo)
                          : Result<std::span<const std::uint8_t>>(Internal("no encoder"));
      if (jpeg.ok() && jpeg->size() <= buf_len_) {
        std::memcpy(dst, jpeg->data(), jpeg->size());
        used = jpeg->size();
      } else {
        error = true;  // delivered flagged, as a driver does with a broken frame
      }
    }
    ring_.StoreState(slot, SlotState::kFree);
    lock.lock();
    v4l2_buffer& b = buffers_[i].done;
    b = {};
    Describe(i, &b);
    b.flags &= ~static_cast<std::uint32_t>(V4L2_BUF_FLAG_QUEUED);
    b.flags |= V4L2_BUF_FLAG_DONE | (pixelformat_ == kMjpeg ? V4L2_BUF_FLAG_KEYFRAME : 0) |
               (error ? V4L2_BUF_FLAG_ERROR : 0);
    b.bytesused = static_cast<std::uint32_t>(used);
    b.sequence = static_cast<std::uint32_t>(h.sequence);
    const std::int64_t t = h.stamp_ns + mono_offset_ns_;
    b.timestamp.tv_sec = static_cast<time_t>(t / 1'000'000'000);
    b.timestamp.tv_usec = static_cast<suseconds_t>((t % 1'000'000'000) / 1000);
    buffers_[i].state = BufState::kDone;
    done_.push_back(i);
    ::eventfd_write(fd_, 1);
    cv_.notify_all();
  }

  std::mutex mu_;
  std::condition_variable cv_;
  int fd_ = -1;
  std::atomic<int> fd_published_{-1};
  std::unique_ptr<SimLink> client_;
  FrameRingMapping ring_;
  pb::CameraInfo info_;
  std::int64_t mono_offset_ns_ = 0;
  int width_ = 0, height_ = 0;
  std::uint32_t pixelformat_ = kMjpeg;
  std::int32_t exposure_auto_ = V4L2_EXPOSURE_APERTURE_PRIORITY;
  std::int32_t exposure_ = kExposureDefault, gain_ = kGainDefault;
  std::uint64_t sequence_ = 0;
  int mem_fd_ = -1;
  std::uint8_t* mem_ = nullptr;
  std::size_t mem_len_ = 0, buf_len_ = 0;
  std::vector<Buffer> buffers_;
  std::deque<std::uint32_t> queued_, done_;
  bool streaming_ = false;
  bool stop_ = false;
  std::thread thread_;
};

// Never destroyed: the application may close the node from its own static destructors.
Device& TheDevice() {
  static Device* d = new Device();
  return *d;
}

}  // namespace

bool IsShimPath(const char* path) {
  if (path == nullptr) return false;
  static const std::string p = DevicePath();
  return p == path;
}
int ShimOpen(int flags) {
  return TheDevice().Open(flags);
}
bool IsShimFd(int fd) {
  return fd >= 0 && TheDevice().Is(fd);
}
int ShimClose(int) {
  return TheDevice().Close();
}
int ShimIoctl(int, unsigned long request, void* arg) {
  if (!arg) return Fail(EFAULT);
  return TheDevice().Ioctl(request, arg);
}
void* ShimMmap(void*, std::size_t length, int prot, int flags, int, off_t offset) {
  return TheDevice().Mmap(length, prot, flags, offset);
}
ssize_t ShimRead(int, void*, std::size_t) {
  return TheDevice().Read();
}

}  // namespace soi::sim::v4l2_shim
