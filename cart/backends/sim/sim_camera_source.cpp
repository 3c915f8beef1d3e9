#include "soi/cart/backends/sim/sim_camera_source.hpp"

#include <algorithm>
#include <utility>

namespace soi::sim {

namespace pb = ::soi::v1::sim;
using hal::PixelFormat;

SimCameraSource::SimCameraSource(std::string socket_path, std::chrono::milliseconds reply_timeout,
                                 bool oracle_intrinsics)
    : socket_path_(std::move(socket_path)),
      reply_timeout_(reply_timeout),
      oracle_intrinsics_(oracle_intrinsics) {
  format_.pixel_format = PixelFormat::kRgb24;
}

SimCameraSource::~SimCameraSource() = default;

Status SimCameraSource::OnConfigure() {
  SOI_ASSIGN_OR_RETURN(client_, SimLink::Connect(socket_path_, "sim-camera", reply_timeout_));
  UniqueFd fd;
  auto info = client_->OpenCamera(&fd);
  if (!info.ok()) {
    client_.reset();
    return info.status();
  }
  auto ring = FrameRingMapping::Map(std::move(fd));
  if (!ring.ok()) {
    client_.reset();
    return ring.status();
  }
  if (ring->slot_count() != info->slot_count()) {
    client_.reset();
    return Corrupt("frame ring of " + std::to_string(ring->slot_count()) + " slots, expected " +
                   std::to_string(info->slot_count()));
  }
  info_ = *info;
  ring_ = std::move(ring).value();
  lent_.assign(ring_.slot_count(), 0);
  format_.width = info_.width();
  format_.height = info_.height();
  format_.fps = info_.rate_hz();
  if (format_.pixel_format != PixelFormat::kGray8) format_.pixel_format = PixelFormat::kRgb24;
  return Status::Ok();
}

Status SimCameraSource::OnActivate() {
  pending_.clear();
  std::fill(lent_.begin(), lent_.end(), 0);
  return client_->StartCamera(format_.pixel_format == PixelFormat::kGray8
                                  ? pb::CAMERA_PIXEL_FORMAT_GRAY8
                                  : pb::CAMERA_PIXEL_FORMAT_RGB24,
                              exposure_.exposure_us, exposure_.gain);
}

Status SimCameraSource::OnDeactivate() {
  Status s = client_->StopCamera();
  pending_.clear();
  std::fill(lent_.begin(), lent_.end(), 0);
  return s;
}

Status SimCameraSource::OnCleanup() {
  pending_.clear();
  lent_.clear();
  ring_ = FrameRingMapping();
  client_.reset();  // closing the connection gives the camera back
  return Status::Ok();
}

Result<hal::FrameFormat> SimCameraSource::Negotiate(const hal::FrameFormat& wanted) {
  if (state() != hal::DeviceState::kInactive)
    return FailedPrecondition(name() + ": negotiate needs state inactive (configured, not active)");
  format_.width = info_.width();
  format_.height = info_.height();
  format_.fps = info_.rate_hz();
  format_.pixel_format =
      wanted.pixel_format == PixelFormat::kGray8 ? PixelFormat::kGray8 : PixelFormat::kRgb24;
  return format_;
}

Status SimCameraSource::SetExposure(const hal::Exposure& exposure) {
  if (!(exposure.exposure_us > 0) || !(exposure.gain > 0))
    return InvalidArgument(name() + ": exposure_us and gain must be > 0");
  exposure_ = exposure;
  return Status::Ok();
}

Status SimCameraSource::Collect(std::chrono::milliseconds timeout) {
  SOI_ASSIGN_OR_RETURN(std::vector<pb::Event> events, client_->TakeEvents(timeout));
  for (pb::Event& e : events)
    if (e.has_frame_ready()) pending_.push_back(std::move(*e.mutable_frame_ready()));
  return Status::Ok();
}

Status SimCameraSource::Dequeue(std::int64_t timeout_ns, hal::CameraFrame* frame) {
  SOI_RETURN_IF_ERROR(RequireActive("dequeue"));
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::nanoseconds(std::max<std::int64_t>(timeout_ns, 0));
  for (;;) {
    while (!pending_.empty()) {
      const pb::FrameReady f = std::move(pending_.front());
      pending_.pop_front();
      const std::uint32_t slot = f.slot();
      if (slot >= ring_.slot_count() ||
          !ring_.Transition(slot, SlotState::kReady, SlotState::kLent)) {
        ++stale_;
        continue;
      }
      const FrameSlotHeader& h = ring_.slot(slot);
      if (h.sequence != f.sequence() || h.bytes > ring_.slot_bytes()) {
        // Not the frame announced (a stream restarted meanwhile): give the slot back untouched.
        ring_.StoreState(slot, SlotState::kReady);
        ++stale_;
        continue;
      }
      lent_[slot] = h.sequence + 1;
      last_ = f;
      frame->sequence = h.sequence;
      frame->stamp_ns = h.stamp_ns;
      frame->format.width = h.width;
      frame->format.height = h.height;
      frame->format.pixel_format = static_cast<RingPixelFormat>(h.format) == RingPixelFormat::kGray8
                                       ? PixelFormat::kGray8
                                       : PixelFormat::kRgb24;
      frame->format.fps = info_.rate_hz();
      frame->exposure.automatic = false;
      frame->exposure.exposure_us = h.exposure_us;
      frame->exposure.gain = h.gain;
      frame->data = ring_.pixels(slot).first(static_cast<std::size_t>(h.bytes));
      frame->buffer_id = static_cast<int>(slot);
      return Status::Ok();
    }
    const auto left =
        std::chrono::ceil<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    SOI_RETURN_IF_ERROR(Collect(std::max(left, std::chrono::milliseconds(0))));
    if (pending_.empty() && std::chrono::steady_clock::now() >= deadline) {
      return Status(StatusCode::kTimeout,
                    name() + ": no frame within " + std::to_string(timeout_ns / 1'000'000) + " ms");
    }
  }
}

Status SimCameraSource::Requeue(int buffer_id) {
  SOI_RETURN_IF_ERROR(RequireActive("requeue"));
  if (buffer_id < 0 || static_cast<std::size_t>(buffer_id) >= lent_.size() ||
      lent_[static_cast<std::size_t>(buffer_id)] == 0)
    return InvalidArgument(name() + ": buffer " + std::to_string(buffer_id) + " is not lent");
  lent_[static_cast<std::size_t>(buffer_id)] = 0;
  // False when the simulator already reclaimed the slot (the stream stopped): nothing to do.
  ring_.Transition(static_cast<std::uint32_t>(buffer_id), SlotState::kLent, SlotState::kFree);
  return Status::Ok();
}

Result<pb::CameraStats> SimCameraSource::Stats() {
  if (!client_) return FailedPrecondition(name() + ": not configured");
  return client_->GetCameraStats();
}

std::optional<camera::CameraSpec> SimCameraSource::StatedIntrinsics() const {
  if (!oracle_intrinsics_ || state() == hal::DeviceState::kUnconfigured || info_.model().empty()) {
    return std::nullopt;
  }
  camera::CameraSpec s;
  s.model = info_.model();
  s.width = info_.width();
  s.height = info_.height();
  for (const auto& [k, v] : info_.parameters()) s.parameters[k] = v;
  return s;
}

}  // namespace soi::sim
