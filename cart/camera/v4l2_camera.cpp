#include "soi/cart/camera/v4l2_camera.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <limits>
#include <utility>

#include "camera_common.hpp"
#include "soi/common/core/packet_socket.hpp"

namespace soi::cart::cameras {
namespace {

using hal::PixelFormat;

constexpr std::uint32_t kMjpeg = V4L2_PIX_FMT_MJPEG;
constexpr std::uint32_t kYuyv = V4L2_PIX_FMT_YUYV;

std::string FourccName(std::uint32_t f) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i)
    s[static_cast<std::size_t>(i)] = static_cast<char>((f >> (8 * i)) & 0xff);
  return s;
}

// ioctl, retried when a signal interrupts it.
int Xioctl(int fd, unsigned long request, void* arg) {
  int r;
  do {
    r = ::ioctl(fd, request, arg);
  } while (r < 0 && errno == EINTR);
  return r;
}

std::string CString(const __u8* s, std::size_t n) {
  const auto* c = reinterpret_cast<const char*>(s);
  return std::string(c, strnlen(c, n));
}

struct Control {
  bool present = false;
  v4l2_queryctrl q{};
};

}  // namespace

std::optional<FrameSize> NearestFrameSize(std::span<const FrameSize> offered, FrameSize wanted) {
  std::optional<FrameSize> best;
  long best_cost = 0;
  for (const FrameSize& s : offered) {
    const long cost = std::labs(s.width - wanted.width) + std::labs(s.height - wanted.height);
    const bool better = !best || cost < best_cost ||
                        (cost == best_cost && s.width * s.height > best->width * best->height);
    if (better) {
      best = s;
      best_cost = cost;
    }
  }
  return best;
}

struct V4l2Camera::Impl {
  UniqueFd fd;
  std::uint32_t caps = 0;
  // Offered sizes per pixel format (only MJPEG and YUYV are used).
  std::vector<FrameSize> mjpeg_sizes, yuyv_sizes;
  std::vector<std::string> offered_formats;  // every ENUM_FMT entry, for messages
  Control exposure_auto, exposure_abs, gain;
  std::vector<Mapping> buffers;
  std::vector<bool> lent;
  bool streaming = false;
  std::int64_t clock_offset_ns = 0;
  bool have_last = false;
  std::uint64_t last_sequence = 0;
  std::uint32_t sizeimage = 0;

  Status Errno(const std::string& who, const std::string& what) const {
    const int err = errno;
    return ErrnoStatus(who + ": " + what, err);
  }
};

V4l2Camera::V4l2Camera(V4l2Options options, Clock& clock)
    : CameraBackend(options, clock),
      options_(std::move(options)),
      applied_(exposure_),
      impl_(std::make_unique<Impl>()) {}

V4l2Camera::~V4l2Camera() {
  if (impl_->streaming) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    Xioctl(impl_->fd.get(), VIDIOC_STREAMOFF, &type);
  }
}

