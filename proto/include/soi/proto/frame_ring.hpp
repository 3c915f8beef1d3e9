// The camera frame ring: shared memory between soi-sim (the writer) and the cart's `sim` camera
// backend (the reader), docs/simulator.md "Camera frame stream". One memfd, passed once to the
// client with SCM_RIGHTS (the OpenCamera reply), laid out as
//
//   [FrameRingHeader][FrameSlotHeader x slot_count] ... [slot 0 pixels][slot 1 pixels] ...
//
// with the pixels of slot i at data_offset + i * slot_bytes (page aligned). Each slot's state
// word moves free -> writing -> ready (simulator) -> lent (client takes it) -> free (client
// gives it back, by storing kFree or with a ReleaseFrame request). The other header fields are
// plain memory published by the state word: the writer stores kReady with release order after
// writing them, the reader takes the slot with an acquire compare-exchange before reading them.
//
// FrameRingMapping owns the descriptor and the mapping (RAII). Not synchronised beyond the state
// words: one writer thread and one reader thread at a time.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>

#include "soi/common/core/status.hpp"
#include "soi/proto/sim_packets.hpp"

namespace soi::sim {

inline constexpr std::uint32_t kFrameRingMagic = 0x52494f53;  // "SOIR" little-endian
inline constexpr std::uint32_t kFrameRingVersion = 1;
inline constexpr std::uint32_t kMaxFrameSlots = 64;

enum class SlotState : std::uint32_t { kFree = 0, kWriting = 1, kReady = 2, kLent = 3 };
const char* SlotStateName(SlotState s);

// Pixel formats in the ring (the values of soi.v1.sim.CameraPixelFormat).
enum class RingPixelFormat : std::uint32_t { kRgb24 = 1, kGray8 = 2 };
int BytesPerPixel(RingPixelFormat f);

struct alignas(64) FrameRingHeader {
  std::uint32_t magic = kFrameRingMagic;
  std::uint32_t version = kFrameRingVersion;
  std::uint32_t slot_count = 0;
  std::uint32_t reserved = 0;
  std::uint64_t slot_bytes = 0;   // pixel bytes reserved per slot (page multiple)
  std::uint64_t data_offset = 0;  // where slot 0's pixels start (page multiple)
  std::uint64_t total_bytes = 0;  // size of the memfd
};

struct alignas(64) FrameSlotHeader {
  std::uint32_t state = 0;   // SlotState, accessed only through std::atomic_ref
  std::uint32_t format = 0;  // RingPixelFormat
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;  // capture time, simulator clock
  std::int32_t width = 0;
  std::int32_t height = 0;
  std::uint64_t bytes = 0;  // pixel bytes in use (rows packed, no padding)
  double exposure_us = 0;
  double gain = 0;
};
static_assert(sizeof(FrameRingHeader) == 64);
static_assert(sizeof(FrameSlotHeader) == 64);

class FrameRingMapping {
 public:
  FrameRingMapping() = default;
  ~FrameRingMapping();
  FrameRingMapping(FrameRingMapping&& o) noexcept;
  FrameRingMapping& operator=(FrameRingMapping&& o) noexcept;
  FrameRingMapping(const FrameRingMapping&) = delete;
  FrameRingMapping& operator=(const FrameRingMapping&) = delete;

  // The writer's side: a new memfd of `slots` slots of at least `max_frame_bytes` each, every
  // slot free.
  static Result<FrameRingMapping> Create(std::uint32_t slots, std::size_t max_frame_bytes);
  // The reader's side: maps a received ring read-write (the client flips state words) after
  // checking its header against the descriptor's size.
  static Result<FrameRingMapping> Map(UniqueFd fd);

  bool valid() const { return base_ != nullptr; }
  int fd() const { return fd_.get(); }
  std::uint32_t slot_count() const { return header().slot_count; }
  std::size_t slot_bytes() const { return static_cast<std::size_t>(header().slot_bytes); }
  const FrameRingHeader& header() const { return *static_cast<const FrameRingHeader*>(base_); }
  FrameSlotHeader& slot(std::uint32_t i) const;
  std::span<std::uint8_t> pixels(std::uint32_t i) const;
  std::atomic_ref<std::uint32_t> state(std::uint32_t i) const {
    return std::atomic_ref<std::uint32_t>(slot(i).state);
  }
  SlotState LoadState(std::uint32_t i) const {
    return static_cast<SlotState>(state(i).load(std::memory_order_acquire));
  }
  void StoreState(std::uint32_t i, SlotState s) const {
    state(i).store(static_cast<std::uint32_t>(s), std::memory_order_release);
  }
  // Compare-exchange `from` -> `to` (acquire on success); false when the slot was not `from`.
  bool Transition(std::uint32_t i, SlotState from, SlotState to) const;

 private:
  void Reset();
  UniqueFd fd_;
  void* base_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace soi::sim
