#include "soi/proto/frame_ring.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <new>
#include <string>
#include <utility>

namespace soi::sim {

namespace {
constexpr std::size_t kPage = 4096;
std::size_t RoundUp(std::size_t v, std::size_t to) {
  return (v + to - 1) / to * to;
}
}  // namespace

const char* SlotStateName(SlotState s) {
  switch (s) {
    case SlotState::kFree: return "free";
    case SlotState::kWriting: return "writing";
    case SlotState::kReady: return "ready";
    case SlotState::kLent: return "lent";
  }
  return "?";
}

int BytesPerPixel(RingPixelFormat f) {
  return f == RingPixelFormat::kGray8 ? 1 : 3;
}

FrameRingMapping::~FrameRingMapping() {
  Reset();
}

FrameRingMapping::FrameRingMapping(FrameRingMapping&& o) noexcept
    : fd_(std::move(o.fd_)),
      base_(std::exchange(o.base_, nullptr)),
      size_(std::exchange(o.size_, 0)) {}

FrameRingMapping& FrameRingMapping::operator=(FrameRingMapping&& o) noexcept {
  if (this != &o) {
    Reset();
    fd_ = std::move(o.fd_);
    base_ = std::exchange(o.base_, nullptr);
    size_ = std::exchange(o.size_, 0);
  }
  return *this;
}

void FrameRingMapping::Reset() {
  if (base_ != nullptr) ::munmap(base_, size_);
  base_ = nullptr;
  size_ = 0;
  fd_.reset();
}

Result<FrameRingMapping> FrameRingMapping::Create(std::uint32_t slots,
                                                  std::size_t max_frame_bytes) {
  if (slots == 0 || slots > kMaxFrameSlots) {
    return InvalidArgument("frame ring: " + std::to_string(slots) + " slots, expected 1.." +
                           std::to_string(kMaxFrameSlots));
  }
  if (max_frame_bytes == 0) return InvalidArgument("frame ring: empty frames");
  const std::size_t data_offset =
      RoundUp(sizeof(FrameRingHeader) + slots * sizeof(FrameSlotHeader), kPage);
  const std::size_t slot_bytes = RoundUp(max_frame_bytes, kPage);
  const std::size_t total = data_offset + slots * slot_bytes;
  FrameRingMapping m;
  m.fd_.reset(::memfd_create("soi-sim-frames", MFD_CLOEXEC | MFD_ALLOW_SEALING));
  if (!m.fd_.valid()) return ErrnoStatus("memfd_create soi-sim-frames", errno);
  if (::ftruncate(m.fd_.get(), static_cast<off_t>(total)) != 0)
    return ErrnoStatus("sizing the frame ring", errno);
  ::fcntl(m.fd_.get(), F_ADD_SEALS, F_SEAL_GROW | F_SEAL_SHRINK | F_SEAL_SEAL);
  void* p = ::mmap(nullptr, total, PROT_READ | PROT_WRITE, MAP_SHARED, m.fd_.get(), 0);
  if (p == MAP_FAILED) return ErrnoStatus("mapping the frame ring", errno);
  m.base_ = p;
  m.size_ = total;
  auto* h = new (p) FrameRingHeader();
  h->slot_count = slots;
  h->slot_bytes = slot_bytes;
  h->data_offset = data_offset;
  h->total_bytes = total;
  for (std::uint32_t i = 0; i < slots; ++i) new (&m.slot(i)) FrameSlotHeader();
  return m;
}

Result<FrameRingMapping> FrameRingMapping::Map(UniqueFd fd) {
  if (!fd.valid()) return InvalidArgument("frame ring: no descriptor");
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) return ErrnoStatus("frame ring fstat", errno);
  const auto size = static_cast<std::size_t>(st.st_size);
  if (size < kPage) return Corrupt("frame ring: " + std::to_string(size) + " bytes, too small");
  void* p = ::mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd.get(), 0);
  if (p == MAP_FAILED) return ErrnoStatus("mapping the frame ring", errno);
  FrameRingMapping m;
  m.fd_ = std::move(fd);
  m.base_ = p;
  m.size_ = size;
  const FrameRingHeader& h = m.header();
  if (h.magic != kFrameRingMagic || h.version != kFrameRingVersion)
    return Corrupt("frame ring: bad magic or version " + std::to_string(h.version));
  if (h.slot_count == 0 || h.slot_count > kMaxFrameSlots ||
      h.data_offset < sizeof(FrameRingHeader) + h.slot_count * sizeof(FrameSlotHeader) ||
      h.slot_bytes == 0 || h.total_bytes != size ||
      h.data_offset + h.slot_count * h.slot_bytes > size)
    return Corrupt("frame ring: header does not fit the " + std::to_string(size) + "-byte buffer");
  return m;
}

FrameSlotHeader& FrameRingMapping::slot(std::uint32_t i) const {
  auto* first = reinterpret_cast<FrameSlotHeader*>(static_cast<std::uint8_t*>(base_) +
                                                   sizeof(FrameRingHeader));
  return first[i];
}

std::span<std::uint8_t> FrameRingMapping::pixels(std::uint32_t i) const {
  const FrameRingHeader& h = header();
  return {static_cast<std::uint8_t*>(base_) + h.data_offset + i * h.slot_bytes,
          static_cast<std::size_t>(h.slot_bytes)};
}

bool FrameRingMapping::Transition(std::uint32_t i, SlotState from, SlotState to) const {
  auto expected = static_cast<std::uint32_t>(from);
  return state(i).compare_exchange_strong(expected, static_cast<std::uint32_t>(to),
                                          std::memory_order_acq_rel, std::memory_order_acquire);
}

}  // namespace soi::sim