Status V4l2Camera::OnConfigure() {
  Impl& d = *impl_;
  const std::string& dev = options_.device;
  const int fd = ::open(dev.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    const Status s = ErrnoStatus("cannot open " + dev, err);
    return err == ENOENT ? NotFound(s.message() + " (no such device node)")
                         : Unavailable(s.message());
  }
  d.fd.reset(fd);

  v4l2_capability cap{};
  if (Xioctl(fd, VIDIOC_QUERYCAP, &cap) < 0) {
    const int err = errno;
    return Unavailable(dev + " is not a V4L2 device: VIDIOC_QUERYCAP failed: " + ErrnoText(err));
  }
  driver_ = CString(cap.driver, sizeof(cap.driver));
  card_ = CString(cap.card, sizeof(cap.card));
  d.caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  std::string lacks;
  if (!(d.caps & V4L2_CAP_VIDEO_CAPTURE)) lacks += "video capture (V4L2_CAP_VIDEO_CAPTURE)";
  if (!(d.caps & V4L2_CAP_STREAMING))
    lacks += std::string(lacks.empty() ? "" : " and ") + "streaming I/O (V4L2_CAP_STREAMING)";
  if (!lacks.empty()) {
    return Unsupported(dev + " (driver " + driver_ + ", card '" + card_ +
                       "') is not a capture + streaming device: it lacks " + lacks);
  }

  // Formats and their sizes.
  d.mjpeg_sizes.clear();
  d.yuyv_sizes.clear();
  d.offered_formats.clear();
  for (std::uint32_t i = 0;; ++i) {
    v4l2_fmtdesc f{};
    f.index = i;
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (Xioctl(fd, VIDIOC_ENUM_FMT, &f) < 0) break;
    d.offered_formats.push_back(FourccName(f.pixelformat));
    std::vector<FrameSize>* sizes = f.pixelformat == kMjpeg  ? &d.mjpeg_sizes
                                    : f.pixelformat == kYuyv ? &d.yuyv_sizes
                                                             : nullptr;
    if (!sizes) continue;
    for (std::uint32_t j = 0;; ++j) {
      v4l2_frmsizeenum s{};
      s.index = j;
      s.pixel_format = f.pixelformat;
      if (Xioctl(fd, VIDIOC_ENUM_FRAMESIZES, &s) < 0) break;
      if (s.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
        sizes->push_back({static_cast<int>(s.discrete.width), static_cast<int>(s.discrete.height)});
      } else {
        // Stepwise or continuous: the wanted size clamped and snapped to the steps.
        const auto& w = s.stepwise;
        auto snap = [](int want, __u32 lo, __u32 hi, __u32 step) {
          const long st = std::max<long>(step, 1);
          long v = std::clamp<long>(want, lo, hi);
          v = static_cast<long>(lo) + (v - static_cast<long>(lo)) / st * st;
          return static_cast<int>(v);
        };
        sizes->push_back({snap(options_.width, w.min_width, w.max_width, w.step_width),
                          snap(options_.height, w.min_height, w.max_height, w.step_height)});
        break;
      }
    }
  }
  if (d.mjpeg_sizes.empty() && d.yuyv_sizes.empty()) {
    std::string offered;
    for (const std::string& f : d.offered_formats) offered += (offered.empty() ? "" : ", ") + f;
    return Unsupported(dev + " offers neither MJPEG nor YUYV capture (offers: " +
                       (offered.empty() ? std::string("nothing") : offered) + ")");
  }

  // Controls: missing ones are reported, not fatal.
  auto query = [&](std::uint32_t id, const char* cid_name, Control* c) {
    c->q = {};
    c->q.id = id;
    c->present =
        Xioctl(fd, VIDIOC_QUERYCTRL, &c->q) == 0 && !(c->q.flags & V4L2_CTRL_FLAG_DISABLED);
    if (!c->present) Warn(name() + ": no " + cid_name + " control");
  };
  query(V4L2_CID_EXPOSURE_AUTO, "V4L2_CID_EXPOSURE_AUTO", &d.exposure_auto);
  query(V4L2_CID_EXPOSURE_ABSOLUTE, "V4L2_CID_EXPOSURE_ABSOLUTE", &d.exposure_abs);
  query(V4L2_CID_GAIN, "V4L2_CID_GAIN", &d.gain);

  hal::FrameFormat wanted = format_;
  SOI_ASSIGN_OR_RETURN(format_, DoNegotiate(wanted));
  return ApplyExposure();
}

Result<hal::FrameFormat> V4l2Camera::Negotiate(const hal::FrameFormat& wanted) {
  if (state() != hal::DeviceState::kInactive)
    return FailedPrecondition(name() + ": negotiate needs state inactive (configured, not active)");
  SOI_ASSIGN_OR_RETURN(format_, DoNegotiate(wanted));
  return format_;
}

