// A deterministic camera for the capture tests: a fixed list of frames (bytes, sequence, stamp)
// lent out of a few buffers exactly like a real backend, with counts of how the pipeline used
// it. The pipeline is the unit under test, so a scripted source is the right stand-in here.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "soi/common/hal/camera_source.hpp"

namespace soi::cart::capture::testing {

struct ScriptedFrame {
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;
  hal::FrameFormat format;
  std::vector<std::uint8_t> bytes;
};

class ScriptedCamera : public hal::CameraSource {
 public:
  explicit ScriptedCamera(std::vector<ScriptedFrame> frames, int buffers = 4)
      : frames_(std::move(frames)), lent_(static_cast<std::size_t>(buffers), false) {}

  std::string name() const override { return "scripted:camera"; }
  Result<hal::FrameFormat> Negotiate(const hal::FrameFormat& wanted) override { return wanted; }
  Status SetExposure(const hal::Exposure&) override { return Status::Ok(); }

  Status Dequeue(std::int64_t timeout_ns, hal::CameraFrame* frame) override {
    SOI_RETURN_IF_ERROR(RequireActive("Dequeue"));
    if (gate_ && !gate_(next_)) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      return {StatusCode::kTimeout, "gated"};
    }
    if (next_ >= frames_.size()) {
      // Out of frames: behave like a stalled camera.
      std::this_thread::sleep_for(
          std::chrono::nanoseconds(std::min<std::int64_t>(timeout_ns, 1'000'000)));
      return {StatusCode::kTimeout, "no more frames"};
    }
    const auto free = std::find(lent_.begin(), lent_.end(), false);
    if (free == lent_.end()) {
      ++refused_all_lent_;
      return {StatusCode::kTimeout, "every buffer is lent"};
    }
    *free = true;
    const int id = static_cast<int>(free - lent_.begin());
    const ScriptedFrame& f = frames_[next_++];
    frame->sequence = f.sequence;
    frame->stamp_ns = f.stamp_ns;
    frame->format = f.format;
    frame->data = f.bytes;
    frame->buffer_id = id;
    const int lent_now = static_cast<int>(std::count(lent_.begin(), lent_.end(), true));
    max_lent_ = std::max(max_lent_.load(), lent_now);
    dequeued_.fetch_add(1);
    return Status::Ok();
  }
  Status Requeue(int buffer_id) override {
    if (buffer_id < 0 || buffer_id >= static_cast<int>(lent_.size()) ||
        !lent_[static_cast<std::size_t>(buffer_id)])
      return InvalidArgument("buffer " + std::to_string(buffer_id) + " is not lent");
    lent_[static_cast<std::size_t>(buffer_id)] = false;
    return Status::Ok();
  }

  // Frame k is handed out only once gate(k) is true (set before activation).
  void set_gate(std::function<bool(std::size_t)> gate) { gate_ = std::move(gate); }
  std::uint64_t dequeued() const { return dequeued_.load(); }
  int max_lent() const { return max_lent_.load(); }
  std::uint64_t refused_all_lent() const { return refused_all_lent_; }

 protected:
  Status OnConfigure() override { return Status::Ok(); }
  Status OnActivate() override { return Status::Ok(); }
  Status OnDeactivate() override { return Status::Ok(); }
  Status OnCleanup() override { return Status::Ok(); }

 private:
  std::vector<ScriptedFrame> frames_;
  std::vector<bool> lent_;
  std::size_t next_ = 0;
  std::function<bool(std::size_t)> gate_;
  std::atomic<std::uint64_t> dequeued_{0};
  std::atomic<int> max_lent_{0};
  std::uint64_t refused_all_lent_ = 0;
};

}  // namespace soi::cart::capture::testing
