#include "soi/cart/camera/libcamera_camera.hpp"

#include <libcamera/libcamera.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <ctime>
#include <deque>
#include <map>
#include <mutex>
#include <utility>

#include "camera_common.hpp"

namespace soi::cart::cameras {
namespace {

namespace lc = ::libcamera;
using hal::PixelFormat;

}  // namespace

struct LibcameraCamera::Impl {
  std::unique_ptr<lc::CameraManager> manager;
  std::shared_ptr<lc::Camera> camera;
  bool acquired = false;
  std::unique_ptr<lc::CameraConfiguration> config;
  lc::Stream* stream = nullptr;
  std::unique_ptr<lc::FrameBufferAllocator> allocator;
  std::vector<std::unique_ptr<lc::Request>> requests;
  std::vector<Mapping> mappings;
  std::vector<std::span<const std::uint8_t>> planes;  // plane 0 of each buffer
  std::vector<bool> lent;
  bool started = false;
  std::int64_t clock_offset_ns = 0;

  // Shared with libcamera's thread.
  std::mutex mu;
  std::condition_variable cv;
  std::deque<lc::Request*> completed;  // bounded: each request is in here at most once

  void OnRequestCompleted(lc::Request* request) {
    if (request->status() == lc::Request::RequestCancelled) return;
    {
      std::lock_guard lock(mu);
      completed.push_back(request);
    }
    cv.notify_one();
  }
};

LibcameraCamera::LibcameraCamera(LibcameraOptions options, Clock& clock)
    : CameraBackend(options, clock),
      options_(std::move(options)),
      impl_(std::make_unique<Impl>()) {}

LibcameraCamera::~LibcameraCamera() {
  Impl& d = *impl_;
  if (d.started) d.camera->stop();
  if (d.camera) d.camera->requestCompleted.disconnect();
  d.requests.clear();
  d.allocator.reset();
  if (d.acquired) d.camera->release();
  d.camera.reset();
  if (d.manager) d.manager->stop();
}

std::string LibcameraCamera::name() const {
  if (impl_->camera) return "libcamera:" + impl_->camera->id();
  return "libcamera:" +
         (options_.camera_id.empty() ? std::string("first camera") : options_.camera_id);
}

Status LibcameraCamera::OnConfigure() {
  Impl& d = *impl_;
  d.manager = std::make_unique<lc::CameraManager>();
  if (const int r = d.manager->start(); r < 0) {
    d.manager.reset();
    return Unavailable(name() + ": CameraManager::start failed: " + ErrnoText(-r));
  }
  const std::vector<std::shared_ptr<lc::Camera>> cameras = d.manager->cameras();
  std::string listed;
  for (const auto& c : cameras) listed += (listed.empty() ? "" : ", ") + c->id();
  if (listed.empty()) listed = "none";
  const std::string looked_for = options_.camera_id.empty() ? std::string("any camera")
                                                            : "camera '" + options_.camera_id + "'";
  if (options_.camera_id.empty()) {
    if (!cameras.empty()) d.camera = cameras.front();
  } else {
    d.camera = d.manager->get(options_.camera_id);
  }
  if (!d.camera) {
    return NotFound("libcamera: looked for " + looked_for + ", libcamera " +
                    lc::CameraManager::version() + " lists cameras: " + listed);
  }
  if (const int r = d.camera->acquire(); r < 0) {
    return Unavailable(name() + ": cannot acquire the camera: " + ErrnoText(-r) +
                       (r == -EBUSY ? " (in use by another process)" : ""));
  }
  d.acquired = true;
  const lc::ControlInfoMap& controls = d.camera->controls();
  if (!controls.count(&lc::controls::AeEnable)) Warn(name() + ": no AeEnable control");
  if (!controls.count(&lc::controls::ExposureTime)) Warn(name() + ": no ExposureTime control");
  if (!controls.count(&lc::controls::AnalogueGain)) Warn(name() + ": no AnalogueGain control");
  hal::FrameFormat wanted = format_;
  SOI_ASSIGN_OR_RETURN(format_, Negotiate(wanted));
  return Status::Ok();
}

Result<hal::FrameFormat> LibcameraCamera::Negotiate(const hal::FrameFormat& wanted) {
  Impl& d = *impl_;
  if (!d.camera || d.started)
    return FailedPrecondition(name() + ": negotiate needs state inactive (configured, not active)");
  d.config = d.camera->generateConfiguration({lc::StreamRole::VideoRecording});
  if (!d.config || d.config->size() == 0)
    return Unsupported(name() + ": the camera offers no VideoRecording stream");
  lc::StreamConfiguration& sc = d.config->at(0);
  sc.size = lc::Size(static_cast<unsigned>(wanted.width), static_cast<unsigned>(wanted.height));
  sc.pixelFormat =
      wanted.pixel_format == PixelFormat::kMjpeg ? lc::formats::MJPEG : lc::formats::YUYV;
  sc.bufferCount = static_cast<unsigned>(options_.buffers);
  const std::string asked = sc.toString();
  switch (d.config->validate()) {
    case lc::CameraConfiguration::Invalid:
      return Unsupported(name() + ": configuration " + asked + " is invalid for this camera");
    case lc::CameraConfiguration::Adjusted:
      Warn(name() + ": configuration " + asked + " adjusted to " + sc.toString());
      break;
    case lc::CameraConfiguration::Valid: break;
  }
  hal::FrameFormat got;
  if (sc.pixelFormat == lc::formats::MJPEG) {
    got.pixel_format = PixelFormat::kMjpeg;
  } else if (sc.pixelFormat == lc::formats::YUYV) {
    got.pixel_format = PixelFormat::kYuyv;
  } else {
    return Unsupported(name() + ": the camera offers " + sc.pixelFormat.toString() +
                       ", this backend takes MJPEG or YUYV");
  }
  if (const int r = d.camera->configure(d.config.get()); r < 0)
    return Unavailable(name() + ": Camera::configure failed: " + ErrnoText(-r));
  d.stream = sc.stream();
  got.width = static_cast<int>(sc.size.width);
  got.height = static_cast<int>(sc.size.height);
  got.fps = wanted.fps;
  format_ = got;
  return got;
}

Status LibcameraCamera::SetExposure(const hal::Exposure& exposure) {
  SOI_RETURN_IF_ERROR(CheckExposure(exposure));
  exposure_ = exposure;
  return Status::Ok();
}

Status LibcameraCamera::OnActivate() {
  Impl& d = *impl_;
  d.allocator = std::make_unique<lc::FrameBufferAllocator>(d.camera);
  if (const int r = d.allocator->allocate(d.stream); r < 0)
    return Unavailable(name() + ": FrameBufferAllocator::allocate failed: " + ErrnoText(-r));
  const auto& buffers = d.allocator->buffers(d.stream);
  d.requests.clear();
  d.mappings.clear();
  d.planes.clear();
  for (std::size_t i = 0; i < buffers.size(); ++i) {
    lc::FrameBuffer* fb = buffers[i].get();
    const lc::FrameBuffer::Plane& p = fb->planes().at(0);
    const std::size_t len = static_cast<std::size_t>(p.offset) + p.length;
    void* addr = ::mmap(nullptr, len, PROT_READ, MAP_SHARED, p.fd.get(), 0);
    if (addr == MAP_FAILED)
      return ErrnoStatus(name() + ": mmap of buffer " + std::to_string(i), errno);
    d.mappings.emplace_back(addr, len);
    d.planes.emplace_back(d.mappings.back().data() + p.offset, p.length);
    std::unique_ptr<lc::Request> req = d.camera->createRequest(i);
    if (!req) return Internal(name() + ": Camera::createRequest failed");
    if (const int r = req->addBuffer(d.stream, fb); r < 0)
      return Internal(name() + ": Request::addBuffer failed: " + ErrnoText(-r));
    d.requests.push_back(std::move(req));
  }
  d.lent.assign(d.requests.size(), false);
  d.camera->requestCompleted.connect(&d, &Impl::OnRequestCompleted);
  lc::ControlList start(d.camera->controls());
  const lc::ControlInfoMap& info = d.camera->controls();
  if (format_.fps > 0 && info.count(&lc::controls::FrameDurationLimits)) {
    const auto us = static_cast<std::int64_t>(1e6 / format_.fps);
    start.set(lc::controls::FrameDurationLimits, lc::Span<const std::int64_t, 2>({us, us}));
  }
  if (info.count(&lc::controls::AeEnable)) start.set(lc::controls::AeEnable, exposure_.automatic);
  if (!exposure_.automatic && info.count(&lc::controls::ExposureTime))
    start.set(lc::controls::ExposureTime, static_cast<std::int32_t>(exposure_.exposure_us));
  if (!exposure_.automatic && info.count(&lc::controls::AnalogueGain))
    start.set(lc::controls::AnalogueGain, static_cast<float>(exposure_.gain));
  if (const int r = d.camera->start(&start); r < 0)
    return Unavailable(name() + ": Camera::start failed: " + ErrnoText(-r));
  d.started = true;
  d.clock_offset_ns = MeasureClockOffsetNs();
  for (auto& r : d.requests) {
    if (const int e = d.camera->queueRequest(r.get()); e < 0) {
      return Unavailable(name() + ": Camera::queueRequest failed: " + ErrnoText(-e));
    }
  }
  return Status::Ok();
}

Status LibcameraCamera::OnDeactivate() {
  Impl& d = *impl_;
  Status result;
  if (d.started) {
    if (const int r = d.camera->stop(); r < 0)
      result = Unavailable(name() + ": Camera::stop failed: " + ErrnoText(-r));
    d.started = false;
  }
  d.camera->requestCompleted.disconnect();
  {
    std::lock_guard lock(d.mu);
    d.completed.clear();
  }
  d.requests.clear();
  d.planes.clear();
  d.mappings.clear();
  d.lent.clear();
  if (d.allocator) d.allocator->free(d.stream);
  d.allocator.reset();
  return result;
}

Status LibcameraCamera::OnCleanup() {
  Impl& d = *impl_;
  d.config.reset();
  if (d.acquired) d.camera->release();
  d.acquired = false;
  d.camera.reset();
  if (d.manager) d.manager->stop();
  d.manager.reset();
  return Status::Ok();
}

Status LibcameraCamera::Dequeue(std::int64_t timeout_ns, hal::CameraFrame* frame) {
  SOI_RETURN_IF_ERROR(RequireActive("dequeue"));
  Impl& d = *impl_;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::nanoseconds(std::max<std::int64_t>(timeout_ns, 0));
  for (;;) {
    lc::Request* req = nullptr;
    {
      std::unique_lock lock(d.mu);
      if (!d.cv.wait_until(lock, deadline, [&] { return !d.completed.empty(); }))
        return NoFrameWithin(timeout_ns);
      req = d.completed.front();
      d.completed.pop_front();
    }
    const auto index = static_cast<std::size_t>(req->cookie());
    lc::FrameBuffer* fb = req->findBuffer(d.stream);
    if (index >= d.requests.size() || !fb) return Internal(name() + ": unknown completed request");
    const lc::FrameMetadata& md = fb->metadata();
    if (md.status != lc::FrameMetadata::FrameSuccess) {
      ++stats_.dropped_error;
      req->reuse(lc::Request::ReuseBuffers);
      if (const int r = d.camera->queueRequest(req); r < 0)
        return Unavailable(name() + ": Camera::queueRequest failed: " + ErrnoText(-r));
      continue;
    }
    const std::span<const std::uint8_t> plane = d.planes[index];
    const std::size_t used = md.planes().empty()
                                 ? plane.size()
                                 : std::min<std::size_t>(md.planes()[0].bytesused, plane.size());
    d.lent[index] = true;
    ++stats_.frames;
    frame->sequence = md.sequence;
    frame->stamp_ns = static_cast<std::int64_t>(md.timestamp) + d.clock_offset_ns;
    frame->format = format_;
    frame->exposure = exposure_;
    if (auto t = req->metadata().get(lc::controls::ExposureTime)) frame->exposure.exposure_us = *t;
    if (auto g = req->metadata().get(lc::controls::AnalogueGain)) frame->exposure.gain = *g;
    frame->data = plane.first(used);
    frame->buffer_id = static_cast<int>(index);
    return Status::Ok();
  }
}

Status LibcameraCamera::Requeue(int buffer_id) {
  SOI_RETURN_IF_ERROR(RequireActive("requeue"));
  Impl& d = *impl_;
  SOI_RETURN_IF_ERROR(CheckLent(d.lent, buffer_id));
  const auto i = static_cast<std::size_t>(buffer_id);
  lc::Request* req = d.requests[i].get();
  req->reuse(lc::Request::ReuseBuffers);
  const lc::ControlInfoMap& info = d.camera->controls();
  if (info.count(&lc::controls::AeEnable))
    req->controls().set(lc::controls::AeEnable, exposure_.automatic);
  if (!exposure_.automatic && info.count(&lc::controls::ExposureTime)) {
    req->controls().set(lc::controls::ExposureTime,
                        static_cast<std::int32_t>(exposure_.exposure_us));
  }
  if (!exposure_.automatic && info.count(&lc::controls::AnalogueGain))
    req->controls().set(lc::controls::AnalogueGain, static_cast<float>(exposure_.gain));
  if (const int r = d.camera->queueRequest(req); r < 0)
    return Unavailable(name() + ": Camera::queueRequest failed: " + ErrnoText(-r));
  d.lent[i] = false;
  return Status::Ok();
}

}  // namespace soi::cart::cameras