Result<hal::FrameFormat> V4l2Camera::DoNegotiate(const hal::FrameFormat& wanted) {
  Impl& d = *impl_;
  const int fd = d.fd.get();
  // MJPEG when asked for (or when YUYV is missing), else YUYV: uncompressed for RGB/gray wants.
  const bool want_mjpeg = wanted.pixel_format == PixelFormat::kMjpeg;
  const bool mjpeg = d.yuyv_sizes.empty() || (want_mjpeg && !d.mjpeg_sizes.empty());
  const std::vector<FrameSize>& sizes = mjpeg ? d.mjpeg_sizes : d.yuyv_sizes;
  const std::uint32_t fourcc = mjpeg ? kMjpeg : kYuyv;
  const std::optional<FrameSize> size = NearestFrameSize(sizes, {wanted.width, wanted.height});
  if (!size) return Unsupported(name() + ": no frame sizes offered for " + FourccName(fourcc));

  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  f.fmt.pix.width = static_cast<__u32>(size->width);
  f.fmt.pix.height = static_cast<__u32>(size->height);
  f.fmt.pix.pixelformat = fourcc;
  f.fmt.pix.field = V4L2_FIELD_NONE;
  if (Xioctl(fd, VIDIOC_TRY_FMT, &f) < 0) {
    return d.Errno(name(), "VIDIOC_TRY_FMT " + FourccName(fourcc) + " " +
                               std::to_string(size->width) + "x" + std::to_string(size->height));
  }
  if (Xioctl(fd, VIDIOC_S_FMT, &f) < 0) {
    if (errno == EBUSY)
      return Unavailable(name() + ": VIDIOC_S_FMT: device busy (another process streams from it)");
    return d.Errno(name(), "VIDIOC_S_FMT");
  }
  if (f.fmt.pix.pixelformat != kMjpeg && f.fmt.pix.pixelformat != kYuyv) {
    return Unsupported(name() + ": the driver set pixel format " +
                       FourccName(f.fmt.pix.pixelformat) + ", expected MJPG or YUYV");
  }
  hal::FrameFormat got;
  got.width = static_cast<int>(f.fmt.pix.width);
  got.height = static_cast<int>(f.fmt.pix.height);
  got.pixel_format = f.fmt.pix.pixelformat == kMjpeg ? PixelFormat::kMjpeg : PixelFormat::kYuyv;
  d.sizeimage = f.fmt.pix.sizeimage;
  if (got.width != wanted.width || got.height != wanted.height ||
      (wanted.pixel_format == PixelFormat::kMjpeg) != mjpeg) {
    Warn(name() + ": wanted " + std::to_string(wanted.width) + "x" + std::to_string(wanted.height) +
         " " + std::string(hal::PixelFormatName(wanted.pixel_format)) + ", got " +
         std::to_string(got.width) + "x" + std::to_string(got.height) + " " +
         std::string(hal::PixelFormatName(got.pixel_format)));
  }

  // Frame rate: timeperframe = 1 / fps.
  v4l2_streamparm p{};
  p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  got.fps = wanted.fps;
  if (Xioctl(fd, VIDIOC_G_PARM, &p) == 0) {
    if ((p.parm.capture.capability & V4L2_CAP_TIMEPERFRAME) && wanted.fps > 0) {
      p.parm.capture.timeperframe.numerator = 1000;
      p.parm.capture.timeperframe.denominator = static_cast<__u32>(std::lround(wanted.fps * 1000));
      if (Xioctl(fd, VIDIOC_S_PARM, &p) < 0) return d.Errno(name(), "VIDIOC_S_PARM");
    } else {
      Warn(name() + ": the frame rate cannot be set (no V4L2_CAP_TIMEPERFRAME)");
    }
    const auto& t = p.parm.capture.timeperframe;
    if (t.numerator > 0 && t.denominator > 0)
      got.fps = static_cast<double>(t.denominator) / static_cast<double>(t.numerator);
  } else {
    Warn(name() + ": VIDIOC_G_PARM failed: " + ErrnoText(errno));
  }
  return got;
}

Status V4l2Camera::SetExposure(const hal::Exposure& exposure) {
  SOI_RETURN_IF_ERROR(CheckExposure(exposure));
  exposure_ = exposure;
  if (state() == hal::DeviceState::kInactive || state() == hal::DeviceState::kActive)
    return ApplyExposure();
  return Status::Ok();
}

Status V4l2Camera::ApplyExposure() {
  Impl& d = *impl_;
  const int fd = d.fd.get();
  auto set = [&](const Control& c, std::int32_t value, const char* what) -> Status {
    v4l2_control ctl{};
    ctl.id = c.q.id;
    ctl.value = std::clamp(value, c.q.minimum, c.q.maximum);
    if (c.q.step > 1) ctl.value = c.q.minimum + (ctl.value - c.q.minimum) / c.q.step * c.q.step;
    if (Xioctl(fd, VIDIOC_S_CTRL, &ctl) < 0)
      return d.Errno(name(), std::string("VIDIOC_S_CTRL ") + what);
    return Status::Ok();
  };
  auto get = [&](const Control& c) -> std::optional<std::int32_t> {
    v4l2_control ctl{};
    ctl.id = c.q.id;
    if (Xioctl(fd, VIDIOC_G_CTRL, &ctl) < 0) return std::nullopt;
    return ctl.value;
  };
  applied_ = exposure_;
  if (d.exposure_auto.present) {
    if (exposure_.automatic) {
      // UVC cameras offer aperture priority as their automatic mode; others offer auto.
      if (!set(d.exposure_auto, V4L2_EXPOSURE_APERTURE_PRIORITY, "V4L2_CID_EXPOSURE_AUTO").ok())
        SOI_RETURN_IF_ERROR(set(d.exposure_auto, V4L2_EXPOSURE_AUTO, "V4L2_CID_EXPOSURE_AUTO"));
    } else {
      SOI_RETURN_IF_ERROR(set(d.exposure_auto, V4L2_EXPOSURE_MANUAL, "V4L2_CID_EXPOSURE_AUTO"));
    }
    if (auto v = get(d.exposure_auto)) applied_.automatic = *v != V4L2_EXPOSURE_MANUAL;
  } else if (!exposure_.automatic) {
    Warn(name() + ": manual exposure wanted but there is no V4L2_CID_EXPOSURE_AUTO control");
  }
  if (!applied_.automatic && d.exposure_abs.present) {
    const auto units =
        static_cast<std::int32_t>(std::clamp(std::lround(exposure_.exposure_us / 100.0), 1L,
                                             long{std::numeric_limits<std::int32_t>::max()}));
    SOI_RETURN_IF_ERROR(set(d.exposure_abs, units, "V4L2_CID_EXPOSURE_ABSOLUTE"));
    if (auto v = get(d.exposure_abs)) applied_.exposure_us = *v * 100.0;
  }
  if (!applied_.automatic && d.gain.present) {
    const double unity = d.gain.q.default_value > 0 ? d.gain.q.default_value : 1;
    const auto value = static_cast<std::int32_t>(std::lround(exposure_.gain * unity));
    SOI_RETURN_IF_ERROR(set(d.gain, value, "V4L2_CID_GAIN"));
    if (auto v = get(d.gain)) applied_.gain = *v / unity;
  }
  return Status::Ok();
}

Status V4l2Camera::OnActivate() {
  Impl& d = *impl_;
  const int fd = d.fd.get();
  v4l2_requestbuffers req{};
  req.count = static_cast<__u32>(options_.buffers);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (Xioctl(fd, VIDIOC_REQBUFS, &req) < 0) {
    if (errno == EBUSY) return Unavailable(name() + ": VIDIOC_REQBUFS: device busy");
    return d.Errno(name(), "VIDIOC_REQBUFS (mmap)");
  }
  if (req.count < 2) {
    return Unavailable(name() + ": the driver gave " + std::to_string(req.count) +
                       " buffers, at least 2 are needed");
  }
  d.buffers.clear();
  d.buffers.reserve(req.count);
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (Xioctl(fd, VIDIOC_QUERYBUF, &b) < 0)
      return d.Errno(name(), "VIDIOC_QUERYBUF " + std::to_string(i));
    void* p = ::mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, b.m.offset);
    if (p == MAP_FAILED) return d.Errno(name(), "mmap of buffer " + std::to_string(i));
    d.buffers.emplace_back(p, b.length);
  }
  d.lent.assign(d.buffers.size(), false);
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (Xioctl(fd, VIDIOC_QBUF, &b) < 0) return d.Errno(name(), "VIDIOC_QBUF " + std::to_string(i));
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Xioctl(fd, VIDIOC_STREAMON, &type) < 0) return d.Errno(name(), "VIDIOC_STREAMON");
  d.streaming = true;
  d.clock_offset_ns = MeasureClockOffsetNs();  // the clock mapping (header comment)
  d.have_last = false;
  return Status::Ok();
}

Status V4l2Camera::OnDeactivate() {
  Impl& d = *impl_;
  Status result;
  if (d.streaming) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (Xioctl(d.fd.get(), VIDIOC_STREAMOFF, &type) < 0)
      result = d.Errno(name(), "VIDIOC_STREAMOFF");
    d.streaming = false;
  }
  d.buffers.clear();  // munmap
  d.lent.clear();
  v4l2_requestbuffers req{};
  req.count = 0;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (Xioctl(d.fd.get(), VIDIOC_REQBUFS, &req) < 0 && result.ok())
    result = d.Errno(name(), "VIDIOC_REQBUFS 0");
  return result;
}

Status V4l2Camera::OnCleanup() {
  impl_->buffers.clear();
  impl_->lent.clear();
  impl_->streaming = false;
  impl_->fd.reset();
  return Status::Ok();
}

Status V4l2Camera::Dequeue(std::int64_t timeout_ns, hal::CameraFrame* frame) {
  SOI_RETURN_IF_ERROR(RequireActive("dequeue"));
  Impl& d = *impl_;
  const int fd = d.fd.get();
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::nanoseconds(std::max<std::int64_t>(timeout_ns, 0));
  for (;;) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (Xioctl(fd, VIDIOC_DQBUF, &b) < 0) {
      if (errno == ENODEV) return Unavailable(name() + ": the device is gone (disconnected)");
      if (errno != EAGAIN) return d.Errno(name(), "VIDIOC_DQBUF");
      const auto left =
          std::chrono::ceil<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return NoFrameWithin(timeout_ns);
      pollfd p{fd, POLLIN, 0};
      const int r = ::poll(&p, 1, static_cast<int>(std::min<long>(left.count(), 1 << 30)));
      if (r < 0 && errno != EINTR) return d.Errno(name(), "poll");
      if (r > 0 && (p.revents & (POLLERR | POLLNVAL)) && !(p.revents & POLLIN))
        return IoError(name() + ": poll reports an error on the device (not streaming?)");
      continue;
    }
    if (b.index >= d.buffers.size()) {
      return Internal(name() + ": VIDIOC_DQBUF returned buffer " + std::to_string(b.index) +
                      " of " + std::to_string(d.buffers.size()));
    }
    // Widen the driver's 32-bit counter.
    std::uint64_t seq = b.sequence;
    if (d.have_last) {
      seq |= d.last_sequence & ~std::uint64_t{0xffffffff};
      if (seq < d.last_sequence) seq += std::uint64_t{1} << 32;
    }
    if (b.flags & V4L2_BUF_FLAG_ERROR) {
      ++stats_.dropped_error;
      if (Xioctl(fd, VIDIOC_QBUF, &b) < 0)
        return d.Errno(name(), "VIDIOC_QBUF after an error frame");
      if (d.have_last && seq > d.last_sequence) d.last_sequence = seq;  // not a gap: counted
      continue;
    }
    if (d.have_last && seq > d.last_sequence + 1) stats_.sequence_gaps += seq - d.last_sequence - 1;
    d.last_sequence = seq;
    d.have_last = true;
    const Mapping& m = d.buffers[b.index];
    std::size_t bytes = b.bytesused ? b.bytesused : d.sizeimage;
    if (bytes > m.length()) {
      return Corrupt(name() + ": buffer " + std::to_string(b.index) + " says " +
                     std::to_string(bytes) + " bytes used of " + std::to_string(m.length()));
    }
    if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
      const std::int64_t t = static_cast<std::int64_t>(b.timestamp.tv_sec) * kNanosPerSecond +
                             static_cast<std::int64_t>(b.timestamp.tv_usec) * kNanosPerMicro;
      frame->stamp_ns = t + d.clock_offset_ns;
    } else {
      frame->stamp_ns = clock_.NowNs();
    }
    d.lent[b.index] = true;
    ++stats_.frames;
    frame->sequence = seq;
    frame->format = format_;
    frame->exposure = applied_;
    frame->data = std::span<const std::uint8_t>(m.data(), bytes);
    frame->buffer_id = static_cast<int>(b.index);
    return Status::Ok();
  }
}

Status V4l2Camera::Requeue(int buffer_id) {
  SOI_RETURN_IF_ERROR(RequireActive("requeue"));
  Impl& d = *impl_;
  SOI_RETURN_IF_ERROR(CheckLent(d.lent, buffer_id));
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  b.index = static_cast<__u32>(buffer_id);
  if (Xioctl(d.fd.get(), VIDIOC_QBUF, &b) < 0)
    return d.Errno(name(), "VIDIOC_QBUF " + std::to_string(buffer_id));
  d.lent[static_cast<std::size_t>(buffer_id)] = false;
  return Status::Ok();
}

}  // namespace soi::cart::cameras
